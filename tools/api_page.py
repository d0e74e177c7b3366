#!/usr/bin/env python3
"""Write book/api.md: the API reference of every public name of ``robocal``.

    .venv/bin/python tools/api_page.py          # rewrite book/api.md
    .venv/bin/python tools/api_page.py --check  # exit 1 if book/api.md is stale

Names are grouped by the module that defines them, modules in the order of the
book (kinematics first, benchmarks last). Functions and classes are rendered by
Sphinx autodoc with napoleon (numpydoc sections); constants are documented from
their ``#:`` comments in the defining module. ``tests/test_api_page.py`` fails
when a public name is missing from the page.
"""
from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "book" / "api.md"
ORDER = [
    ("Kinematics and poses", ["kinematics", "poses", "ur", "planar", "planar_equations"]),
    ("Your own robot: robot files and URDF", ["robot_file", "urdf"]),
    ("Data sets and measurements", ["dataset", "data_ipa", "io", "nongeometric"]),
    ("Identifiability and pose selection", ["identify", "pose_selection"]),
    ("Genetic algorithm", ["ga", "ga_operators"]),
    ("Networks", ["nn", "nn_batch", "nn_batch_model", "nn_search", "sequence", "uncertainty"]),
    ("Calibration", ["calibration", "calibration_methods", "calibration_nn", "joint_maps",
                     "calibration_hybrid", "frames", "compensation", "report"]),
    ("The paper's numbers", ["paper"]),
    ("Notebook widgets", ["widgets"]),
    ("Benchmarks", ["bench", "bench_peers"]),
]


def _defining_module(robocal, name, obj) -> tuple[str, str]:
    """(module, name there) of a public object of ``robocal``."""
    mod = getattr(obj, "__module__", None)
    if (inspect.isclass(obj) or inspect.isfunction(obj)) and mod and mod.startswith("robocal."):
        return mod.split(".", 1)[1], name
    modules = [m for _, mods in ORDER for m in mods]
    for short in modules:
        module = sys.modules.get(f"robocal.{short}")
        if module is not None and vars(module).get(name) is obj:
            return short, name
    for short in modules:                       # re-exported under another name
        module = sys.modules.get(f"robocal.{short}")
        for there, value in vars(module or {}).items():
            if value is obj and not there.startswith("_"):
                return short, there
    return "other", name


def page_text() -> str:
    sys.path.insert(0, str(ROOT))
    import robocal
    names = sorted(n for n in dir(robocal) if not n.startswith("_")
                   and not inspect.ismodule(getattr(robocal, n)))
    by_module: dict[str, list[str]] = {}
    alias: dict[str, str] = {}
    for n in names:
        module, there = _defining_module(robocal, n, getattr(robocal, n))
        by_module.setdefault(module, []).append(n)
        alias[n] = there
    known = {m for _, mods in ORDER for m in mods}
    order = ORDER + ([("Other", sorted(set(by_module) - known))] if set(by_module) - known else [])
    out = ["# API reference", "",
           "Every public name of the `robocal` package, grouped by the module that defines it",
           "(`import robocal` gives them all; `robocal.paper` holds the paper's numbers).",
           "Units: millimetres and radians. This page is written by `tools/api_page.py`.", ""]
    for title, modules in order:
        present = [m for m in modules if by_module.get(m)]
        if not present:
            continue
        out += [f"## {title}", ""]
        for m in present:
            out += [f"### `robocal.{m}`", "", "```{eval-rst}", ".. currentmodule:: robocal", ""]
            for n in by_module[m]:
                obj = getattr(robocal, n)
                if inspect.isclass(obj):
                    out += [f".. autoclass:: {n}", "   :members:", ""]
                elif inspect.isfunction(obj):
                    out += [f".. autofunction:: {n}", ""]
                elif alias[n] == n:
                    out += [f".. autodata:: robocal.{m}.{n}", "   :no-value:", ""]
                else:   # exported under another name
                    out += [f".. autodata:: robocal.{m}.{alias[n]}", "   :no-value:", "",
                            f"   Exported as ``robocal.{n}``.", ""]
            out += ["```", ""]
    paper = ["## `robocal.paper`", "", "```{eval-rst}", ".. automodule:: robocal.paper",
             "   :members:", "   :no-value:", "```", ""]
    return "\n".join(out + paper)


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
