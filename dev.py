#!/usr/bin/env python3
"""One entry point for the things a reader does with this clone.

    python3 dev.py book      # set up .venv, build the whole book into _build/html
    python3 dev.py test      # set up .venv (and Chromium), run the whole test suite
    python3 dev.py install   # only set up: .venv, its requirements, Chromium

    python3 dev.py book --quick           # quick parameters -> _build/quick/html
    python3 dev.py test -- -m "not browser" -x   # anything after "--" goes to pytest

The test suite runs on ``TEST_WORKERS`` pytest-xdist workers, one test file
per worker at a time (``--dist loadfile``: a notebook's tests and its one
execution stay together), notebook files first, heaviest first
(tests/conftest.py); ``-n 0`` after ``--`` runs it in one process.

Each command creates ``.venv`` next to this file on first use and installs
``requirements.txt`` and ``requirements-bench.txt`` (the peers the appendix
compares against) into it (again only when those files change), so the
only thing a fresh machine needs is Python 3.11.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / "python"
REQUIREMENTS = ("requirements.txt", "requirements-bench.txt")
#: per test, setup included (a notebook's first test executes it; the browser test builds
#: the book): only a guard against a hang, far above what a loaded machine needs
TEST_TIMEOUT_S = 3000
TEST_WORKERS = 2       # pytest-xdist workers: this machine's two cores


def run(cmd: list[str | Path], **kwargs) -> None:
    """Run a command, echoing it, and stop with its exit code if it fails.

    Standard input is closed: nothing here may wait for an answer (CI has none).
    """
    print("+", " ".join(str(c) for c in cmd), flush=True)
    kwargs.setdefault("stdin", subprocess.DEVNULL)
    proc = subprocess.run([str(c) for c in cmd], **kwargs)
    if proc.returncode != 0:
        sys.exit(proc.returncode)


def ensure_venv() -> None:
    """Create ``.venv`` and install the pinned requirements plus robocal itself."""
    if sys.version_info[:2] != (3, 11):
        print(f"warning: robocal is pinned for Python 3.11, this is {sys.version.split()[0]}")
    if not PY.exists():
        run([sys.executable, "-m", "venv", VENV])
    req = b"".join((ROOT / name).read_bytes() for name in REQUIREMENTS + ("pyproject.toml",))
    stamp = VENV / ".robocal-installed"
    digest = hashlib.sha256(req).hexdigest()
    if stamp.exists() and stamp.read_text() == digest:
        return
    # --no-compile: no bytecode for the whole environment up front (some 14 000 files, over
    # a minute of CPU); Python compiles a module the first time it is imported (a few hundred
    # of them) and keeps that in the venv
    pip = [PY, "-m", "pip", "install", "-q", "--disable-pip-version-check",
           "--progress-bar", "off", "--no-compile"]
    # one resolution: the pins and the peers of the appendix's comparisons, constrained by
    # the pins so that no peer replaces one (torch above all)
    run([*pip, "-r", ROOT / "requirements.txt", "-r", ROOT / "requirements-bench.txt",
         "-c", ROOT / "requirements.txt"])
    # robocal itself, built with the venv's setuptools (torch requires it) rather than in a
    # fresh isolated build environment of its own
    isolated = subprocess.run([PY, "-c", "import setuptools"], stdin=subprocess.DEVNULL,
                              capture_output=True).returncode != 0
    run([*pip, "--no-deps", *([] if isolated else ["--no-build-isolation"]), "-e", ROOT])
    stamp.write_text(digest)


def venv_env() -> dict[str, str]:
    """Environment for commands run inside the venv (its bin first on PATH)."""
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env["VIRTUAL_ENV"] = str(VENV)
    env.pop("MPLBACKEND", None)  # Agg here turns glued figures into text
    # one BLAS thread: the fits are many small solves, and on two shared cores OpenBLAS's
    # own threads made them several times slower (a user's setting wins)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


def ensure_chromium() -> None:
    """Install Debian's chromium for the browser test when it is missing."""
    if Path("/usr/bin/chromium").exists():
        return
    if shutil.which("apt-get") and os.geteuid() == 0:
        run(["apt-get", "update", "-q"])
        run(["apt-get", "install", "-y", "-q", "chromium"],
            env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    else:
        print("warning: /usr/bin/chromium is missing (apt-get install chromium); "
              "the browser test will be skipped")


def cmd_book(args: argparse.Namespace) -> None:
    ensure_venv()
    build = [PY, ROOT / "tools" / "build_book.py"]
    if args.quick:
        build.append("--quick")
    if args.out:
        build += ["--out", Path(args.out).resolve()]
    run(build, env=venv_env(), cwd=ROOT)


def cmd_install(args: argparse.Namespace) -> None:
    """Set up only: .venv with the pinned requirements and robocal, and Chromium."""
    ensure_venv()
    ensure_chromium()
    print(f"ready: {PY} (robocal, the book's and the tests' requirements); "
          "python3 dev.py book | test", flush=True)


def workers_given(extra: list[str]) -> bool:
    """True when the pytest arguments choose the workers themselves (-n, or no xdist)."""
    for i, arg in enumerate(extra):
        if arg in ("-n", "--numprocesses") or arg.startswith(("--numprocesses=", "--dist")):
            return True
        if arg.startswith("-n") and (arg[2:].lstrip("=").isdigit() or arg[2:] == "auto"):
            return True
        if arg == "-p" and i + 1 < len(extra) and extra[i + 1] == "no:xdist":
            return True
        if arg == "-pno:xdist":
            return True
    return False


def cmd_test(args: argparse.Namespace) -> None:
    ensure_venv()
    ensure_chromium()
    extra = list(args.pytest_args)
    if extra[:1] == ["--"]:
        extra = extra[1:]
    # pytest-xdist: whole files per worker, in the collection's order (tests/conftest.py
    # puts the notebook files first), so the longest work starts first
    workers = [] if workers_given(extra) else ["-n", str(TEST_WORKERS), "--dist", "loadfile",
                                               "--no-loadscope-reorder"]
    # --timeout (pytest-timeout): one hung test fails alone instead of stalling the run
    run([PY, "-m", "pytest", "-ra", "--durations=10", f"--timeout={TEST_TIMEOUT_S}", *workers,
         *extra], env=venv_env(), cwd=ROOT)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    book = sub.add_parser("book", help="build the whole book into _build/html")
    book.add_argument("--quick", action="store_true",
                      help="use each notebook's quick parameters (for tests)")
    book.add_argument("--out", default=None,
                      help="folder for the HTML (default _build/html, or _build/quick/html)")
    book.set_defaults(func=cmd_book)
    test = sub.add_parser("test", help="run the test suite")
    test.add_argument("pytest_args", nargs=argparse.REMAINDER,
                      help="extra arguments passed to pytest")
    test.set_defaults(func=cmd_test)
    install = sub.add_parser("install", help="only set up .venv (requirements, robocal) "
                                             "and Chromium")
    install.set_defaults(func=cmd_install)
    args = parser.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
