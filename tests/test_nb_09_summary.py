"""Chapter 9 (the summary) runs, quotes the paper from robocal.paper, and only shows keys that exist.

Its "ours" and "verdict" cells are cross-page glue roles (``{glue:text}`NB.ipynb::key```): a
key that the named chapter does not glue would break the strict book build, so every one is
checked here against the glue calls in that chapter's source (a literal name, or an f-string
whose pattern matches it).
"""
import ast
import re

import nbformat
import pytest
from nbtools import BOOK, run_notebook

from robocal import paper

ROLE = re.compile(r"\{glue:(?:text|md)\}`(?:([A-Za-z0-9_.-]+\.ipynb)::)?([A-Za-z0-9_]+)(?::[^`]*)?`")


def markdown(name: str) -> list:
    nb = nbformat.read(BOOK / name, as_version=4)
    return [c.source for c in nb.cells if c.cell_type == "markdown"]


def glue_names(name: str) -> tuple:
    """(literal names, f-string regexes) of every ``glue(...)`` call in a notebook.

    A call whose name is a variable (``glue(name, ...)``, e.g. a loop over a dict of values
    filled by a helper) makes every string constant of the notebook's code, and every f-string
    passed first to any call, a possible name.
    """
    nb = nbformat.read(BOOK / name, as_version=4)
    literal, patterns, constants, dynamic = set(), [], set(), False
    any_call = []
    sources = []
    for cell in nb.cells:
        if cell.cell_type != "code" or cell.source.lstrip().startswith("%%"):
            continue                                  # a cell magic is not Python
        sources.append("\n".join(line for line in cell.source.splitlines()
                                  if not line.lstrip().startswith(("%", "!"))))
    # the book/_support modules the chapter imports: the names of the values they return live there
    for src in list(sources):
        try:
            tree = ast.parse(src)
        except SyntaxError:
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == "_support":
                sources += [(BOOK / "_support" / f"{a.name}.py").read_text() for a in node.names
                            if (BOOK / "_support" / f"{a.name}.py").exists()]
    for src in sources:
        try:
            tree = ast.parse(src)
        except SyntaxError:                           # not Python: it glues nothing
            continue
        constants |= {n.value for n in ast.walk(tree)
                      if isinstance(n, ast.Constant) and isinstance(n.value, str)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.JoinedStr):
                any_call.append(_pattern(node.args[0]))
            if isinstance(node, ast.keyword) and node.arg:      # dict(name=value), out.update(name=...)
                constants.add(node.arg)
            if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.JoinedStr):
                any_call.append(_pattern(node.slice))            # values[f"name_{key}"] = ...
            if isinstance(node, ast.DictComp) and isinstance(node.key, ast.JoinedStr):
                any_call.append(_pattern(node.key))              # {f"name_{k}": v for k, v in ...}
            if isinstance(node, ast.Dict):                       # {f"name_{n}": v, ...}
                any_call += [_pattern(k) for k in node.keys if isinstance(k, ast.JoinedStr)]
            if isinstance(node, ast.Call) and _glues_many(node):
                dynamic = True    # book/_support's glue_all(values) or Published.glue()
            if not (isinstance(node, ast.Call) and node.args
                    and getattr(node.func, "id", getattr(node.func, "attr", "")) == "glue"):
                continue
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                literal.add(arg.value)
            elif isinstance(arg, ast.JoinedStr):
                patterns.append(_pattern(arg))
            else:
                dynamic = True
    if dynamic:
        return literal | constants, patterns + any_call
    return literal, patterns


def _glues_many(call: ast.Call) -> bool:
    """A call that glues a whole mapping: ``glue_all(values)`` or ``published.glue()``."""
    name = getattr(call.func, "id", getattr(call.func, "attr", ""))
    return name == "glue_all" or (name == "glue" and not call.args)


def _pattern(fstring: ast.JoinedStr):
    return re.compile("".join(re.escape(v.value) if isinstance(v, ast.Constant)
                              else "[A-Za-z0-9_.]+" for v in fstring.values) + r"\Z")


def roles():
    return [m for text in markdown("09_summary.ipynb") for m in ROLE.findall(text)]


@pytest.fixture(scope="module")
def glued(tmp_path_factory):
    return run_notebook("09_summary", tmp_path_factory.mktemp("nb09"))


def test_every_cross_page_key_is_glued_by_its_chapter():
    cross = [(nb, key) for nb, key in roles() if nb]
    assert len(cross) > 30
    names = {nb: glue_names(nb) for nb in {nb for nb, _ in cross}}
    missing = [f"{nb}::{key}" for nb, key in cross
               if key not in names[nb][0] and not any(p.match(key) for p in names[nb][1])]
    assert not missing, missing


def test_every_cross_page_role_has_a_format_spec():
    # myst-nb splits "NB.ipynb::key" at its last colon: without ":spec" the key is lost
    for text in markdown("09_summary.ipynb"):
        for role in re.findall(r"\{glue:(?:text|md)\}`([^`]*::[^`]*)`", text):
            assert re.fullmatch(r"[A-Za-z0-9_.-]+\.ipynb::[A-Za-z0-9_]+:[^:`]+", role), role


def test_verdicts_come_from_the_chapters():
    verdicts = {key for nb, key in roles() if nb and key.startswith("verdict_")}
    assert {"verdict_fig6", "verdict_fig2_box", "verdict_fig2_full", "verdict_ch8_lstm",
            "verdict_ch8_compliance"} <= verdicts
    assert {f"verdict_table1_{n}" for n in paper.TABLE1_SIZES} <= verdicts


def test_nothing_is_called_reproduced_outside_the_rules():
    cells = markdown("09_summary.ipynb")
    rules = [c for c in cells if "## How a verdict is decided" in c]
    assert len(rules) == 1
    for text in cells:
        if text is not rules[0]:
            assert "reproduced" not in text.lower(), text[:200]


@pytest.mark.notebook
def test_summary_runs_and_quotes_the_paper(glued):
    local = {key for nb, key in roles() if not nb}
    assert local <= set(glued), sorted(local - set(glued))
    assert glued["verdict_factor"] == paper.VERDICT_FACTOR
    for n in paper.TABLE1_SIZES:
        assert glued[f"p_before_{n}"] == paper.TABLE1_BEFORE[n]
        assert glued[f"p_after_{n}"] == paper.TABLE1_AFTER[n]
        assert glued[f"p_generations_{n}"] == paper.TABLE1_GENERATIONS[n]
        assert glued[f"p_minutes_{n}"] == paper.TABLE1_MINUTES[n]
    assert glued["p_best_mse"] == paper.NETWORK_SEARCH_BEST_MSE
    assert glued["p_best_axis_as_axis"] == pytest.approx(paper.NETWORK_SEARCH_BEST_MSE)
    assert glued["p_best_pose_as_rms"] == pytest.approx(paper.NETWORK_SEARCH_BEST_MSE ** 0.5)
    assert glued["p_best_rms_as_rms"] == pytest.approx(paper.NETWORK_SEARCH_BEST_MSE)
    assert glued["p_fig2_claim"] == paper.FIG2_CLAIM
