"""Markdown tables and number formatting shared by the chapters (pandas-free).

Examples
--------
>>> print(markdown_table(["N", "MSE (mm²)"], [[1, "0.5"], [2, "0.25"]]))
| N | MSE (mm²) |
|---|---|
| 1 | 0.5 |
| 2 | 0.25 |
>>> range_text([0.31, 2.5, 1.0], ".1f")
'0.3–2.5'
>>> paper_mse_readings()["per-axis mm^2"]["axis"]
0.73
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from robocal import paper

#: Table 1's rows as the paper prints them, with the format of their numbers
TABLE1_ROWS = (("before", "MSE before optimization [mm]", paper.TABLE1_BEFORE, ""),
               ("after", "MSE after optimization [mm]", paper.TABLE1_AFTER, ".2e"),
               ("generations", "Number of generations", paper.TABLE1_GENERATIONS, ""),
               ("minutes", "Optimization time [min]", paper.TABLE1_MINUTES, ""))


def _cell(value) -> str:
    text = str(value)
    if "\n" in text:
        raise ValueError(f"table cell: expected one line, got {text!r}")
    return text


def markdown_table(header: Sequence, rows: Sequence[Sequence]) -> str:
    """A Markdown (MyST / GFM) table: one header row, a rule, one line per row.

    Parameters
    ----------
    header : sequence
        Column titles (any values; shown with ``str``).
    rows : sequence of sequences
        Cells, already formatted (``str`` is applied); each as long as ``header``.

    Returns
    -------
    str
        ``"| a | b |\\n|---|---|\\n| 1 | 2 |"`` -- no trailing newline.
    """
    header = [_cell(h) for h in header]
    if not header:
        raise ValueError("header: expected at least one column")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for i, row in enumerate(rows):
        row = [_cell(c) for c in row]
        if len(row) != len(header):
            raise ValueError(f"rows[{i}]: expected {len(header)} cells (the header's), got {len(row)}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def show_markdown(text: str) -> None:
    """Display ``text`` as Markdown in the notebook (MyST renders its tables)."""
    from IPython.display import Markdown, display

    display(Markdown(text))


def show_table(header: Sequence, rows: Sequence[Sequence], title: str = "") -> None:
    """Display :func:`markdown_table` (after ``title`` and a blank line, if given)."""
    table = markdown_table(header, rows)
    show_markdown(f"{title}\n\n{table}" if title else table)


def range_text(values, spec: str = ".3g", sep: str = "–") -> str:
    """``"min–max"`` of ``values``, both formatted with ``spec`` (e.g. ``".1f"``)."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("values: expected at least one number")
    return f"{v.min():{spec}}{sep}{v.max():{spec}}"


def table1_markdown(ours: Mapping[str, Sequence[tuple[str, Callable]]],
                    sizes: Sequence[int] = paper.TABLE1_SIZES) -> str:
    """The paper's Table 1 (from :mod:`robocal.paper`) with our rows under each of its rows.

    Parameters
    ----------
    ours : mapping
        For each Table 1 row key (``"before"``, ``"after"``, ``"generations"``,
        ``"minutes"``), a sequence of ``(label, text_of)``: ``text_of(n)`` is our
        cell (str) for ``n`` training poses. Keys left out get no rows of ours.
    sizes : sequence of int
        Columns, in the paper's order by default (1000, 100, 10).

    Returns
    -------
    str
        Markdown: a row "**paper**: <the paper's label>" then ours, for each Table 1 row.

    Examples
    --------
    >>> text = table1_markdown({"after": [("ours", lambda n: f"{1e-4 / n:.1e}")]})
    >>> print(text.splitlines()[2])
    | **paper**: MSE before optimization [mm] | 7.92 | 8.96 | 14.26 |
    >>> print(text.splitlines()[4])
    | ours | 1.0e-07 | 1.0e-06 | 1.0e-05 |
    """
    unknown = set(ours) - {key for key, *_ in TABLE1_ROWS}
    if unknown:
        raise ValueError(f"ours: unknown Table 1 rows {sorted(unknown)}; expected "
                         f"{[key for key, *_ in TABLE1_ROWS]}")
    missing = [n for n in sizes if n not in paper.TABLE1_AFTER]
    if missing:
        raise ValueError(f"sizes: {missing} are not Table 1 columns {paper.TABLE1_SIZES}")
    rows = []
    for key, label, values, spec in TABLE1_ROWS:
        rows.append([f"**paper**: {label}", *(f"{values[n]:{spec}}" for n in sizes)])
        rows += [[text, *(text_of(n) for n in sizes)] for text, text_of in ours.get(key, ())]
    return markdown_table(["Table 1 row", *sizes], rows)


def paper_mse_readings(best: float = paper.NETWORK_SEARCH_BEST_MSE) -> dict:
    """The paper's network MSE (Sect. 3, "0.73 mm") under each reading of its unit.

    Returns
    -------
    dict
        ``{reading: {"axis": per-axis MSE in mm², "rms": RMS of the 3-D distance in mm}}``
        for the readings of ``paper.MSE_UNIT_READINGS``, in that order.
    """
    best = float(best)
    if not best > 0:
        raise ValueError(f"best: expected an MSE > 0, got {best!r}")
    as_axis = {"per-axis mm^2": best, "per-pose mm^2": best / 3, "RMS mm": best ** 2 / 3}
    if tuple(as_axis) != paper.MSE_UNIT_READINGS:
        raise AssertionError("the readings differ from robocal.paper.MSE_UNIT_READINGS")
    return {r: {"axis": v, "rms": float(np.sqrt(3 * v))} for r, v in as_axis.items()}
