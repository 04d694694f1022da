"""The free wake of :class:`aeroservo.aero.uvlm.UVLM`: its state and its segments.

:class:`WakeState` is the free lattice after an accepted step (an immutable value);
:func:`wake_segments` turns its structured grid of rings (row 0 = the separation edge) into
vortex segments with net circulations; :func:`lattice_induced_velocity` is the velocity the
bound and free lattices induce at the wake points, which :meth:`UVLM.advance` convects them
with (eq. 2.19), through the exact kernel or the treecode of
:mod:`aeroservo.aero.wake_far_field`. SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aeroservo.aero.biot_savart import LatticeSoup, SegmentSoup, VortexGrid, induced_velocity
from aeroservo.aero.wake_far_field import FarField, wake_velocity

__all__ = ["WakeState", "lattice_induced_velocity", "wake_segments"]


@dataclass(frozen=True)
class WakeState:
    """The free lattice after an accepted step (an immutable value).

    Attributes
    ----------
    t_s : float
        Time of the next solve [s].
    step : int
        Number of accepted steps.
    points_m : ndarray, shape (n_rows, n_edge + 1, 3)
        Shed wake points in the reference frame, youngest row first (row 0 of the wake, the
        separation edge itself, is taken from the bound lattice at each solve) [m].
    circulation : ndarray, shape (n_rows, n_edge)
        Circulation of the wake rings, youngest first [m^2/s].
    bound_circulation : ndarray, shape (n_span, n_chord)
        Ring circulations of the last accepted step (for dG/dt) [m^2/s].
    tail : bool
        True once the wake has been truncated: the last ring row then extends to infinity.
    bound_circulation_prev : ndarray, shape (n_span, n_chord), or None
        Ring circulations of the step before (for the second-order dG/dt); None before the
        second step [m^2/s].
    """

    t_s: float
    step: int
    points_m: np.ndarray
    circulation: np.ndarray
    bound_circulation: np.ndarray
    tail: bool = False
    bound_circulation_prev: np.ndarray | None = None

    @property
    def n_rows(self) -> int:
        """Number of shed wake rows."""
        return self.circulation.shape[0]

    @property
    def n_wake_rings(self) -> int:
        """Number of wake rings."""
        return self.circulation.size


def wake_segments(
    points: np.ndarray,
    circulation: np.ndarray,
    tail: bool,
    tail_direction: np.ndarray,
    far_length_m: float,
) -> SegmentSoup:
    """Segments of a structured wake grid (row 0 = separation edge) with net circulations."""
    n_rows = circulation.shape[0]
    n_e = circulation.shape[1] if circulation.ndim == 2 else points.shape[1] - 1
    if n_rows == 0:
        return SegmentSoup(np.zeros((0, 3)), np.zeros((0, 3)))
    g = circulation
    # row segments r = 0..n_rows along the polyline: Gamma(r-1, k) - Gamma(r, k)
    gpad = np.zeros((n_rows + 2, n_e))
    gpad[1:-1] = g
    row_gam = gpad[:-1] - gpad[1:]  # (n_rows + 1, n_e)
    row_s = points[:, :-1]
    row_e = points[:, 1:]
    if tail:  # the last row continues to infinity: no closing segment
        row_gam, row_s, row_e = row_gam[:-1], row_s[:-1], row_e[:-1]
    # column segments: Gamma(r, k) - Gamma(r, k-1)
    cpad = np.zeros((n_rows, n_e + 2))
    cpad[:, 1:-1] = g
    col_gam = cpad[:, 1:] - cpad[:, :-1]  # (n_rows, n_e + 1)
    col_s = points[:-1]
    col_e = points[1:]
    starts = [row_s.reshape(-1, 3), col_s.reshape(-1, 3)]
    ends = [row_e.reshape(-1, 3), col_e.reshape(-1, 3)]
    gams = [row_gam.ravel(), col_gam.ravel()]
    grid_pts, grid_a, grid_b = points, col_gam, row_gam
    if tail:
        last = points[-1]
        starts.append(last)
        ends.append(last + far_length_m * tail_direction)
        gams.append(col_gam[-1])
        # the same segments as one grid: a far row closes the tail's columns, and the rows
        # without a closing segment (the last one and the far one) carry zero circulation
        grid_pts = np.concatenate([points, (last + far_length_m * tail_direction)[None]])
        grid_a = np.concatenate([col_gam, col_gam[-1:]])
        grid_b = np.concatenate([row_gam, np.zeros((2, n_e))])
    grid = VortexGrid(grid_pts, grid_a, grid_b)
    return LatticeSoup(np.concatenate(starts), np.concatenate(ends), np.concatenate(gams), (grid,))


def lattice_induced_velocity(
    points_m: np.ndarray,
    wake_points_m: np.ndarray,
    wake_circulation: np.ndarray,
    tail: bool,
    bound_soup: SegmentSoup,
    core: dict,
    *,
    tail_direction: np.ndarray,
    far_length_m: float,
    far_field: FarField | None = None,
) -> np.ndarray:
    """Velocity induced by the bound lattice and the wake at ``points_m`` [m/s].

    Parameters
    ----------
    points_m : ndarray, shape (n, 3)
        Where [m].
    wake_points_m : ndarray, shape (n_rows + 1, n_edge + 1, 3)
        Wake grid including its first row (the separation edge) [m].
    wake_circulation : ndarray, shape (n_rows, n_edge)
        Wake ring circulations, youngest first [m^2/s].
    tail : bool
        Whether the wake's last row extends to infinity (see :func:`wake_segments`).
    bound_soup : SegmentSoup
        The bound filaments with their circulations.
    core : dict
        Keyword arguments of the Biot-Savart kernels (core model and radius, symmetry).
    tail_direction : ndarray, shape (3,)
        Direction of the tail (the freestream's).
    far_length_m : float
        Length of the tail's segments [m].
    far_field : FarField, optional
        The wake's part through the treecode of :mod:`aeroservo.aero.wake_far_field` with
        these settings; None, an opening angle of 0 or a wake of fewer than ``min_rings``
        rings: the exact kernel.

    Returns
    -------
    ndarray, shape (n, 3) [m/s]
    """
    if (
        far_field is None
        or far_field.opening_angle == 0.0
        or wake_circulation.size < far_field.min_rings
    ):
        wake_soup = wake_segments(
            wake_points_m, wake_circulation, tail, tail_direction, far_length_m
        )
        soup = SegmentSoup.concatenate([bound_soup, wake_soup])
        return induced_velocity(points_m, soup, **core)
    v_wake, _ = wake_velocity(
        points_m, wake_points_m, wake_circulation, far_field, **core,
        tail=tail, tail_direction=tail_direction, far_length_m=far_length_m, error_bound=False,
    )  # fmt: skip
    return induced_velocity(points_m, bound_soup, **core) + v_wake
