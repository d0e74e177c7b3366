"""Presentation helpers of the robocal book (not part of the package).

The chapters compute with robocal's public API; this folder holds only the
bookkeeping around it: gluing many values at once, number formatting, and
the Markdown tables several chapters build the same way (the paper's
Table 1 beside ours, the readings of the paper's "MSE [mm]").

The chapters import it as ``from _support import ...``. That works because
their kernels start in the notebook's folder, ``book/``: under papermill
(``tests/nbtools.py`` passes ``cwd=book``), under jupyter-book
(``run_in_temp: false`` in ``_config.yml``; the quick build stages ``book/``
with this folder) and in Jupyter Lab; the kernel, started as
``python -m ipykernel_launcher``, has that folder first on ``sys.path``.
Nothing in :mod:`robocal` imports this folder, and it has no science: the
numbers it formats come from robocal's public API or from :mod:`robocal.paper`.
"""
from .glue import Published, glue_all, paper_values, table1_values
from .tables import (
    markdown_table,
    paper_mse_readings,
    range_text,
    show_markdown,
    show_table,
    table1_markdown,
)

__all__ = ["Published", "glue_all", "markdown_table", "paper_mse_readings", "paper_values",
           "range_text", "show_markdown", "show_table", "table1_markdown", "table1_values"]
