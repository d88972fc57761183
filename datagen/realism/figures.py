"""Histograms of the realism report: the simulated and the measured windows of each
class compared, for the key statistics."""
from __future__ import annotations

from pathlib import Path
from typing import BinaryIO

import numpy as np
import pandas as pd

from ..dataset import FAULT_TYPES
from .statistics import KEY_STATISTICS

BINS = 30


def plot_histograms(windows: pd.DataFrame, out: str | Path | BinaryIO, format: str = "png",
                    statistics: tuple[str, ...] = KEY_STATISTICS) -> None:
    """One row per class with measured windows, one panel per statistic: the simulated
    windows' histogram (grey) and each measured dataset's (a line each), as densities.

    Parameters
    ----------
    windows : pandas.DataFrame
        Realism.windows (side, dataset, fault_type and the statistics).
    out : str, Path or binary file
        Where the figure goes.
    format : str
        png, pdf or svg.
    statistics : tuple of str
        The statistics drawn, one column each.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    measured = windows[windows["side"] == "measured"]
    simulated = windows[windows["side"] == "simulated"]
    classes = [c for c in FAULT_TYPES if c in set(measured["fault_type"])
               and c in set(simulated["fault_type"])]
    names = list(dict.fromkeys(measured["dataset"]))
    fig, axes = plt.subplots(max(1, len(classes)), len(statistics), squeeze=False,
                             figsize=(2.6 * len(statistics), 2.2 * max(1, len(classes))))
    for row, label in zip(axes, classes):
        for ax, name in zip(row, statistics):
            sim = simulated.loc[simulated["fault_type"] == label, name].to_numpy(float)
            parts = [measured.loc[(measured["fault_type"] == label)
                                  & (measured["dataset"] == d), name].to_numpy(float)
                     for d in names]
            finite = np.concatenate([sim, *parts])
            finite = finite[np.isfinite(finite)]
            if finite.size == 0:
                ax.set_axis_off()
                continue
            edges = np.histogram_bin_edges(finite, BINS)
            ax.hist(sim[np.isfinite(sim)], edges, density=True, color="0.75", label="simulated")
            for dataset, values in zip(names, parts):
                if np.isfinite(values).any():
                    ax.hist(values[np.isfinite(values)], edges, density=True, histtype="step",
                            lw=1.3, label=dataset)
            ax.set_title(f"{label}: {name}", fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_yticks([])
    if classes:
        axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out, dpi=90, format=format)
    plt.close(fig)
