"""Root-locus plots (matplotlib, Agg, imported when a plot is drawn)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from aeroservo.aeroelastic.wing_loci import WingGainLocus, WingSpeedLocus
from aeroservo.errors import CaseError
from aeroservo.lti.rootlocus import RootLocus
from aeroservo.results import atomic_write

__all__ = [
    "PLOT_FREQUENCY_FACTOR",
    "plot_root_locus",
    "plot_wing_gain_locus",
    "plot_wing_speed_locus",
]

#: Upper frequency of the plotted s-plane window of the wing's loci, as a multiple of the
#: first torsion frequency (the first bending and torsion branches, where flutter lives).
PLOT_FREQUENCY_FACTOR = 3.5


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
    return atomic_write(target, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def _window_top(natural_frequencies_rad_s) -> float:
    return PLOT_FREQUENCY_FACTOR * float(np.sort(natural_frequencies_rad_s)[1])


def plot_wing_gain_locus(result: WingGainLocus, path: str | os.PathLike) -> Path:
    """The s-plane window of a :class:`~aeroservo.aeroelastic.WingGainLocus` (PNG).

    The window spans the first bending and torsion branches (up to
    :data:`PLOT_FREQUENCY_FACTOR` times the first torsion frequency); written atomically.
    """
    if not isinstance(result, WingGainLocus):
        raise CaseError(f"result is a {type(result).__name__}; a WingGainLocus is required")
    s = result.branches.continuous_eigenvalues
    top = _window_top(result.natural_frequencies_rad_s)
    reals = s.real[np.abs(s.imag) <= top]
    left = min(-0.5, 1.1 * float(np.min(reals))) if reals.size else -10.0
    scales, (g1, g2) = result.locus.scales, result.gains
    return plot_root_locus(
        result.locus,
        path,
        title=f"{result.case_name} {result.speed_m_s:g} m/s, G = ({g1:g}, {g2:g}) "
        f"{result.gain_convention}, k = {scales[0]:g}..{scales[-1]:g}",
        continuous_plane=True,
        limits=(max(left, -0.6 * top), 0.25 * top, -0.02 * top, top),
    )


def plot_wing_speed_locus(result: WingSpeedLocus, path: str | os.PathLike) -> Path:
    """s-plane branches and damping ratio against speed of a
    :class:`~aeroservo.aeroelastic.WingSpeedLocus` (PNG, two panels, written atomically)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not isinstance(result, WingSpeedLocus):
        raise CaseError(f"result is a {type(result).__name__}; a WingSpeedLocus is required")
    branches, speeds = result.branches, result.speeds_m_s
    top = _window_top(result.natural_frequencies_rad_s)
    fig = Figure(figsize=(10.0, 4.5))
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    s = branches.continuous_eigenvalues
    for b in range(branches.n_branches):
        if np.min(branches.frequency_rad_s[:, b]) > top:
            continue
        ax1.plot(s[:, b].real, s[:, b].imag, ".-", lw=1.0, ms=3)
        ax2.plot(speeds, branches.damping_ratio[:, b], ".-", lw=1.0, ms=3)
    ax1.axvline(0.0, color="k", ls="--", lw=0.8)
    ax1.set_ylim(-0.02 * top, top)
    ax1.set_xlabel("Re s [1/s]")
    ax1.set_ylabel("Im s [rad/s]")
    ax1.grid(True, lw=0.3)
    ax2.axhline(0.0, color="k", ls="--", lw=0.8)
    ax2.set_ylim(-0.1, 0.5)
    ax2.set_xlabel("speed [m/s]")
    ax2.set_ylabel("damping ratio [-]")
    ax2.grid(True, lw=0.3)
    g1, g2 = result.gains
    fig.suptitle(
        f"{result.case_name}: G = ({g1:g}, {g2:g}) {result.gain_convention}, "
        f"speed {speeds[0]:g}-{speeds[-1]:g} m/s"
    )
    return atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png", dpi=120))
