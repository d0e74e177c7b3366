"""Run book notebooks through papermill with their quick parameters.

Each notebook declares its quick parameters in its own metadata::

    "metadata": {"robocal": {"quick_parameters": {"n_seeds": 2, ...}}}

The names are checked against the notebook's ``parameters`` cell, so a typo
fails instead of silently running at full size. Values a notebook wants the
tests to check are published with ``myst_nb.glue`` and read back here.
"""
from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import nbformat
import papermill

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
GLUE_PREFIX = "application/papermill.record/"
CELL_TIMEOUT = 300  # seconds per cell in the quick runs


def notebook_parameters(path: Path) -> dict:
    """Names and defaults of the notebook's ``parameters`` cell."""
    nb = nbformat.read(path, as_version=4)
    tagged = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(tagged) != 1:
        raise AssertionError(f"{path.name}: expected one cell tagged 'parameters', found {len(tagged)}")
    return papermill.inspect_notebook(str(path))


def quick_parameters(path: Path) -> dict:
    """The quick parameters declared in the notebook's metadata, validated."""
    nb = nbformat.read(path, as_version=4)
    quick = nb.metadata.get("robocal", {}).get("quick_parameters")
    if quick is None:
        raise AssertionError(f"{path.name}: no metadata.robocal.quick_parameters")
    unknown = set(quick) - set(notebook_parameters(path))
    if unknown:
        raise AssertionError(f"{path.name}: quick parameters {sorted(unknown)} "
                             "are not in its parameters cell")
    return dict(quick)


def _value(data: dict):
    """Python value of a glued output (literal if possible, else the text).

    ``glue(..., display=False)`` stores its mime types behind a prefix.
    """
    text = data.get("text/plain", data.get(GLUE_PREFIX + "text/plain", ""))
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def glued(nb) -> dict:
    """Every ``glue``-d value in an executed notebook, by name."""
    out = {}
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            meta = o.get("metadata", {}).get("scrapbook")
            if meta:
                out[meta["name"]] = _value(o.get("data", {}))
    return out


def run_notebook(name: str, out_dir: Path, **overrides) -> dict:
    """Execute ``book/<name>.ipynb`` with its quick parameters; return glued values."""
    path = BOOK / f"{name}.ipynb"
    params = {**quick_parameters(path), **overrides}
    out = Path(out_dir) / path.name
    papermill.execute_notebook(str(path), str(out), parameters=params,
                               cwd=str(BOOK), execution_timeout=CELL_TIMEOUT,
                               progress_bar=False, kernel_name="python3")
    return glued(nbformat.read(out, as_version=4))


def all_notebooks() -> list[Path]:
    return sorted(BOOK.glob("*.ipynb"))


def stored_clean(path: Path) -> bool:
    """True when no code cell of the stored notebook carries outputs."""
    nb = json.loads(path.read_text())
    return not any(c.get("outputs") for c in nb["cells"] if c["cell_type"] == "code")


#: ``{glue:text}`key:format``` in a notebook's Markdown: the key a sentence shows
PROSE_KEY = re.compile(r"\{glue:text\}`([A-Za-z0-9_]+)(?::[^`]*)?`")


def prose_keys(name: str) -> set:
    """The glue keys the Markdown cells of ``book/<name>.ipynb`` show as text."""
    nb = nbformat.read(BOOK / f"{name}.ipynb", as_version=4)
    return {k for c in nb.cells if c.cell_type == "markdown" for k in PROSE_KEY.findall(c.source)}


def skip_without_data(glued_values: dict, flag: str) -> None:
    """Skip the calling test when the chapter glued ``flag`` False (no ipa data found)."""
    import pytest
    if not glued_values[flag]:
        pytest.skip("ipa-robot-accuracy data not found; the chapter skipped its computations")
