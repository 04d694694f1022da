"""Root-locus plots (matplotlib, Agg, imported when a plot is drawn)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from aeroservo.errors import CaseError
from aeroservo.lti.rootlocus import RootLocus

__all__ = ["plot_root_locus"]


def plot_root_locus(
    locus: RootLocus,
    path: str | os.PathLike,
    *,
    title: str | None = None,
    continuous_plane: bool = False,
    dpi: int = 120,
    limits: tuple[float, float, float, float] | None = None,
) -> Path:
    """Draw a root locus to a PNG file (matplotlib, Agg, no global pyplot state).

    Parameters
    ----------
    locus : RootLocus
        From :func:`aeroservo.lti.rootlocus.gain_root_locus`.
    path : str or os.PathLike
        Output file; written atomically (temporary file in the same folder, then replaced).
    title : str, optional
        Figure title.
    continuous_plane : bool
        For a discrete locus, draw ``s = ln(z) / dt`` in the s-plane instead of the z-plane.
    dpi : int
        Resolution [dots per inch].
    limits : (x_min, x_max, y_min, y_max), optional
        Axis limits (e.g. the structural region of the s-plane); default: all points.

    Returns
    -------
    pathlib.Path
        The written file.

    Notes
    -----
    Open-loop poles are crosses, transmission zeros circles, stability changes diamonds;
    discrete loci get the unit circle, continuous ones the imaginary axis.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not isinstance(locus, RootLocus):
        raise CaseError(f"locus is a {type(locus).__name__}; a RootLocus is required")
    target = Path(path)
    if not target.parent.is_dir():
        raise CaseError(f"path = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    z_plane = locus.discrete and not continuous_plane
    branches = locus.branches
    values = (
        branches.eigenvalues if z_plane or not locus.discrete else branches.continuous_eigenvalues
    )

    def to_plane(points: np.ndarray) -> np.ndarray:
        if z_plane or not locus.discrete:
            return points
        with np.errstate(divide="ignore"):
            return np.log(points.astype(complex)) / branches.dt_s

    fig = Figure(figsize=(6.0, 5.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for b in range(values.shape[1]):
        ax.plot(values[:, b].real, values[:, b].imag, lw=1.2)
    poles = to_plane(locus.open_loop_poles)
    ax.plot(poles.real, poles.imag, "kx", ms=8, label="open-loop poles")
    if locus.zeros.size:
        zeros = to_plane(locus.zeros[np.isfinite(locus.zeros)])
        ax.plot(zeros.real, zeros.imag, "ko", mfc="none", ms=7, label="zeros")
    for i, change in enumerate(locus.changes):
        at_change = locus.closed_loop_eigenvalues(change.scale)
        key = np.abs(at_change) if locus.discrete else at_change.real
        crossing_roots = to_plane(at_change[key >= np.max(key) - 1e-9 * max(1.0, abs(np.max(key)))])
        ax.plot(
            crossing_roots.real,
            crossing_roots.imag,
            "D",
            color="tab:red",
            ms=5,
            label="stability change" if i == 0 else None,
        )
    if z_plane:
        theta = np.linspace(0.0, 2.0 * np.pi, 361)
        ax.plot(np.cos(theta), np.sin(theta), "k--", lw=0.8)
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
    else:
        ax.axvline(0.0, color="k", ls="--", lw=0.8)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
    if limits is None:
        ax.set_aspect("equal", adjustable="datalim")
    else:
        ax.set_xlim(limits[0], limits[1])
        ax.set_ylim(limits[2], limits[3])
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            fig.savefig(handle, format="png", dpi=dpi)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target
