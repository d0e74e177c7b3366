"""The appendix (performance and reliability) executes, and its table of tests cannot go stale.

No timing is asserted here (timings belong to the machine that measures them):
the checks are that every measurement produced a sensible number, that the
race histories behave, and that every pytest node id the page cites exists.
"""
import ast
import json
import math
import re
import subprocess
import sys

import benchlib as bench
import nbformat
import pytest
from nbtools import BOOK, ROOT, plain_value, run_notebook

PAGE = BOOK / "10_appendix.ipynb"
NODE_ID = re.compile(r"\b(tests/[\w/]+\.py)((?:::\w+)+)")


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("10_appendix", tmp_path_factory.mktemp("nb10"))


def finite_positive(x):
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


@pytest.mark.notebook
def test_forward_kinematics_rates(glued):
    assert glued["fk_poses"] > 0
    assert finite_positive(glued["fk_rate_robocal"])
    assert glued["fk_max_deviation"] < 1e-9          # the peers compute the same robot (mm)
    if bench.peer_available("roboticstoolbox"):
        assert finite_positive(glued["fk_rate_ets"]) and finite_positive(glued["fk_ratio_ets"])
        assert math.isclose(glued["fk_ratio_ets"],
                            glued["fk_rate_robocal"] / glued["fk_rate_ets"], rel_tol=1e-9)
    if bench.peer_available("pytorch_kinematics"):
        assert finite_positive(glued["fk_rate_pk"]) and finite_positive(glued["fk_ratio_pk"])


@pytest.mark.notebook
def test_optimiser_race(glued):
    sizes, targets = glued["race_sizes"], glued["race_targets"]
    assert sizes and all(n in bench.PAPER_TABLE1 for n in sizes)
    for n, target in zip(sizes, targets):
        assert math.isclose(target, 3 * bench.PAPER_TABLE1[n])
    # the quick run caps by generations, not seconds: who reaches the target is the same under any load
    cap = glued["race_max_generations"]
    assert cap > 0 and glued["race_max_seconds"] == -1.0 and glued["race_cap"] == f"{cap} generations"
    ran = [m for m in bench.RACE_METHODS if f"race_seconds_{m}" in glued]
    assert "ga" in ran and "de" in ran
    for m in ran:
        assert all(1 <= g <= cap for g in glued[f"race_generations_{m}"])
    for m in bench.RACE_METHODS:
        times = glued[f"race_time_{m}"]
        assert len(times) == len(sizes)
        assert all(t == -1.0 or t > 0 for t in times)
        if m != "ga":
            assert len(glued[f"race_ratio_{m}"]) == len(sizes)
    assert all(t > 0 for t in glued["race_time_ga"])        # the GA reaches Table 1's accuracy
    for m in bench.RACE_METHODS:
        if m in ran and m != "ga":
            for r in glued[f"race_ratio_{m}"]:
                assert finite_positive(r)
    for m in ran:
        seconds, train, val = (glued[f"race_{k}_{m}"] for k in ("seconds", "train_mse", "val_mse"))
        assert len(seconds) == len(train) == len(val) >= 2
        assert all(b >= a for a, b in zip(seconds, seconds[1:]))     # wall time runs forward
        assert all(b <= a for a, b in zip(train, train[1:]))         # best so far never worsens
        assert all(math.isfinite(v) and v > 0 for v in val)
        assert train[-1] < train[0] and val[-1] < val[0]             # every method makes progress


@pytest.mark.notebook
def test_training_speedup(glued):
    hidden = glued["train_hidden"]
    assert hidden and all(isinstance(h, list) for h in hidden)
    for key in ("train_sequential_s", "train_batched_s", "train_ratio"):
        assert len(glued[key]) == len(hidden)
        assert all(finite_positive(v) for v in glued[key])
    for seq, bat, ratio in zip(glued["train_sequential_s"], glued["train_batched_s"],
                               glued["train_ratio"]):
        assert math.isclose(ratio, seq / bat, rel_tol=1e-6)
    assert glued["train_max_weight_diff"] < 1e-6      # batched and sequential: the same networks


