"""The book's build machinery (fast: no notebook is executed here).

tools/build_book.py and tools/assets.py must agree with _config.yml about
where the browser assets live, and the quick build must inject each
notebook's quick parameters. The real build is exercised by test_browser.py.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import nbformat
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import assets  # noqa: E402
import build_book  # noqa: E402


@pytest.fixture(scope="module")
def sphinx_config() -> dict:
    return yaml.safe_load((ROOT / "_config.yml").read_text())["sphinx"]["config"]


def test_config_points_at_the_fetched_assets(sphinx_config):
    assert sphinx_config["mathjax_path"] == assets.MATHJAX_JS
    widgets_js = list(sphinx_config["nb_ipywidgets_js"])
    assert widgets_js == ["robocal-widgets.js", assets.REQUIRE_JS, assets.EMBED_AMD_JS]
    assert assets.STATIC.name in sphinx_config["html_static_path"]
    assert "book/_static" in sphinx_config["html_static_path"]
    assert (ROOT / "book" / "_static" / "robocal-widgets.js").is_file()


def test_config_names_no_other_host():
    text = (ROOT / "_config.yml").read_text()
    assert "http://" not in text and "https://" not in text


def test_no_thebe_extension(sphinx_config):
    assert "sphinx_thebe" not in sphinx_config["extensions"]
    assert "myst_nb" in sphinx_config["extensions"]
    assert "sphinxcontrib.bibtex" in sphinx_config["extensions"]


def test_assets_are_pinned_exactly():
    for asset in assets.ASSETS:
        name, _, version = asset.spec.rpartition("@")
        assert name and version.count(".") == 2, asset.spec
        assert all(part.isdigit() for part in version.split(".")), asset.spec


@pytest.mark.parametrize("member, expected", [
    ("package/require.js", "require.js"),
    ("package/bin/r.js", None),
])
def test_wanted_requirejs(member, expected):
    assert assets._wanted(member, assets.ASSETS[0]) == expected


@pytest.mark.parametrize("member, expected", [
    ("package/dist/embed-amd.js", "embed-amd.js"),
    ("package/dist/1551f4f60c37af51121f.woff2", "1551f4f60c37af51121f.woff2"),
    ("package/dist/libembed-amd.js", None),
    ("package/dist/embed.js.map", None),
    ("package/lib/index.js", None),
])
def test_wanted_html_manager(member, expected):
    assert assets._wanted(member, assets.ASSETS[1]) == expected


@pytest.mark.parametrize("member, expected", [
    ("package/es5/tex-chtml.js", "tex-chtml.js"),
    ("package/es5/output/chtml/fonts/woff-v2/MathJax_Main-Regular.woff",
     "output/chtml/fonts/woff-v2/MathJax_Main-Regular.woff"),
    ("package/es5/input/tex/extensions/ams.js", "input/tex/extensions/ams.js"),
    ("package/es5/tex-svg.js", None),
    ("package/es5/output/svg.js", None),
    ("package/ts/index.ts", None),
])
def test_wanted_mathjax(member, expected):
    assert assets._wanted(member, assets.ASSETS[2]) == expected


def _tiny_book(root: Path, quick: dict | None) -> None:
    (root / "book").mkdir(parents=True)
    (root / "_config.yml").write_text("title: tiny\n")
    (root / "_toc.yml").write_text("format: jb-book\nroot: book/00_tiny\n")
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    if quick is not None:
        nb.metadata["robocal"] = {"quick_parameters": quick}
    nb.cells = [nbformat.v4.new_markdown_cell("# Tiny"),
                nbformat.v4.new_code_cell("n = 1000\nname = 'full'",
                                          metadata={"tags": ["parameters"]}),
                nbformat.v4.new_code_cell("print(n, name)")]
    nbformat.write(nb, root / "book" / "00_tiny.ipynb")
    (root / "_build").mkdir()  # must not be staged
    (root / "_build" / "junk.txt").write_text("x")


def test_stage_quick_injects_parameters(tmp_path):
    _tiny_book(tmp_path / "src", {"n": 3, "name": "quick"})
    injected = build_book.stage_quick(tmp_path / "src", tmp_path / "stage")
    assert injected == ["book/00_tiny.ipynb"]
    assert not (tmp_path / "stage" / "_build").exists()
    config = yaml.safe_load((tmp_path / "stage" / "_config.yml").read_text())
    assert config["execute"]["timeout"] == build_book.QUICK_CELL_TIMEOUT
    nb = nbformat.read(tmp_path / "stage" / "book" / "00_tiny.ipynb", as_version=4)
    tagged = [c for c in nb.cells if "injected-parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1
    assert "n = 3" in tagged[0].source and "name = \"quick\"" in tagged[0].source
    # the injected cell comes right after the parameters cell
    index = nb.cells.index(tagged[0])
    assert "parameters" in nb.cells[index - 1].metadata.get("tags", [])
    # the source book is untouched
    original = json.loads((tmp_path / "src" / "book" / "00_tiny.ipynb").read_text())
    assert not any("injected-parameters" in c["metadata"].get("tags", [])
                   for c in original["cells"])


def test_stage_quick_leaves_notebooks_without_quick_parameters(tmp_path):
    _tiny_book(tmp_path / "src", None)
    assert build_book.stage_quick(tmp_path / "src", tmp_path / "stage") == []
    nb = nbformat.read(tmp_path / "stage" / "book" / "00_tiny.ipynb", as_version=4)
    assert len(nb.cells) == 3


def test_quick_parameters_reader(tmp_path):
    _tiny_book(tmp_path, {"n": 2})
    assert build_book.quick_parameters(tmp_path / "book" / "00_tiny.ipynb") == {"n": 2}


def test_add_downloads_puts_executed_notebooks_and_the_source_archive(tmp_path):
    import subprocess
    import zipfile

    repo = tmp_path / "repo"
    (repo / "pkg").mkdir(parents=True)
    (repo / "README.md").write_text("hello")
    (repo / "pkg" / "a.py").write_text("x = 1")
    (repo / "untracked.txt").write_text("not in git")
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    subprocess.run(["git", "-C", str(repo), "add", "README.md", "pkg/a.py"], check=True)
    (repo / "pkg" / "a.py").write_text("x = 2")   # the working tree's contents are archived
    src, html = tmp_path / "src", tmp_path / "html"
    executed = src / "_build" / "jupyter_execute" / "book"
    executed.mkdir(parents=True)
    (executed / "01.ipynb").write_text("executed")
    (executed / "orphan.ipynb").write_text("no page")
    (html / "_sources" / "book").mkdir(parents=True)
    (html / "_sources" / "book" / "01.ipynb").write_text("source")
    done = build_book.add_downloads(src, html, repo=repo)
    assert done == {"notebooks": ["book/01.ipynb"], "archive_files": 2}
    assert (html / "_sources" / "book" / "01.ipynb").read_text() == "executed"
    assert not (html / "_sources" / "book" / "orphan.ipynb").exists()
    with zipfile.ZipFile(html / build_book.SOURCE_ARCHIVE) as z:
        assert sorted(z.namelist()) == ["robocal/README.md", "robocal/pkg/a.py"]
        assert z.read("robocal/pkg/a.py") == b"x = 2"


def test_source_archive_names_a_folder_without_git(tmp_path):
    with pytest.raises(SystemExit, match="source archive: cannot list the tracked files"):
        build_book.source_archive(tmp_path / "nowhere", tmp_path / "a.zip")


def _executed_tiny(src: Path, out: Path, parameters: dict) -> Path:
    """``src``'s tiny notebook run by papermill with ``parameters`` into ``out``."""
    import papermill

    out.mkdir(parents=True, exist_ok=True)
    done = out / "00_tiny.ipynb"
    papermill.execute_notebook(str(src / "book" / "00_tiny.ipynb"), str(done),
                               parameters=parameters, kernel_name="python3",
                               progress_bar=False, log_output=False)
    return done


