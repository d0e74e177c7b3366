"""Gluing many values at once, and the paper's numbers as glue keys.

Examples
--------
>>> published = Published()
>>> published("n_poses", 366)
>>> published("rms_mm", 0.25)
>>> dict(published)
{'n_poses': 366, 'rms_mm': 0.25}
>>> table1_values()["p_generations_100"]
4451
>>> values = paper_values()
>>> values["p_after_10"], values["p_minutes_1000"], values["p_split"]
(0.000506, 490, '315 / 51')
"""
from __future__ import annotations

from collections.abc import Mapping

from robocal import paper

#: the paper's claims and proposals glued as text, ``p_<name lower-cased>``
CLAIMS = ("FIG2_CLAIM", "FIG4_CLAIM", "FIG7_CLAIM", "LSTM_PROPOSAL", "BAYESIAN_PROPOSAL",
          "NONGEOMETRIC_CLAIM", "COMPARISON_DATA")


class Published(dict):
    """Values a chapter publishes as it goes, glued together at its end.

    Call it like a function, ``published(name, value)``; :meth:`glue` glues
    every value in the order they were published. Publishing one name twice
    is an error, so one cell cannot silently overwrite another's number.
    """

    def __call__(self, name: str, value) -> None:
        if not isinstance(name, str) or not name:
            raise ValueError(f"name: expected a non-empty glue key, got {name!r}")
        if name in self:
            raise ValueError(f"name: {name!r} was already published (value {self[name]!r})")
        self[name] = value

    def glue(self, display: bool = True) -> None:
        """Glue every published value (``myst_nb.glue``) under its name."""
        glue_all(self, display=display)


def glue_all(values: Mapping, display: bool = False) -> None:
    """``myst_nb.glue`` every ``name: value`` of ``values``, in their order.

    Parameters
    ----------
    values : mapping
        Glue keys (str) to values.
    display : bool
        Passed to ``glue``: ``False`` stores the value without showing it.
    """
    from myst_nb import glue

    if not isinstance(values, Mapping):
        raise TypeError(f"values: expected a mapping of glue keys to values, got {type(values).__name__}")
    bad = [k for k in values if not isinstance(k, str) or not k]
    if bad:
        raise ValueError(f"values: glue keys must be non-empty strings, got {bad!r}")
    for name, value in values.items():
        glue(name, value, display=display)


def table1_values() -> dict:
    """The paper's Table 1 (``robocal.paper``) under the book's glue keys.

    ``p_before_<n>`` and ``p_after_<n>`` (the paper's "MSE [mm]" before and
    after optimisation), ``p_generations_<n>`` and ``p_minutes_<n>``, for n
    in ``paper.TABLE1_SIZES`` (1000, 100, 10 training poses).
    """
    out = {}
    for n in paper.TABLE1_SIZES:
        out[f"p_before_{n}"] = paper.TABLE1_BEFORE[n]
        out[f"p_after_{n}"] = paper.TABLE1_AFTER[n]
        out[f"p_generations_{n}"] = paper.TABLE1_GENERATIONS[n]
        out[f"p_minutes_{n}"] = paper.TABLE1_MINUTES[n]
    return out


def paper_values() -> dict:
    """The paper's numbers (``robocal.paper``) under the book's ``p_*`` glue keys.

    ``verdict_factor``, Table 1 (:func:`table1_values`), the network search
    (``p_best_mse``, ``p_search_generations``, ``p_search_minutes``),
    ``p_population``, ``p_n_poses``, ``p_split`` (text), ``p_tracker`` (mm),
    ``p_init_range`` (text) and the quoted claims (``p_fig2_claim``, ...).
    Copies of :mod:`robocal.paper`, never re-typed.
    """
    out = {"verdict_factor": paper.VERDICT_FACTOR, **table1_values()}
    out.update(p_best_mse=paper.NETWORK_SEARCH_BEST_MSE,
               p_search_generations=paper.NETWORK_SEARCH_GENERATIONS,
               p_search_minutes=paper.NETWORK_SEARCH_MINUTES,
               p_population=paper.GA_POPULATION, p_n_poses=paper.N_POSES_MEASURED,
               p_split=" / ".join(str(v) for v in paper.SPLIT), p_tracker=paper.TRACKER_ERROR_MM,
               p_init_range="[{:.0e}, {:.0e}]".format(*paper.GA_INIT_RANGE))
    for key in CLAIMS:
        out[f"p_{key.lower()}"] = getattr(paper, key)
    return out
