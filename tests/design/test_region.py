"""The decay-and-damping disk: checked by sampling its interior and against its own geometry.

References: the exact damping ratio ``-Re s / |s|`` of ``s = log(z) / dt`` at points sampled
inside the disk (independent of the bisection that places it); the closed-form decay circle
``exp(-sigma dt)`` for ``zeta = 0``; the small-angle parabola ``-Re s >= sigma + omega^2 /
(2 R)``, ``R = r / (c dt)``, for the frequency where the floor is touched.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.design.region import damping_disk
from aeroservo.errors import CaseError


def test_zero_damping_gives_the_decay_circle():
    d = damping_disk(0.004, 0.6, 0.0)
    assert d.center == 0.0
    assert d.radius == pytest.approx(math.exp(-0.6 * 0.004), rel=1e-15)


@pytest.mark.parametrize("dt", [0.0025, 0.005, 0.01])
@pytest.mark.parametrize("zeta", [0.015, 0.05])
def test_every_point_inside_meets_decay_and_damping(dt, zeta):
    sigma = 0.6
    d = damping_disk(dt, sigma, zeta)
    rng = np.random.default_rng(3)
    # uniform samples of the disk's interior (upper half: the region is symmetric)
    rad = d.radius * np.sqrt(rng.uniform(0, 1, 200_000))
    ang = rng.uniform(0, math.pi, rad.size)
    z = d.center + rad * np.exp(1j * ang)
    s = np.log(z) / dt
    # 1e-5 in zeta: the bisection's boundary is resolved on 4000 angles (docs); the decay
    # bound is exact (the disk touches exp(-sigma dt) on the real axis and lies inside it)
    assert np.min(-s.real / np.abs(s)) >= zeta - 1e-5
    assert np.min(-s.real) >= sigma * (1 - 1e-9)
    # and the disk is the largest such: with the centre 1 % further left the floor breaks
    worse = d.center * 0.99
    zb = worse + (math.exp(-sigma * dt) - worse) * np.exp(1j * np.linspace(1e-4, math.pi, 4000))
    sb = np.log(zb) / dt
    assert np.min(-sb.real / np.abs(sb)) < zeta


def test_floor_touched_where_the_parabola_says():
    dt, sigma, zeta = 0.005, 0.6, 0.015
    d = damping_disk(dt, sigma, zeta)
    om = np.linspace(5.0, 300.0, 3000)
    need = d.required_damping(om)
    w_star = om[np.argmin(need)]
    # small-angle form: -Re s = sigma + omega^2/(2R) touches zeta*omega where omega = zeta R,
    # with zeta^2 R = 2 sigma, i.e. omega* = 2 sigma / zeta = 80 rad/s; the angle there is
    # 0.4 rad, so the exact disk departs from the parabola by O(angle^2) ~ 15 %
    assert w_star == pytest.approx(2 * sigma / zeta, rel=0.15)
    assert np.min(need) == pytest.approx(zeta, abs=1e-5)
    # at the flutter frequency (19 rad/s) the decay rate governs: zeta >= sigma / omega
    assert d.required_damping(19.0) >= sigma / 19.0 - 1e-6


def test_map_is_schur_exactly_for_eigenvalues_inside():
    d = damping_disk(0.005, 0.6, 0.015)
    for z, inside in ((0.9, True), (np.exp((-0.01 * 100 + 100j) * 0.005), False)):
        A = (
            np.array([[z.real, -abs(z.imag)], [abs(z.imag), z.real]])
            if np.iscomplex(z)
            else (np.array([[z]]))
        )
        rho = np.max(np.abs(np.linalg.eigvals(d.map(A))))
        assert (rho < 1) == inside == bool(d.contains(np.linalg.eigvals(A)).all())


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((0.0, 0.6, 0.01), "dt_s"),
        ((0.01, -1.0, 0.01), "decay_rate_1_s"),
        ((0.01, 0.6, 1.0), "damping_ratio"),
    ],
)
def test_bad_arguments_are_one_line_errors(args, field):
    with pytest.raises(CaseError, match=field):
        damping_disk(*args)


def test_region_shortfall_is_the_exact_requirement_on_poles():
    """Closed forms: a pole s = -zeta w + i w sqrt(1 - zeta^2) has damping zeta and decay
    zeta w; the shortfall is the worst of sigma + Re s and zeta_req - zeta; poles at the
    origin (delays) meet any requirement."""
    dt, w = 0.004, 100.0

    def z_of(zeta):
        s = complex(-zeta * w, w * math.sqrt(1 - zeta**2))
        return np.exp(s * dt)

    z = np.array([z_of(0.02), np.conj(z_of(0.02)), 0.0, np.exp(-3.0 * dt)])
    from aeroservo.design.region import region_shortfall

    # damping 0.02 against 0.015: -0.005; decay: 2 1/s and 3 1/s against 0.6: -1.4
    assert region_shortfall(z, dt, 0.6, 0.015) == pytest.approx(-0.005, abs=1e-12)
    assert region_shortfall(z, dt, 0.6, 0.03) == pytest.approx(0.01, abs=1e-12)
    assert region_shortfall(z, dt, 2.5, 0.0) == pytest.approx(0.5, rel=1e-9)
    assert region_shortfall(np.zeros(3), dt, 0.6, 0.5) == -math.inf