def test_use_executed_puts_the_runs_in_place_with_execution_off(tmp_path):
    _tiny_book(tmp_path / "src", {"n": 3, "name": "quick"})
    done = _executed_tiny(tmp_path / "src", tmp_path / "runs", {"n": 3, "name": "quick"})
    build_book.stage_quick(tmp_path / "src", tmp_path / "stage")
    assert build_book.use_executed(tmp_path / "stage", tmp_path / "runs") == ["book/00_tiny.ipynb"]
    config = yaml.safe_load((tmp_path / "stage" / "_config.yml").read_text())
    assert config["execute"]["execute_notebooks"] == "off"
    staged = tmp_path / "stage" / "book" / "00_tiny.ipynb"
    assert staged.read_bytes() == done.read_bytes()
    outputs = [o for c in nbformat.read(staged, as_version=4).cells if c.cell_type == "code"
               for o in c.get("outputs", [])]
    assert any("3 quick" in o.get("text", "") for o in outputs)


@pytest.mark.parametrize("spoil, message", [
    ("missing", "no executed 00_tiny.ipynb"),
    ("parameters", "parameters"),
    ("cells", "cells differ"),
    ("outputs", "no cell has outputs"),
])
def test_use_executed_refuses_a_run_that_is_not_the_quick_one(tmp_path, spoil, message):
    _tiny_book(tmp_path / "src", {"n": 3, "name": "quick"})
    done = _executed_tiny(tmp_path / "src", tmp_path / "runs",
                          {"n": 4, "name": "quick"} if spoil == "parameters"
                          else {"n": 3, "name": "quick"})
    if spoil == "missing":
        done.unlink()
    nb = nbformat.read(done, as_version=4) if done.exists() else None
    if spoil == "cells":
        nb.cells[-1].source = "print('edited')"
    if spoil == "outputs":
        for cell in nb.cells:
            if cell.cell_type == "code":
                cell.outputs = []
    if nb is not None:
        nbformat.write(nb, done)
    build_book.stage_quick(tmp_path / "src", tmp_path / "stage")
    with pytest.raises(SystemExit, match=message):
        build_book.use_executed(tmp_path / "stage", tmp_path / "runs")
