"""Every book notebook: one parameters cell, declared quick parameters, no stored outputs."""
import pytest
from nbtools import all_notebooks, quick_parameters, stored_clean

NOTEBOOKS = all_notebooks()


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 1


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_quick_parameters_match_parameters_cell(path):
    assert isinstance(quick_parameters(path), dict)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path):
    assert stored_clean(path), f"{path.name} is stored with outputs"


# --- bookkeeping cells are hidden; the paper's Table 1 is never re-typed ---------------------------

import ast  # noqa: E402
import doctest  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402

import nbformat  # noqa: E402
from nbtools import BOOK, prose_keys  # noqa: E402

from robocal import paper  # noqa: E402

sys.path.insert(0, str(BOOK))   # the chapters' kernels start in book/, where _support lives
import _support  # noqa: E402

#: calls that only publish values
GLUE_CALLS = {"glue", "publish", "glue_all"}
#: tags that keep a cell's code from the reader
HIDDEN = {"remove-input", "hide-input", "remove-cell", "hide-cell"}


def _name(call):
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _calls_robocal(node):
    # a call through robocal anywhere in node: the science, not bookkeeping
    for n in ast.walk(node):
        if isinstance(n, ast.Call):
            f = n.func
            while isinstance(f, ast.Attribute):
                f = f.value
            if isinstance(f, ast.Name) and f.id == "robocal":
                return True
    return False


def _glue_count(statements):
    """Glue calls in statements that only glue, assign, format or import; None otherwise."""
    count = 0
    for s in statements:
        if isinstance(s, ast.Expr) and isinstance(s.value, ast.Call) and _name(s.value) in GLUE_CALLS:
            count += 1
        elif isinstance(s, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            if _calls_robocal(s):
                return None
        elif isinstance(s, (ast.FunctionDef, ast.Import, ast.ImportFrom, ast.Pass)):
            continue   # formatting helpers and imports
        elif isinstance(s, (ast.For, ast.If)):
            if _calls_robocal(s.iter if isinstance(s, ast.For) else s.test):
                return None
            inner = _glue_count(s.body + s.orelse)
            if inner is None:
                return None
            count += inner
        else:
            return None   # a print, a display, a plot, a bare expression: output a reader sees
    return count


def glue_only(source: str) -> bool:
    """True when a code cell only glues values (with assignments, formatting, imports)."""
    try:
        tree = ast.parse(source)
    except SyntaxError:   # IPython magics: not bookkeeping by this rule
        return False
    return bool(_glue_count(tree.body))


def test_glue_only_rule():
    # the rule below can fail: glue-only sources are caught, the science and the output are not
    assert glue_only('x = 1.5\nglue("x", f"{x:.2f}", display=False)')
    assert glue_only('for n in (1, 2):\n    glue(f"n_{n}", n, display=False)')
    assert glue_only("published.glue()\n")   # _support.Published.glue: bookkeeping too
    assert glue_only('publish("a", 1)\npublish("b", 2)')
    assert not glue_only('r = robocal.calibrate(robot, q, p)\nglue("rms", r.rms)')
    assert not glue_only('glue("x", 1)\nprint(x)')
    assert not glue_only('x = 1\nx')
    assert not glue_only('import numpy as np')   # nothing glued


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_glue_only_cells_are_hidden(path):
    nb = nbformat.read(path, as_version=4)
    bare = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and glue_only(c.source)
            and not HIDDEN & set(c.metadata.get("tags", []))]
    assert not bare, (f"{path.name}: cells {bare} only glue values; tag them remove-input "
                      "(or hide-input when their output matters)")


#: Table 1 of the paper as it would be re-typed (robocal.paper defines it once)
TABLE1_TYPED = re.compile(
    r"(?<![\w.])(?:" + "|".join(
        [re.escape(f"{v:.2e}".replace("e-0", "e-")) for v in paper.TABLE1_AFTER.values()]
        + [re.escape(f"{v:.2e}") for v in paper.TABLE1_AFTER.values()]
        + [re.escape(repr(v)) for v in paper.TABLE1_AFTER.values()]
        + [re.escape(repr(v)) for v in paper.TABLE1_BEFORE.values()]
        + [f"{v // 1000}[ ,]?{v % 1000:03d}" if v >= 1000 else str(v)
           for v in paper.TABLE1_GENERATIONS.values()]) + r")(?!\w|\.\d)"
    + "|" + r"\b(?:" + "|".join(str(v) for v in paper.TABLE1_MINUTES.values()) + r") ?min")


def test_table1_pattern_can_fail():
    for text in ("after 5.06e-4 mm", "to 5.06e-4.", "(1.34e-04)", "7.92, 8.96", "99 996 generations", "1641 /",
                 "490 min", "took 366 minutes"):
        assert TABLE1_TYPED.search(text), text
    for text in ("366 poses", "17.92", "7.925", "p_after_10:.2e", "1e-4 rad", "16410"):
        assert not TABLE1_TYPED.search(text), text


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_table1_comes_from_robocal_paper(path):
    nb = nbformat.read(path, as_version=4)
    typed = [(i, m.group()) for i, c in enumerate(nb.cells) for m in TABLE1_TYPED.finditer(c.source)]
    assert not typed, (f"{path.name}: Table 1 numbers typed in cells {typed}; read them from "
                       "robocal.paper (code) or glue _support.table1_values() (prose)")


