"""The benchmarks' library for the appendix: ``benchmarks/benchlib.py`` of this repository.

The peer races and rates are not part of the package; they live beside the
benchmark scripts.  The appendix reaches them through this module, which puts
the repository's ``benchmarks/`` folder on ``sys.path`` (the folder is found
from the installed package, an editable install of this clone, or from
``ROBOCAL_BENCHMARKS``).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path


def benchmarks_dir() -> Path:
    """The ``benchmarks/`` folder of this clone (``ROBOCAL_BENCHMARKS`` overrides it)."""
    if os.environ.get("ROBOCAL_BENCHMARKS"):
        folder = Path(os.environ["ROBOCAL_BENCHMARKS"])
    else:
        import robocal
        folder = Path(robocal.__file__).resolve().parents[1] / "benchmarks"
    if not (folder / "benchlib.py").is_file():
        raise FileNotFoundError(f"{folder}: no benchlib.py; set ROBOCAL_BENCHMARKS to the "
                                "repository's benchmarks/ folder")
    return folder


if str(benchmarks_dir()) not in sys.path:
    sys.path.insert(0, str(benchmarks_dir()))

import benchlib as bench  # noqa: E402

__all__ = ["bench", "benchmarks_dir"]
