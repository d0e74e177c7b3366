"""The report's figure: position errors before and after calibration (``robocal report --plot``)."""
from __future__ import annotations

import numpy as np


def error_figure(path, measured, nominal, calibrated, base_origin, title=""):
    """Write a figure of position errors (mm) to ``path`` (format from its suffix: .png, .pdf,
    .svg): their distribution before and after, each axis after, and the error against the
    reach (distance of the measured point from ``base_origin``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    before = np.maximum(np.linalg.norm(nominal - measured, axis=1), 1e-6)    # log axis
    after = np.maximum(np.linalg.norm(calibrated - measured, axis=1), 1e-6)
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    bins = np.linspace(0, max(before.max(), after.max()), 40)
    ax[0].hist(before, bins, alpha=0.6, label=f"nominal (rms {np.sqrt(np.mean(before**2)):.3g})")
    ax[0].hist(after, bins, alpha=0.6, label=f"calibrated (rms {np.sqrt(np.mean(after**2)):.3g})")
    ax[0].set(xlabel="position error (mm)", ylabel="poses", title="distribution")
    ax[0].legend()
    ax[1].boxplot((calibrated - measured).T.tolist(), tick_labels=["x", "y", "z"])
    ax[1].set(ylabel="calibrated model - measured (mm)", title="per axis, calibrated")
    reach = np.linalg.norm(measured - base_origin, axis=1)
    ax[2].scatter(reach, before, s=6, label="nominal")
    ax[2].scatter(reach, after, s=6, label="calibrated")
    ax[2].set(xlabel="distance from the robot base (mm)", ylabel="position error (mm)",
              title="against reach", yscale="log")
    ax[2].legend()
    fig.suptitle(title)
    fig.savefig(path)
    plt.close(fig)
    return path