@pytest.mark.parametrize("path", sorted(set(BOOK.glob("*.md")) - {BOOK / "api.md"}), ids=lambda p: p.stem)
def test_table1_not_typed_in_book_pages(path):
    # api.md is written from robocal's docstrings (robocal.paper quotes the table there)
    typed = [m.group() for m in TABLE1_TYPED.finditer(path.read_text())]
    assert not typed, f"{path.name}: Table 1 numbers typed: {typed}"


@pytest.mark.parametrize("name", ["03_ga_calibration", "09_summary", "10_appendix"])
def test_table1_keys_of_the_prose_are_glued_from_robocal_paper(name):
    shown = {k for k in prose_keys(name) if re.fullmatch(r"p_(before|after|generations|minutes)_\d+", k)}
    assert shown, f"{name}: its prose shows no Table 1 value"
    glued = set(_support.table1_values())
    assert shown <= glued, sorted(shown - glued)


# --- book/_support ------------------------------------------------------------------------------

SUPPORT_DOCTESTED = ("glue", "tables", "planar", "kr6", "ga_calibration", "paper_ga", "fig2_curve",
                     "network_robot", "fig7", "few_poses", "ur10", "real_studies", "beyond", "appendix")


@pytest.mark.parametrize("name", SUPPORT_DOCTESTED)
def test_support_doctests(name):
    import importlib
    module = importlib.import_module(f"_support.{name}")
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_support_imports_no_plotting():
    # presentation helpers for tables and glue: neither matplotlib nor robocal's bench
    import subprocess
    code = ("import sys; sys.path.insert(0, 'book'); import _support; "
            "print(sorted(m for m in ('matplotlib.pyplot', 'benchlib', 'ipywidgets') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=BOOK.parent, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_table1_values_are_robocal_paper():
    values = _support.table1_values()
    assert len(values) == 4 * len(paper.TABLE1_SIZES)
    for n in paper.TABLE1_SIZES:
        assert values[f"p_after_{n}"] == paper.TABLE1_AFTER[n]
        assert values[f"p_before_{n}"] == paper.TABLE1_BEFORE[n]
        assert values[f"p_generations_{n}"] == paper.TABLE1_GENERATIONS[n]
        assert values[f"p_minutes_{n}"] == paper.TABLE1_MINUTES[n]
    everything = _support.paper_values()
    assert everything["p_best_mse"] == paper.NETWORK_SEARCH_BEST_MSE
    assert everything["p_split"] == f"{paper.SPLIT[0]} / {paper.SPLIT[1]}"
    assert values.items() <= everything.items()


def test_table1_markdown():
    text = _support.table1_markdown({"after": [("ours", lambda n: f"{n}")],
                                     "minutes": [("ours, s", lambda n: "x"), ("b", lambda n: "y")]})
    lines = text.splitlines()
    assert lines[0] == "| Table 1 row | 1000 | 100 | 10 |" and lines[1] == "|---|---|---|---|"
    assert lines[3] == "| **paper**: MSE after optimization [mm] | 1.34e-04 | 2.04e-04 | 5.06e-04 |"
    assert lines[4] == "| ours | 1000 | 100 | 10 |"
    assert lines[6] == "| **paper**: Optimization time [min] | " + " | ".join(
        str(paper.TABLE1_MINUTES[n]) for n in paper.TABLE1_SIZES) + " |"
    assert len(lines) == 2 + 4 + 1 + 2
    assert _support.table1_markdown({}, sizes=(10,)).splitlines()[2].endswith("| 14.26 |")
    with pytest.raises(ValueError, match="unknown Table 1 rows"):
        _support.table1_markdown({"time": []})
    with pytest.raises(ValueError, match="sizes"):
        _support.table1_markdown({}, sizes=(10, 50))


def test_markdown_table_checks_its_rows():
    assert _support.markdown_table(["a"], []) == "| a |\n|---|"
    with pytest.raises(ValueError, match=r"rows\[1\]: expected 2 cells"):
        _support.markdown_table(["a", "b"], [[1, 2], [3]])
    with pytest.raises(ValueError, match="one line"):
        _support.markdown_table(["a"], [["two\nlines"]])
    with pytest.raises(ValueError, match="header"):
        _support.markdown_table([], [])


def test_range_text_and_readings():
    assert _support.range_text([[3.0, 1.25], [2.0, 9.5]], ".2f") == "1.25–9.50"
    assert _support.range_text([0.5], ".1f", sep=" to ") == "0.5 to 0.5"
    with pytest.raises(ValueError, match="values"):
        _support.range_text([])
    r = _support.paper_mse_readings()
    assert tuple(r) == paper.MSE_UNIT_READINGS
    best = paper.NETWORK_SEARCH_BEST_MSE
    assert r["per-axis mm^2"]["rms"] == pytest.approx((3 * best) ** 0.5, rel=1e-15)
    assert r["per-pose mm^2"]["axis"] == pytest.approx(best / 3, rel=1e-15)
    assert r["RMS mm"]["rms"] == pytest.approx(best, rel=1e-15)
    with pytest.raises(ValueError, match="best"):
        _support.paper_mse_readings(0.0)


def test_published_and_glue_all(monkeypatch):
    import myst_nb
    calls = []
    monkeypatch.setattr(myst_nb, "glue", lambda name, value, display=True: calls.append((name, value, display)))
    p = _support.Published()
    p("a", 1)
    p("b", [2.0])
    with pytest.raises(ValueError, match="'a' was already published"):
        p("a", 3)
    with pytest.raises(ValueError, match="name"):
        p("", 3)
    p.glue()
    assert calls == [("a", 1, True), ("b", [2.0], True)]
    calls.clear()
    _support.glue_all({"x": 0.5})
    assert calls == [("x", 0.5, False)]
    with pytest.raises(TypeError, match="mapping"):
        _support.glue_all([("x", 1)])
    with pytest.raises(ValueError, match="non-empty strings"):
        _support.glue_all({3: 1})


# --- the book as code: short cells, few glued numbers, no local copies of library code -----------

#: longest visible code cell (lines), the parameters cell aside
MAX_CELL_LINES = 15
#: words of prose per glued value, at least
WORDS_PER_GLUE = 80
#: tags that keep a cell's code out of the page entirely (hide-input still shows it on a click)
REMOVED = {"remove-input", "remove-cell"}
GLUE_ROLE = re.compile(r"\{glue(?::\w+)?\}`[^`]*`")


def cell_lines(source: str) -> int:
    """Lines of a code cell as the page shows them (blank lines at its ends dropped)."""
    return len(source.strip("\n").splitlines())


def prose_density(cells) -> tuple:
    """``(words, glued values)`` of the Markdown cells' prose; a glued value counts as no word.

    Rows of Markdown tables (lines starting with ``|``) are not prose and are left out.
    """
    text = "\n".join(line for c in cells if c.cell_type == "markdown" for line in c.source.splitlines()
                     if not line.lstrip().startswith("|"))
    glues = len(GLUE_ROLE.findall(text))
    return len(GLUE_ROLE.sub(" ", text).split()), glues


def local_copies(source: str, names) -> list:
    """Functions a cell defines under a name the package or _support already exports."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return []
    return [n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name in names]


def _library_names() -> set:
    import robocal
    names = set(robocal.__all__)
    for sub in ("nn", "kinematics", "data", "ga", "calibration"):
        names |= set(getattr(getattr(robocal, sub), "__all__", ()))
    return names | {"rms", "mse", "mse_mm2"} | set(_support.__all__)


def test_book_as_code_rules_can_fail():
    assert cell_lines("\na = 1\n\nb = 2\n\n") == 3
    md = [nbformat.v4.new_markdown_cell("one two {glue:text}`x:.2f` three {glue}`y` four")]
    assert prose_density(md) == (4, 2)
    assert prose_density([nbformat.v4.new_markdown_cell("a b\n| {glue}`x` | 1 |\n|---|---|")]) == (2, 0)
    assert local_copies("def rms(a, b):\n    return 0\n", {"rms"}) == ["rms"]
    assert local_copies("def draw(ax):\n    pass\n", {"rms"}) == []


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_visible_code_cells_are_short(path):
    nb = nbformat.read(path, as_version=4)
    long = [(i, cell_lines(c.source)) for i, c in enumerate(nb.cells) if c.cell_type == "code"
            and not {"parameters", *REMOVED} & set(c.metadata.get("tags", []))
            and cell_lines(c.source) > MAX_CELL_LINES]
    assert not long, f"{path.name}: (cell, lines) over {MAX_CELL_LINES}: {long}; move the code to book/_support"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_few_glued_numbers_in_the_prose(path):
    words, glues = prose_density(nbformat.read(path, as_version=4).cells)
    assert glues * WORDS_PER_GLUE <= words, (f"{path.name}: {glues} glued values in {words} words, "
                                             f"more than one per {WORDS_PER_GLUE}; let a table or figure carry them")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_no_local_copies_and_no_hand_built_tables(path):
    nb = nbformat.read(path, as_version=4)
    names = _library_names()
    copies = [(i, f) for i, c in enumerate(nb.cells) if c.cell_type == "code" for f in local_copies(c.source, names)]
    tables = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and "|---" in c.source]
    assert not copies, f"{path.name}: cells define copies of library functions: {copies}"
    assert not tables, f"{path.name}: cells {tables} build Markdown tables; return them from book/_support"
