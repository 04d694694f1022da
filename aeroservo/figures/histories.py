"""Time histories of marches: tip bending, tip twist and aileron deflection (matplotlib)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from aeroservo.results import atomic_write

__all__ = ["plot_march_histories"]


def plot_march_histories(runs: dict, path: str | os.PathLike, *, title: str = "") -> Path:
    """Three stacked panels of the runs' histories (PNG, written atomically).

    Parameters
    ----------
    runs : dict of str -> xarray.Dataset
        Legend label -> run dataset (``tip_bending_pct``, ``tip_twist_rad``,
        ``aileron_deflection_rad`` on ``time`` [s]).
    path : path-like
        Output PNG.
    title : str
        Figure title.

    Returns
    -------
    pathlib.Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for label, ds in runs.items():
        t = ds["time"].values
        axes[0].plot(t, ds["tip_bending_pct"].values, label=label)
        axes[1].plot(t, np.degrees(ds["tip_twist_rad"].values), label=label)
        axes[2].plot(t, np.degrees(ds["aileron_deflection_rad"].values), label=label)
    axes[0].set_ylabel("tip bending [% span]")
    axes[1].set_ylabel("tip twist [deg]")
    axes[2].set_ylabel("aileron [deg]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)
