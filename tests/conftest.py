import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# tests/ (nbtools), book/ (the book's own helpers, _support) and benchmarks/ (benchlib, peers)
for _path in (ROOT / "benchmarks", ROOT / "book", ROOT / "tests"):
    sys.path.insert(0, str(_path))

import nbtools  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

# No wall-clock rule in property tests: hypothesis's per-example deadline and its
# "too slow" health check both time the machine, and a loaded one fails them.
# (A test's own @settings keeps these unless it sets them; a suppress_health_check
# list it gives replaces this one.)
settings.register_profile("robocal", deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("robocal")


def pytest_configure(config):
    """One folder of executed notebooks for the whole run (nbtools.executed).

    Made fresh on pytest's main process (never reused from another run);
    pytest-xdist's workers inherit its name through the environment, so a
    notebook executed by one worker serves all.
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return
    folder = tempfile.mkdtemp(prefix="robocal-notebooks-")
    os.environ[nbtools.CACHE_ENV] = folder
    config._robocal_notebook_cache = folder


def pytest_unconfigure(config):
    folder = getattr(config, "_robocal_notebook_cache", None)
    if folder:
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop(nbtools.CACHE_ENV, None)


#: Notebook test files, heaviest first (each executes its chapter, at quick parameters, once):
#: pytest-xdist hands whole files to the workers in the collection's order, each worker taking
#: the next file when it is nearly done, so the longest start first and the two workers end
#: together. The order is that of their executions' durations in a CI run; a notebook file not
#: listed comes after these, before the other files.
HEAVIEST_FIRST = (
    "test_nb_04_network_robot.py",
    "test_nb_01_planar.py",
    "test_nb_06_data_density.py",
    "test_nb_10_appendix.py",         # reads chapters 2 and 6 too (its recompute check): after 06,
                                      # so that the other worker does not wait on 06's execution
    "test_nb_03_ga_calibration.py",
    "test_nb_07_real_ur10.py",
    "test_nb_08_beyond_the_paper.py",
    "test_nb_07b_real_data_studies.py",
    "test_nb_05_ga_networks.py",
    "test_nb_02_kr6_model.py",
    "test_nb_09_summary.py",
)


def pytest_collection_modifyitems(config, items):
    """Files with notebook tests first, heaviest first (:data:`HEAVIEST_FIRST`: the longest
    work, started first on each pytest-xdist worker), then the browser tests (their book is
    built from the notebooks those tests executed), then the rest; each file's order kept."""
    notebook_files = {item.path for item in items if item.get_closest_marker("notebook")}
    weight = {name: i for i, name in enumerate(HEAVIEST_FIRST)}

    def rank(item):
        if item.path in notebook_files:
            return 0, weight.get(item.path.name, len(weight))
        return (1, 0) if item.get_closest_marker("browser") else (2, 0)

    items.sort(key=rank)
