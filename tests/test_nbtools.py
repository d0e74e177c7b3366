"""tests/nbtools.py: each notebook executes once per test run, in any worker."""
import subprocess
import sys
import textwrap

import nbformat
import nbtools
import pytest


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty run-wide folder and a fake executor that counts its runs."""
    monkeypatch.setenv(nbtools.CACHE_ENV, str(tmp_path / "cache"))
    runs = []

    def fake(name, out, overrides):
        runs.append((name, dict(overrides)))
        if name == "broken":
            raise RuntimeError("cell 3 raised")
        nb = nbformat.v4.new_notebook()
        nb.cells = [nbformat.v4.new_code_cell("glue", outputs=[nbformat.v4.new_output(
            "display_data", data={"text/plain": repr(len(runs))},
            metadata={"scrapbook": {"name": "run"}})])]
        nbformat.write(nb, out)
        return out

    monkeypatch.setattr(nbtools, "_execute", fake)
    return runs


def test_a_notebook_executes_once_per_run(cache, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = nbtools.run_notebook("01_x", tmp_path / "a")
    second = nbtools.run_notebook("01_x", tmp_path / "b")
    assert first == second == {"run": 1} and cache == [("01_x", {})]
    assert (tmp_path / "b" / "01_x.ipynb").is_file()
    # overrides are another run, always fresh
    assert nbtools.run_notebook("01_x", tmp_path / "a", n=2) == {"run": 2}
    assert cache[-1] == ("01_x", {"n": 2})
    assert nbtools.execute_notebook("01_x", tmp_path / "b") == {"run": 3}


def test_a_failed_execution_is_reported_not_repeated(cache, tmp_path):
    for _ in range(2):
        with pytest.raises(RuntimeError, match="cell 3 raised"):
            nbtools.run_notebook("broken", tmp_path)
    assert cache == [("broken", {})]
    assert not (nbtools.cache_dir() / "broken.ipynb").exists()


def test_a_notebook_another_worker_executes_is_waited_for_last(cache, tmp_path):
    folder = nbtools.cache_dir()
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from filelock import FileLock
        with FileLock({str(folder / "02_y.lock")!r}):
            print("locked", flush=True)
            sys.stdin.readline()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert nbtools.executed("02_y", wait=False) is None
        assert nbtools.executed("01_x", wait=False) == folder / "01_x.ipynb"
    finally:
        holder.communicate("done\n", timeout=30)
    assert nbtools.executed_notebooks(["01_x", "02_y"]) == folder
    assert cache == [("01_x", {}), ("02_y", {})]
