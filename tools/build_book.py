#!/usr/bin/env python3
"""Build the robocal book (run inside .venv; ``python3 dev.py book`` does that).

    python tools/build_book.py               # full fidelity -> _build/html
    python tools/build_book.py --quick       # quick parameters -> _build/quick/html
    python tools/build_book.py --quick --out DIR    # ... HTML into DIR

Every build fetches the browser assets first (tools/assets.py; cached), then
runs ``jupyter-book build -W --keep-going`` with every notebook executed
(``execute_notebooks: force`` in _config.yml), so any Sphinx warning, any
notebook error or a cell past the timeout makes the build exit non-zero.

``--quick`` stages a copy of the book sources in a fresh ``.stage/quick-*``
folder (ignored by git; removed after a successful build, kept after a failed one),
injects each notebook's quick parameters (``metadata.robocal.quick_parameters``,
the same ones the tests use, see tests/nbtools.py) with papermill's
``prepare_only`` mode, and builds that copy: the same pages, smaller runs.
After a successful build the HTML gets the downloads a reader needs
(:func:`add_downloads`): each chapter's download button (sphinx-book-theme's,
which points at ``_sources/<page>.ipynb``) gives the *executed* notebook from
the build's ``jupyter_execute`` folder instead of the output-free source, and
``_static/robocal-source.zip`` holds the repository's tracked files as they are
in the working tree (the intro page links it).

``--executed DIR`` builds the quick book from notebooks already executed with
their quick parameters (``DIR/<name>.ipynb``, papermill's output, as the test
suite's notebook runs leave them, see tests/nbtools.py) with execution off:
the same pages without running any notebook twice. Each executed notebook
must hold exactly its source's cells (plus papermill's injected parameters)
run with the notebook's quick parameters, or the build stops naming it.

``--root`` builds another book folder (one with its own _config.yml and
_toc.yml, e.g. a scratch copy used to check the build machinery).
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import assets  # noqa: E402  (tools/assets.py)

ROOT = HERE.parent
LOG = logging.getLogger("robocal.build_book")
#: Per-cell limit (s) of quick builds, as in tests/nbtools.py: a guard against a hung
#: kernel, with room for a loaded machine (a quick cell takes seconds to minutes).
QUICK_CELL_TIMEOUT = 1200
#: Files and folders of a book root that the staged quick copy needs.
STAGE_SKIP = {"_build", ".stage", ".venv", ".git", "_assets", "tests", "benchmarks", "tools",
              ".ipynb_checkpoints", "__pycache__", ".pytest_cache", ".hypothesis",
              "robocal", "robocal.egg-info", ".jupyter_cache"}


def quick_parameters(nb_path: Path) -> dict | None:
    """``metadata.robocal.quick_parameters`` of a notebook (None when absent)."""
    meta = json.loads(nb_path.read_text(encoding="utf-8")).get("metadata", {})
    quick = meta.get("robocal", {}).get("quick_parameters")
    return None if quick is None else dict(quick)


def ensure_static_link(root: Path) -> None:
    """Make ``root/_assets`` the fetched assets (a symlink when root is not the repo)."""
    target = root / assets.STATIC.name
    if target.resolve() == assets.STATIC.resolve():
        return
    if target.is_symlink() or target.is_file():
        target.unlink()
    elif target.exists():
        shutil.rmtree(target)
    target.symlink_to(assets.STATIC, target_is_directory=True)


def stage_quick(root: Path, stage: Path) -> list[str]:
    """Copy the book at ``root`` to ``stage`` with quick parameters injected.

    Returns the notebooks (relative paths) that received parameters.
    """
    import papermill  # imported here: the full build does not need it

    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    ignore = shutil.ignore_patterns(*STAGE_SKIP)
    for entry in root.iterdir():
        if entry.name in STAGE_SKIP or entry.name.startswith("."):
            continue
        if entry.is_dir():
            shutil.copytree(entry, stage / entry.name, ignore=ignore, symlinks=False)
        else:
            shutil.copy2(entry, stage / entry.name)
    config = stage / "_config.yml"
    if config.exists():
        import yaml

        data = yaml.safe_load(config.read_text(encoding="utf-8")) or {}
        data.setdefault("execute", {})["timeout"] = QUICK_CELL_TIMEOUT
        config.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True),
                          encoding="utf-8")
    injected = []
    for nb in sorted(stage.rglob("*.ipynb")):
        quick = quick_parameters(nb)
        if not quick:
            continue
        papermill.execute_notebook(str(nb), str(nb), parameters=quick, prepare_only=True,
                                   kernel_name="python3", progress_bar=False,
                                   log_output=False)
        injected.append(nb.relative_to(stage).as_posix())
        LOG.info("quick parameters for %s: %s", nb.relative_to(stage), quick)
    return injected


def use_executed(stage: Path, executed: Path) -> list[str]:
    """Replace each notebook of the staged book by its executed copy in ``executed``.

    Turns execution off in the staged ``_config.yml``. Raises ``SystemExit``
    naming the notebook when a copy is missing, holds other cells than its
    source, was run with other parameters than the quick ones, or has no outputs.
    Returns the replaced notebooks (relative paths).
    """
    import yaml

    config = stage / "_config.yml"
    data = yaml.safe_load(config.read_text(encoding="utf-8")) or {}
    data.setdefault("execute", {})["execute_notebooks"] = "off"
    config.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True),
                      encoding="utf-8")
    replaced = []
    for nb in sorted(stage.rglob("*.ipynb")):
        rel = nb.relative_to(stage).as_posix()
        done = executed / nb.name
        if not done.is_file():
            raise SystemExit(f"--executed: no executed {nb.name} in {executed} (for {rel})")
        problem = executed_mismatch(nb, done)
        if problem:
            raise SystemExit(f"--executed: {done} is not {rel} run with its quick "
                             f"parameters: {problem}")
        shutil.copyfile(done, nb)
        replaced.append(rel)
    return replaced


def executed_mismatch(source: Path, done: Path) -> str | None:
    """Why ``done`` is not ``source`` executed by papermill with its quick parameters
    (None when it is): other cells, other parameters, or no outputs."""
    src = json.loads(source.read_text(encoding="utf-8"))
    run = json.loads(done.read_text(encoding="utf-8"))

    def text(cell):
        return "".join(cell.get("source", ""))

    def own_cells(nb):   # without papermill's injected parameters (a staged source has them too)
        return [(c["cell_type"], text(c)) for c in nb.get("cells", [])
                if "injected-parameters" not in c.get("metadata", {}).get("tags", [])]

    if own_cells(run) != own_cells(src):
        return "its cells differ from the source's"
    quick = quick_parameters(source) or {}
    used = run.get("metadata", {}).get("papermill", {}).get("parameters")
    if used != quick:
        return f"parameters {used}, expected {quick}"
    code = [c for c in run["cells"] if c["cell_type"] == "code" and text(c).strip()]
    if code and not any(c.get("outputs") for c in code):
        return "no cell has outputs"
    return None


def link_siblings(root: Path, stage: Path) -> None:
    """Let ``stage/../shared`` be ``root/../shared``, as notebooks may use relative paths.

    The staged copy sits one level deeper than the repository; a notebook that
    reads ``../../shared/data/...`` relative to its folder would otherwise miss
    the project's shared data next to the repository.
    """
    shared = root.parent / "shared"
    link = stage.parent / "shared"
    if shared.is_dir() and not link.exists():
        link.symlink_to(shared.resolve(), target_is_directory=True)


#: Where the source archive lands, relative to the HTML folder (book/intro.md links it).
SOURCE_ARCHIVE = Path("_static") / "robocal-source.zip"


def source_archive(repo: Path, target: Path) -> int:
    """Zip the files git tracks in ``repo`` (working-tree contents) into ``target``.

    Returns the number of files. Raises ``SystemExit`` naming the repository
    when git cannot list its files.
    """
    try:
        listed = subprocess.run(["git", "-C", str(repo), "ls-files", "-z"], check=True,
                                capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SystemExit(f"source archive: cannot list the tracked files of {repo} "
                         f"with git ({exc})") from exc
    names = sorted(n for n in listed.decode("utf-8").split("\0") if n)
    target.parent.mkdir(parents=True, exist_ok=True)
    count = 0
    with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name in names:
            path = repo / name
            if path.is_file() and not path.is_symlink():   # deleted, or the .venv link
                archive.write(path, f"robocal/{name}")
                count += 1
    return count


def add_downloads(src: Path, html: Path, repo: Path = ROOT) -> dict:
    """Executed notebooks behind the download buttons, and the source archive.

    ``src`` is the built book folder (its ``_build/jupyter_execute`` holds the
    executed notebooks), ``html`` its HTML folder. Returns what was done:
    ``{"notebooks": [...relative paths...], "archive_files": n}``.
    """
    executed = src / "_build" / "jupyter_execute"
    done = []
    for nb in sorted(executed.rglob("*.ipynb")):
        rel = nb.relative_to(executed)
        target = html / "_sources" / rel
        if target.is_file():   # the page's download button points here
            shutil.copyfile(nb, target)
            done.append(rel.as_posix())
    files = source_archive(repo, html / SOURCE_ARCHIVE)
    print(f"downloads: {len(done)} executed notebooks, source archive of {files} files",
          flush=True)
    return {"notebooks": done, "archive_files": files}


def jupyter_book(root: Path, path_output: Path) -> int:
    """Run ``jupyter-book build -W --keep-going`` on ``root``; return its exit code."""
    exe = Path(sys.executable).parent / "jupyter-book"
    cmd = [str(exe) if exe.exists() else "jupyter-book", "build", "-W", "--keep-going",
           "--builder", "html", "--path-output", str(path_output), str(root)]
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)  # Agg would turn the glued figures into text
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("ROBOCAL_IPA_DATA", str(ROOT.parent / "shared" / "data" / "ipa-robot-accuracy"))
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, env=env, cwd=root, stdin=subprocess.DEVNULL).returncode


def build(root: Path, quick: bool, out: Path | None, executed: Path | None = None) -> Path:
    """Build the book at ``root``; return the folder holding its HTML.

    ``executed``: a folder of notebooks already executed with their quick
    parameters, built with execution off (implies ``quick``).
    Raises ``SystemExit`` with jupyter-book's exit code when the build fails.
    """
    assets.fetch_assets()
    root = root.resolve()
    src, scratch = root, None
    quick = quick or executed is not None
    if quick:
        # a fresh folder per build, so that parallel builds (tests) never collide
        (ROOT / ".stage").mkdir(exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=f"quick-{root.name}-", dir=ROOT / ".stage"))
        src = scratch / "src"
        stage_quick(root, src)
        if executed is not None:
            LOG.info("built from executed notebooks: %s",
                     ", ".join(use_executed(src, Path(executed).resolve())))
        link_siblings(root, src)
    ensure_static_link(src)
    # Clean HTML every time: a warning in an unchanged page must not hide.
    html = src / "_build" / "html"
    for old in ("html", "jupyter_execute", ".doctrees"):
        shutil.rmtree(src / "_build" / old, ignore_errors=True)
    start = time.perf_counter()
    code = jupyter_book(src, src)
    print(f"jupyter-book finished with code {code} in {time.perf_counter() - start:.1f} s",
          flush=True)
    if code != 0 or not (html / "index.html").exists():
        if scratch is not None:
            print(f"staged quick book kept for inspection: {src}", flush=True)
        raise SystemExit(code or 1)
    add_downloads(src, html)
    if out is None and quick:
        out = root / "_build" / "quick" / "html"
    if out is not None and out.resolve() != html.resolve():
        out = out.resolve()
        shutil.rmtree(out, ignore_errors=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(html, out)
        html = out
    if scratch is not None:
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"book HTML: {html}{os.sep}index.html", flush=True)
    return html


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true",
                        help="inject each notebook's quick parameters (tests, previews)")
    parser.add_argument("--root", type=Path, default=ROOT,
                        help="book folder with _config.yml and _toc.yml (default: the repo)")
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for the HTML (default: _build/html, "
                             "or _build/quick/html with --quick)")
    parser.add_argument("--executed", type=Path, default=None,
                        help="folder of notebooks already executed with their quick "
                             "parameters: build the quick book from them, execution off")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    build(args.root, args.quick, args.out, args.executed)


if __name__ == "__main__":
    main()
