"""Recompute, in a fresh interpreter, numbers a chapter glues, from its ``_support`` helpers.

    python tests/recompute.py 02_kr6_model     # prints {glue key: text/plain} as JSON

The determinism check of the appendix's tests (tests/test_nb_10_appendix.py)
runs this in a subprocess (its own hash seed, a fresh torch) and compares what
it prints with the values the test run's one execution of the chapter glued:
the same seeds must give the same published numbers, bit for bit, without
executing the notebook a second time. Each ``chapter_*`` function repeats its
notebook's set-up cell with the notebook's quick parameters and calls the same
helpers with the same arguments; for chapter 6 it retrains only the networks
behind one glued list (the paper's network at the largest size, every volume),
not the whole study.

Values go through the formatter ``myst_nb.glue`` uses, so the test reads both
sides with the same parser (:func:`nbtools.glued`).
"""
from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _path in (ROOT / "book", ROOT / "tests"):
    sys.path.insert(0, str(_path))

import nbtools  # noqa: E402


def quick_values(name: str) -> dict:
    """The notebook's parameters as its quick run sees them: defaults, then quick overrides."""
    path = nbtools.BOOK / f"{name}.ipynb"
    defaults = {k: ast.literal_eval(v["default"]) for k, v in nbtools.notebook_parameters(path).items()}
    return {**defaults, **nbtools.quick_parameters(path)}


def chapter_02(p: dict) -> dict:
    """Every number chapter 2 glues (its helpers are cheap: all of them)."""
    from _support import kr6

    import robocal

    robot = robocal.kr6r900()
    unit_errors = robocal.random_errors(robot, rng=p["error_seed"])
    out = {**kr6.eq5_check(p["data_seed"]), **kr6.urdf_check(robot, p["data_seed"])}
    before = kr6.workspace_errors(robot, unit_errors, p["n_workspace"], p["data_seed"])
    out.update({k: v for k, v in before.items() if k != "diff"})
    q_ident = robocal.sample_joints(robot, p["n_ident"], rng=p["data_seed"])
    ident = robocal.identifiability(robot, q_ident)
    out.update({"kr6_rank": ident.rank, "kr6_n_null": len(ident.null_directions),
                "kr6_fixed_parameters": [n for n, f in zip(ident.names, ident.free) if not f]})
    out["kr6_rank_off_axis"] = kr6.point_table(robot, q_ident)[1][-1][1]
    return out


def chapter_06(p: dict) -> dict:
    """Chapter 6's data-derived numbers and the paper network's ratio per volume (3 trainings)."""
    import numpy as np
    from _support import density, fig7

    import robocal

    robot = robocal.kr6r900()
    true = robot.with_errors(robocal.random_errors(robot, rng=p["error_seed"]))
    fit = robocal.nn.mlp.LBFGS_CONFIG.replace(epochs=p["max_epochs"], patience=p["patience"],
                                              min_delta=p["min_delta"])
    vol = fig7.make_volumes(robot, true, p["volumes"], p["sizes"], p["n_test"],
                            robocal.deg2rad(p["box_center_deg"]), p["data_seed"])
    archs, _ = fig7.architectures(p["n_draws"], p["arch_seed"], fit, p["paper_network"])
    if not p["paper_network"]:
        raise ValueError("paper_network: chapter 6's check retrains the paper's network; it is off")
    last, paper_net = len(vol.sizes) - 1, len(archs) - 1
    sets = ([vol.train[v] for v in vol.volumes], [vol.test[v] for v in vol.volumes])
    test = np.array([density.retrain(*sets, archs, vol.sizes, (paper_net, i, last),
                                     rng=p["train_seed"])["test_mse"]
                     for i in range(len(vol.volumes))])
    small, full = int(np.argmin(vol.volumes)), int(np.argmax(vol.volumes))
    dens = vol.density(max(vol.sizes))
    return {"nb06_uncorrected": [float(u) for u in vol.uncorrected],
            "nb06_density": [float(d) for d in dens],
            "nb06_density_ratio": float(dens[small] / dens[full]),
            "nb06_n_test": len(vol.test[vol.volumes[0]].q),
            "nb06_paper_net_ratio": [float(r) for r in test / vol.uncorrected]}


CHAPTERS = {"02_kr6_model": chapter_02, "06_data_density": chapter_06}


def recomputed(name: str) -> dict:
    """``{glue key: text/plain}`` of the chapter's recomputed values, as ``myst_nb.glue`` stores them."""
    from IPython.core.formatters import format_display_data
    from IPython.core.interactiveshell import InteractiveShell

    if name not in CHAPTERS:
        raise ValueError(f"name: expected one of {sorted(CHAPTERS)}, got {name!r}")
    values = CHAPTERS[name](quick_values(name))
    InteractiveShell.instance()   # the formatter glue uses needs a shell
    return {k: format_display_data(v)[0]["text/plain"] for k, v in values.items()}


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(f"usage: python {Path(__file__).name} NOTEBOOK (one of {sorted(CHAPTERS)})")
    print(json.dumps(recomputed(sys.argv[1])))
