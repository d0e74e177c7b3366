"""The paper's numbers and settings, defined once, each with its place in the paper.

Turković, Švaco and Jerbić (2020), *Intelligent Algorithms for Non-parametric
Robot Calibration*, ICINCO 2020. Every value below is quoted from the paper's
text; the comment after it says where. Nothing here is a result of robocal.

Units are the paper's own labels: its Table 1 and Sect. 3 print "MSE [mm]" /
"mm" for mean squared errors. What that unit means (per-axis mm², per-pose
mm², or an RMS in mm) is not stated in the paper; chapter 3 of the book lays
out the readings and tests them (:data:`MSE_UNIT_READINGS`).

Examples
--------
>>> from robocal import paper
>>> paper.TABLE1_AFTER[1000], paper.TABLE1_GENERATIONS[10]
(0.000134, 99996)
>>> paper.SPLIT, paper.NETWORK_SEARCH_BEST_MSE
((315, 51), 0.73)
"""
from __future__ import annotations

from types import MappingProxyType

#: Table 1, column order of the paper (1000, 100, 10); keyed here by data-set size.
TABLE1_SIZES = (1000, 100, 10)
#: Table 1, row "MSE before optimization [mm]".
TABLE1_BEFORE = MappingProxyType({1000: 7.92, 100: 8.96, 10: 14.26})
#: Table 1, row "MSE after optimization [mm]" (also Sect. 3, Fig. 6 text).
TABLE1_AFTER = MappingProxyType({1000: 1.34e-4, 100: 2.04e-4, 10: 5.06e-4})
#: Table 1, row "Number of generations".
TABLE1_GENERATIONS = MappingProxyType({1000: 1641, 100: 4451, 10: 99996})
#: Table 1, row "Optimization time [min]".
TABLE1_MINUTES = MappingProxyType({1000: 490, 100: 134, 10: 366})
#: Sect. 3: Fig. 5 shows "only the first 1641 generations".
FIG5_GENERATIONS_SHOWN = 1641

#: Sect. 3: "Every individual of the population consisted of 24 numbers in the
#: range of [10^-8, 10^-2]" -- the initialisation range of the GA's individuals.
GA_INIT_RANGE = (1e-8, 1e-2)
#: Sect. 3: "30 in each new generation".
GA_POPULATION = 30
#: Sect. 2, pseudocode lines 6-8: the operator order of the paper's GA.
GA_OPERATOR_ORDER = ("selection", "mutation", "recombination")

#: Sect. 2: "A total of 366 robot positions were measured".
N_POSES_MEASURED = 366
#: Sect. 2: "the training set with 315 ... and the test set with 51".
SPLIT = (315, 51)
#: Sect. 2: FARO ION laser tracker, "mean percentage error of 0.018 mm".
TRACKER_ERROR_MM = 0.018
#: Sect. 2: the network -- two hidden layers of 50, tanh and linear activations,
#: mean absolute error loss, Adam, staircase exponential decay, normalised data.
NETWORK = MappingProxyType({"hidden": (50, 50), "activation": "tanh",
                            "output_activation": "linear", "loss": "mae",
                            "optimizer": "adam", "schedule": "staircase exponential decay",
                            "normalised": True})
#: Sect. 2, Fig. 2 text: "the distribution of the error after optimization got
#: smaller by an order of magnitude".
FIG2_CLAIM = "smaller by an order of magnitude"
#: Sect. 2, Fig. 4 text: the articulated robot's network performance "with more
#: than two links significantly decreased by two orders of magnitude".
FIG4_CLAIM = "significantly decreased by two orders of magnitude"
#: Sect. 3, Fig. 6 text: "The mean squared error for the best-ranked neural
#: network after 500 epochs was 0.73 mm".
NETWORK_SEARCH_BEST_MSE = 0.73
#: Sect. 3: "Time needed for reaching the 500th generation was 166 minutes".
NETWORK_SEARCH_GENERATIONS = 500
NETWORK_SEARCH_MINUTES = 166
#: Sect. 3, Fig. 7 text: a random network "reached the desired accuracy for the
#: dataset in the small volume because of the largest density of the data".
FIG7_CLAIM = "reached the desired accuracy for the dataset in the small volume"
#: Sect. 4, the first proposal: "By using recurrent networks such as the LSTM (Long
#: Short-Term Memory), which process entire sequences of data, it might be possible to
#: address this issue" (errors that depend on the former movement of the robot).
LSTM_PROPOSAL = "it might be possible to address this issue"
#: Sect. 4, the second proposal: "The use of Bayesian Neural Networks might also produce
#: better approximations on smaller datasets".
BAYESIAN_PROPOSAL = "might also produce better approximations on smaller datasets"
#: Sect. 1: non-geometric errors (compliance, backlash, thermal effects) are hard to
#: model parametrically, "but they can be corrected with non-parametric calibration".
NONGEOMETRIC_CLAIM = "they can be corrected with non-parametric calibration"
#: Sect. 4: "The comparison of the non-parametric and the parametric optimization was
#: made on a simulated dataset" -- while Sect. 2's 366 poses are tracker measurements.
COMPARISON_DATA = "made on a simulated dataset"

#: The readings of the paper's "MSE [mm]" that chapter 3 tests.
MSE_UNIT_READINGS = ("per-axis mm^2", "per-pose mm^2", "RMS mm")


# --- verdicts: how the book decides whether a paper number is reproduced --------------

#: A value is "reproduced" when ours lies within this factor of the paper's
#: (either way), in the same unit reading; farther off it "diverges".
VERDICT_FACTOR = 3.0


def verdict_value(ours: float, theirs: float, factor: float = VERDICT_FACTOR) -> str:
    """The book's rule for a number: ``"reproduced"`` within ``factor`` of the paper's.

    Parameters
    ----------
    ours, theirs : float
        Our value and the paper's, in the same unit reading (both > 0).
    factor : float
        Largest ratio, either way, still called reproduced (default :data:`VERDICT_FACTOR`).

    Returns
    -------
    str
        ``"reproduced (x0.84)"``, ``"diverges (x12.3)"`` (the ratio ours / paper) or
        ``"not measured"`` when ``ours`` is NaN (for example without the data).

    Examples
    --------
    >>> verdict_value(4.0e-4, 5.06e-4)
    'reproduced (×0.79)'
    >>> verdict_value(21.2, 0.73)
    'diverges (×29)'
    """
    ours, theirs, factor = float(ours), float(theirs), float(factor)
    if not (theirs > 0 and factor >= 1):
        raise ValueError(f"theirs, factor: expected theirs > 0 and factor >= 1, "
                         f"got {theirs!r}, {factor!r}")
    if ours != ours:
        return "not measured"
    if ours <= 0:
        raise ValueError(f"ours: expected a value > 0, got {ours!r}")
    ratio = ours / theirs
    word = "reproduced" if 1 / factor <= ratio <= factor else "diverges"
    return f"{word} (×{ratio:.2g})"


def verdict_claim(holds, claim: str = "") -> str:
    """The book's rule for a qualitative claim: ``"holds"`` / ``"does not hold"``.

    ``holds`` is the outcome of the test the chapter states next to the claim
    (for example "test RMS at least 10× below the uncorrected RMS" for
    :data:`FIG2_CLAIM`); NaN or None gives ``"not measured"``.

    Examples
    --------
    >>> verdict_claim(True), verdict_claim(False), verdict_claim(None)
    ('holds', 'does not hold', 'not measured')
    """
    if holds is None or (isinstance(holds, float) and holds != holds):
        return "not measured"
    text = "holds" if bool(holds) else "does not hold"
    return f"{text} ({claim})" if claim else text
