#!/usr/bin/env python3
"""Write the API reference: book/api.md (an index) and one page per subpackage in book/api/.

    .venv/bin/python tools/api_page.py          # rewrite the pages
    .venv/bin/python tools/api_page.py --check  # exit 1 if a page is stale or missing

Names are grouped by the public module that exports them (``robocal``, then
its subpackages in the order of the book, the opt-in modules last), one page
each. Functions and classes are rendered by Sphinx autodoc with napoleon
(numpydoc sections). ``tests/test_api_page.py`` fails when a public name is
missing from the pages.
"""
from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "book" / "api.md"
FOLDER = ROOT / "book" / "api"
#: (module, title), in the order of the book; each module's ``__all__`` is its public API.
MODULES = [
    ("robocal", "What `import robocal` gives"),
    ("robocal.kinematics", "Kinematics, rotations, Jacobians, robot files and URDF"),
    ("robocal.data", "Data sets and measurements"),
    ("robocal.ga", "Genetic algorithm"),
    ("robocal.nn", "Networks"),
    ("robocal.calibration", "Calibration"),
    ("robocal.guards", "Checks after a fit"),
    ("robocal.parallel", "Seeded tasks on executors (process pools, Dask)"),
]


def _where(obj) -> str:
    """Where an object is defined, e.g. ``robocal.calibration.core``."""
    return getattr(obj, "__module__", "") or ""


def _file(name: str) -> str:
    """The page of a module: book/api/<last part>.md (``robocal`` -> top.md)."""
    return "top" if name == "robocal" else name.split(".")[-1]


def pages() -> dict:
    """{path: text} of the index page and the page of every module."""
    sys.path.insert(0, str(ROOT))
    import importlib

    index = ["# API reference", "",
             "Every public name of the `robocal` package, one page per subpackage. `import "
             "robocal`", "gives the names a user needs (`robocal.__all__`); the rest is one "
             "import deeper, in", "the subpackage of its concept; `robocal.paper` holds the "
             "paper's numbers. Each name is", "listed once, where it is exported closest to the "
             "top, with the module that defines it.", "Units: millimetres and radians; an MSE is "
             "in mm² per pose unless its name says `axis`.", "These pages are written by "
             "`tools/api_page.py`.", ""]
    out, seen = {}, set()
    for name, title in MODULES + [("robocal.paper", "The paper's numbers")]:
        module = importlib.import_module(name)
        text = [f"# `{name}`: {title}", ""]
        if name == "robocal.paper":
            text += ["```{eval-rst}", ".. automodule:: robocal.paper", "   :members:",
                     "   :no-value:", "```", ""]
        else:
            names = [n for n in module.__all__ if not inspect.ismodule(getattr(module, n))]
            names = [n for n in names if _key(getattr(module, n), name) not in seen]
            if not names:
                continue
            text += ["```{eval-rst}", f".. currentmodule:: {name}", ""]
            for n in sorted(names, key=str.lower):
                obj = getattr(module, n)
                seen.add(_key(obj, name))
                if inspect.isclass(obj) or inspect.isfunction(obj):
                    kind = "autoclass" if inspect.isclass(obj) else "autofunction"
                    text += [f".. {kind}:: {n}"] + (["   :members:"] if inspect.isclass(obj)
                                                    else [])
                    text += ["", f"   Defined in ``{_where(obj)}``.", ""]
                else:
                    there, as_name = _defining(obj, name)
                    text += [f".. autodata:: {there}.{as_name}", "   :no-value:", "",
                             f"   Exported as ``{name}.{n}``.", ""]
            text += ["```", ""]
        out[FOLDER / f"{_file(name)}.md"] = "\n".join(text)
        index.append(f"- [`{name}`](api/{_file(name)}.md): {title}")
    out[PAGE] = "\n".join(index) + "\n"
    return out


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
    parser.add_argument("--check", action="store_true", help="only check that the pages are current")
    args = parser.parse_args()
    want = pages()
    stale = [p for p, text in want.items() if not p.exists() or p.read_text() != text]
    stale += [p for p in FOLDER.glob("*.md") if p not in want]
    if args.check:
        for p in stale:
            print(f"{p.relative_to(ROOT)} is stale: run tools/api_page.py", file=sys.stderr)
        return 1 if stale else 0
    FOLDER.mkdir(exist_ok=True)
    for p in stale:
        if p in want:
            p.write_text(want[p])
        else:
            p.unlink()
        print(f"wrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
