#!/usr/bin/env python3
"""Write book/api.md: the API reference of every public name of ``robocal``.

    .venv/bin/python tools/api_page.py          # rewrite book/api.md
    .venv/bin/python tools/api_page.py --check  # exit 1 if book/api.md is stale

Names are grouped by the public module that exports them (``robocal``, then
its subpackages in the order of the book, the opt-in modules last). Functions
and classes are rendered by Sphinx autodoc with napoleon (numpydoc sections).
``tests/test_api_page.py`` fails when a public name is missing from the page.
"""
from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "book" / "api.md"
#: (module, title), in the order of the book; each module's ``__all__`` is its public API.
MODULES = [
    ("robocal", "What `import robocal` gives"),
    ("robocal.kinematics", "Kinematics, rotations, Jacobians, robot files and URDF"),
    ("robocal.data", "Data sets and measurements"),
    ("robocal.ga", "Genetic algorithm"),
    ("robocal.nn", "Networks"),
    ("robocal.calibration", "Calibration"),
    ("robocal.parallel", "Seeded tasks on executors (process pools, Dask)"),
]


def _where(obj) -> str:
    """Where an object is defined, e.g. ``robocal.calibration.core``."""
    return getattr(obj, "__module__", "") or ""


def page_text() -> str:
    sys.path.insert(0, str(ROOT))
    import importlib

    out = ["# API reference", "",
           "Every public name of the `robocal` package. `import robocal` gives the names a user",
           "needs (`robocal.__all__`); the rest is one import deeper, in the subpackage of its",
           "concept (`robocal.kinematics`, `robocal.data`, ...); `robocal.paper` holds the paper's",
           "numbers. Each name is listed once, where it is exported closest to the top, with the",
           "module that defines it. Units: millimetres and radians; an MSE is in mm² per pose",
           "unless its name says `axis`. This page is written by `tools/api_page.py`.", ""]
    seen = set()
    for name, title in MODULES:
        module = importlib.import_module(name)
        names = [n for n in module.__all__ if not inspect.ismodule(getattr(module, n))]
        names = [n for n in names if _key(getattr(module, n), name) not in seen]
        if not names:
            continue
        out += [f"## `{name}`: {title}", "", "```{eval-rst}", f".. currentmodule:: {name}", ""]
        for n in sorted(names, key=str.lower):
            obj = getattr(module, n)
            seen.add(_key(obj, name))
            if inspect.isclass(obj) or inspect.isfunction(obj):
                kind = "autoclass" if inspect.isclass(obj) else "autofunction"
                out += [f".. {kind}:: {n}"] + (["   :members:"] if inspect.isclass(obj) else [])
                out += ["", f"   Defined in ``{_where(obj)}``.", ""]
            else:
                there, as_name = _defining(obj, name)
                out += [f".. autodata:: {there}.{as_name}", "   :no-value:", "",
                        f"   Exported as ``{name}.{n}``.", ""]
        out += ["```", ""]
    paper = ["## `robocal.paper`", "", "```{eval-rst}", ".. automodule:: robocal.paper",
             "   :members:", "   :no-value:", "```", ""]
    return "\n".join(out + paper)


def _key(obj, package: str):
    """What identifies a documented object: the object for classes and functions, the
    (module, name) that defines it for constants (equal numbers are not one constant)."""
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return id(obj)
    return _defining(obj, package)


def _defining(obj, package: str) -> tuple[str, str]:
    """(module, name there) of a constant exported by ``package``: the leaf module holding it."""
    for mod_name in sorted(sys.modules):
        module = sys.modules[mod_name]
        if not mod_name.startswith("robocal.") or module is None or \
                getattr(module, "__file__", "").endswith("__init__.py"):
            continue
        for there, value in vars(module).items():
            if value is obj and not there.startswith("_"):
                return mod_name, there
    return package, "?"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only check that the page is current")
    args = parser.parse_args()
    text = page_text()
    if args.check:
        if not PAGE.exists() or PAGE.read_text() != text:
            print(f"{PAGE.relative_to(ROOT)} is stale: run tools/api_page.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text)
    print(f"wrote {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