@pytest.mark.notebook
def test_the_live_mistakes_name_their_argument(glued):
    messages = glued["mistake_messages"]
    assert [m.split(":")[0] for m in messages] == ["measured", "measured", "method", "q", "q"]
    assert "metres" in messages[0] and "transposed" in messages[1]
    assert "'lm'" in messages[2] and "rows [4]" in messages[4]
    assert glued["duplicate_warning"].startswith("q: 2 duplicated poses")
    assert finite_positive(glued["appendix_seconds"])


# --- determinism of whole pages ------------------------------------------------------------

@pytest.mark.notebook
@pytest.mark.parametrize("name, keys", [
    ("02_kr6_model", None),
    ("06_data_density", {"nb06_uncorrected", "nb06_density", "nb06_density_ratio", "nb06_n_test",
                         "nb06_paper_net_ratio"}),
])
def test_a_page_recomputed_in_a_fresh_process_publishes_the_same_numbers(name, keys, tmp_path):
    """A fresh interpreter (tests/recompute.py: its own hash seed, a fresh torch) calling the
    page's helpers with its quick parameters gets exactly the numbers the page glued.

    The page's side is the test run's one execution of it (nbtools.run_notebook);
    the other side repeats the page's set-up and its helper calls, for chapter 2
    every glued number (``keys`` None), for chapter 6 those of ``keys``: the data
    of every volume and the paper's network trained again in each (torch), not
    the whole study. The two pages publish no wall-clock times.
    """
    page = run_notebook(name, tmp_path)
    proc = subprocess.run([sys.executable, str(ROOT / "tests" / "recompute.py"), name],
                          capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr[-3000:]
    again = {k: plain_value(v) for k, v in json.loads(proc.stdout).items()}
    expected = set(page) if keys is None else keys
    assert set(again) == expected, (f"{name}: tests/recompute.py gives {sorted(set(again) - expected)} "
                                    f"beyond, and lacks {sorted(expected - set(again))} of, the keys "
                                    "it is to check (the page's glue changed? update it)")
    different = sorted(k for k in again if again[k] != page[k])
    assert not different, (f"{name}: recomputed values differ from the page's: "
                           + "; ".join(f"{k}: {page[k]!r} != {again[k]!r}" for k in different))


# --- the reliability table: every node id must exist -------------------------------------

def page_node_ids() -> list[tuple[str, tuple[str, ...]]]:
    """(file, (name, ...)) of every ``tests/...py::name`` in the page's markdown cells."""
    nb = nbformat.read(PAGE, as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    return [(path, tuple(names.split("::")[1:])) for path, names in NODE_ID.findall(text)]


def defines(tree: ast.AST, names: tuple[str, ...]) -> bool:
    """True if the module ``tree`` defines ``names[0]`` (and, in it, ``names[1]``, ...)."""
    body = tree.body
    for name in names:
        found = [n for n in body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                   ast.ClassDef)) and n.name == name]
        if not found:
            return False
        body = getattr(found[0], "body", [])
    return True


def test_the_page_cites_node_ids():
    ids = page_node_ids()
    assert len(ids) >= 40
    files = {path for path, _ in ids}
    for path in ("tests/test_reliability.py", "tests/test_determinism.py",
                 "tests/test_properties.py", "tests/test_io.py", "tests/test_data_ipa.py"):
        assert path in files


@pytest.mark.parametrize("path, names", page_node_ids(),
                         ids=lambda v: v if isinstance(v, str) else "::".join(v))
def test_every_node_id_of_the_page_exists(path, names):
    file = ROOT / path
    assert file.is_file(), f"{path} does not exist"
    tree = ast.parse(file.read_text(encoding="utf-8"))
    assert defines(tree, names), f"{path} defines no {'::'.join(names)}"
    assert names[-1].startswith("test_") or names[-1].startswith("Test")


def test_the_node_id_pattern():
    text = "see `tests/test_x.py::test_a`, `tests/sub/test_y.py::TestC::test_d` and tests/z.md"
    assert NODE_ID.findall(text) == [("tests/test_x.py", "::test_a"),
                                     ("tests/sub/test_y.py", "::TestC::test_d")]
    tree = ast.parse("class TestC:\n    def test_d(self): pass\ndef test_a(): pass\n")
    assert defines(tree, ("test_a",)) and defines(tree, ("TestC", "test_d"))
    assert not defines(tree, ("test_b",)) and not defines(tree, ("TestC", "test_a"))
