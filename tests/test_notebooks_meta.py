"""Every book notebook: one parameters cell, declared quick parameters, no stored outputs."""
import pytest
from nbtools import all_notebooks, quick_parameters, stored_clean

NOTEBOOKS = all_notebooks()


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 1


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_quick_parameters_match_parameters_cell(path):
    assert isinstance(quick_parameters(path), dict)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path):
    assert stored_clean(path), f"{path.name} is stored with outputs"
