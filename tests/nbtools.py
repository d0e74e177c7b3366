"""Run book notebooks through papermill with their quick parameters.

Each notebook declares its quick parameters in its own metadata::

    "metadata": {"robocal": {"quick_parameters": {"n_seeds": 2, ...}}}

The names are checked against the notebook's ``parameters`` cell, so a typo
fails instead of silently running at full size. Values a notebook wants the
tests to check are published with ``myst_nb.glue`` and read back here.

Each notebook executes once per test run: :func:`run_notebook` without
overrides keeps the executed notebook in a run-wide folder
(:func:`cache_dir`, shared by pytest-xdist's workers, one file lock per
notebook), and later callers -- other test modules, the browser test's book
build (:func:`executed_notebooks`) -- read that run instead of executing again.
A run with overrides, or :func:`execute_notebook`, always starts a fresh kernel.
"""
from __future__ import annotations

import ast
import json
import os
import re
import shutil
import tempfile
import traceback
from pathlib import Path

import nbformat
import papermill
from filelock import FileLock, Timeout

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
GLUE_PREFIX = "application/papermill.record/"
#: Seconds per cell in the quick runs: only a guard against a hung kernel (a quick cell
#: takes seconds to a few minutes, and a loaded machine may make that three times longer).
CELL_TIMEOUT = 1200
#: Environment variable naming the run-wide folder of executed notebooks (set by
#: tests/conftest.py on pytest's main process, inherited by xdist's workers).
CACHE_ENV = "ROBOCAL_NOTEBOOK_CACHE"
_own_cache: list[Path] = []   # this process's folder when no run-wide one was set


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


def plain_value(text: str):
    """Python value of a glued ``text/plain`` (literal if possible, else the text)."""
    return _value({"text/plain": text})


def glued(nb) -> dict:
    """Every ``glue``-d value in an executed notebook, by name."""
    out = {}
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            meta = o.get("metadata", {}).get("scrapbook")
            if meta:
                out[meta["name"]] = _value(o.get("data", {}))
    return out


def execute_notebook(name: str, out_dir: Path, **overrides) -> dict:
    """Execute ``book/<name>.ipynb`` in a fresh kernel with its quick parameters
    (and ``overrides``) into ``out_dir``; return its glued values."""
    return glued(nbformat.read(_execute(name, Path(out_dir) / f"{name}.ipynb", overrides),
                               as_version=4))


def _execute(name: str, out: Path, overrides: dict) -> Path:
    path = BOOK / f"{name}.ipynb"
    params = {**quick_parameters(path), **overrides}
    papermill.execute_notebook(str(path), str(out), parameters=params,
                               cwd=str(BOOK), execution_timeout=CELL_TIMEOUT,
                               progress_bar=False, kernel_name="python3")
    return out


def cache_dir() -> Path:
    """The run-wide folder of executed notebooks (created on first use)."""
    given = os.environ.get(CACHE_ENV)
    if given:
        folder = Path(given)
    else:
        if not _own_cache:
            _own_cache.append(Path(tempfile.mkdtemp(prefix="robocal-notebooks-")))
        folder = _own_cache[0]
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def executed(name: str, wait: bool = True) -> Path | None:
    """``book/<name>.ipynb`` executed with its quick parameters, once per test run.

    The first caller executes it into :func:`cache_dir` (holding the notebook's
    file lock meanwhile); every later caller, in any xdist worker, gets that file.
    A failed execution is recorded, and later callers raise with its message
    instead of executing again. With ``wait=False``, returns None at once when
    another process holds the lock (it is executing the notebook now).
    """
    folder = cache_dir()
    out, failed = folder / f"{name}.ipynb", folder / f"{name}.failed"
    lock = FileLock(str(folder / f"{name}.lock"))
    try:
        lock.acquire(timeout=-1 if wait else 0)
    except Timeout:
        return None
    try:
        if failed.exists():
            raise RuntimeError(f"{name}.ipynb failed earlier in this test run:\n"
                               + failed.read_text(encoding="utf-8"))
        if not out.exists():
            partial = folder / f"{name}.partial.ipynb"
            try:
                _execute(name, partial, {})
            except BaseException:
                failed.write_text(traceback.format_exc()[-20000:], encoding="utf-8")
                raise
            partial.replace(out)   # complete or absent, never half written
        return out
    finally:
        lock.release()


def executed_notebooks(names) -> Path:
    """Make sure every notebook of ``names`` is in :func:`cache_dir`; return the folder.

    Notebooks another worker is executing now are waited for last, so two
    workers never execute the same notebook and neither idles while work is left.
    """
    pending = list(names)
    while pending:
        left = [n for n in pending if executed(n, wait=False) is None]
        if left and len(left) == len(pending):   # all taken by others: wait for one
            executed(left[0])
            left = left[1:]
        pending = left
    return cache_dir()


def run_notebook(name: str, out_dir: Path, **overrides) -> dict:
    """Glued values of ``book/<name>.ipynb`` run with its quick parameters.

    Without ``overrides`` this is the test run's one execution of the notebook
    (:func:`executed`), copied into ``out_dir``; with them, a fresh execution
    into ``out_dir`` (:func:`execute_notebook`).
    """
    if overrides:
        return execute_notebook(name, out_dir, **overrides)
    out = Path(out_dir) / f"{name}.ipynb"
    shutil.copyfile(executed(name), out)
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
