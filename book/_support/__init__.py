"""The robocal book's own code (not part of the package).

The chapters compute with robocal's public API; this folder holds what only the
book needs: each chapter's experiment loops, tables and figures (``planar`` for
chapter 1, ``kr6`` for 2, ``ga_calibration`` and ``paper_ga`` for 3,
``network_robot`` and ``fig2_curve`` for 4, ``fig7`` and ``density`` for 6,
``few_poses``, ``ur10`` and ``real_data`` for 7, ``real_studies`` for 7b,
``beyond`` for 8, ``appendix`` and ``benchmarks`` for the appendix, ``widgets``
for the figure widgets), and the bookkeeping around them: gluing many values at
once, number formatting, and the Markdown tables several chapters build the same
way (the paper's Table 1 beside ours, the readings of the paper's "MSE [mm]"). A chapter
cell calls one of these functions and shows its table or figure.

The chapters import it as ``from _support import ...``. That works because
their kernels start in the notebook's folder, ``book/``: under papermill
(``tests/nbtools.py`` passes ``cwd=book``), under jupyter-book
(``run_in_temp: false`` in ``_config.yml``; the quick build stages ``book/``
with this folder) and in Jupyter Lab; the kernel, started as
``python -m ipykernel_launcher``, has that folder first on ``sys.path``.
Nothing in :mod:`robocal` imports this folder; the numbers it shows come from
robocal's public API or from :mod:`robocal.paper`.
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
