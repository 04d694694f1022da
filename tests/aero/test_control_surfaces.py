"""Several trailing-edge surfaces on one lattice: the 2-D limit against thin-aerofoil theory.

Reference: Glauert's thin-aerofoil solution of a plain flap with its hinge at ``x_h`` (chord
fraction), ``cos theta_h = 1 - 2 x_h``: the bound vorticity per unit deflection is
``gamma / (2 V) = [(pi - theta_h)(1 + cos theta) / sin theta
+ ln|sin((theta + theta_h) / 2) / sin((theta - theta_h) / 2)|] / pi``; its integrals give
``dcl/dbeta = 2 (pi - theta_h + sin theta_h)`` and the hinge moment per unit span
``dC_h/dbeta = -(2 / (V c^2)) int_{x_h}^{c} gamma (x - x_h) dx`` (on ``q c^2``), here by
quadrature of the closed-form gamma (independent of the lattice). The wing is the very wide
strip of tests/aero/test_unsteady.py (symmetric root, 80 chords of semi-span) carrying two
touching surfaces (0-0.5 L and 0.5-1 L, 25 % chord) deflected together: a full-span flap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import lift_slope, rectangular, uvlm
from scipy.integrate import quad

from aeroservo.aero import surface_kinematics
from aeroservo.errors import CaseError

HINGE = 0.75
SURFACES = (("flap", 0.0, 0.5, 1.0 - HINGE), ("aileron", 0.5, 1.0, 1.0 - HINGE))


def _glauert_hinge_moment_coefficient(x_h: float) -> float:
    """dC_h/dbeta per c^2 of a plain flap hinged at x_h (thin-aerofoil theory)."""
    th = math.acos(1.0 - 2.0 * x_h)

    def gamma(t):  # gamma / (2 V beta)
        log = math.log(abs(math.sin(0.5 * (t + th)) / math.sin(0.5 * (t - th))))
        return ((math.pi - th) * (1.0 + math.cos(t)) / math.sin(t) + log) / math.pi

    arm = quad(
        lambda t: gamma(t) * (0.5 * (1.0 - math.cos(t)) - x_h) * 0.5 * math.sin(t), th, math.pi
    )
    return -4.0 * arm[0]


def test_two_touching_surfaces_match_the_thin_aerofoil_flap():
    n_chord, semispan_m, beta = 32, 80.0, 1.0e-4
    pf = rectangular(semispan_m, n_chord, 8, root="symmetry", surfaces=SURFACES)
    model = uvlm(pf, 0.0)
    up = model.solve_steady(surface_kinematics(pf, beta_rad=[beta, beta])).loads
    down = model.solve_steady(surface_kinematics(pf, beta_rad=[-beta, -beta])).loads
    # lift: the flap effectiveness tau over the lift slope removes the 3-D correction (as
    # test_unsteady's one-surface check); the hinge singularity converges first order:
    # 32 panels measured -1.3 %
    th = math.acos(1.0 - 2.0 * HINGE)
    tau = (math.pi - th + math.sin(th)) / math.pi
    cl_beta = (up.lift_N - down.lift_N) / (2.0 * beta) / (0.5 * pf.area_m2)
    assert cl_beta / lift_slope(pf) == pytest.approx(tau, rel=0.02)
    # hinge moments: each surface's own (its strips aft of its hinge), summed, on q c^2 L;
    # at aspect ratio 160 the induced incidence (CL / (pi AR) ~ 0.7 % of beta) moves C_h by
    # less than 0.2 %; the hinge's log singularity converges slowly and not monotonically
    # (8/16/32 panels: -0.4 %, +2.1 %, +1.3 %): 32 panels within 2 %
    dh = (up.hinge_moments_N_m - down.hinge_moments_N_m) / (2.0 * beta)
    assert dh.shape == (2,)
    ch = dh.sum() / (0.5 * 1.0**2 * semispan_m)
    assert ch == pytest.approx(_glauert_hinge_moment_coefficient(HINGE), rel=0.02)
    # the first surface's is the legacy scalar
    assert up.hinge_moment_N_m == up.hinge_moments_N_m[0]


def test_one_surface_deflected_loads_only_its_own_hinge_and_lift_adds_up():
    pf = rectangular(20.0, 8, 16, root="symmetry", span_spacing="uniform", surfaces=SURFACES)
    model = uvlm(pf, 0.0)
    beta = 1.0e-3
    both = model.solve_steady(surface_kinematics(pf, beta_rad=[beta, beta])).loads
    flap = model.solve_steady(surface_kinematics(pf, beta_rad=[beta, 0.0])).loads
    ail = model.solve_steady(surface_kinematics(pf, beta_rad=[0.0, beta])).loads
    # the steady solve is linear in beta up to the geometric nonlinearity (cos beta, sin beta
    # - beta: relative 1e-7 at 1 mrad)
    assert both.lift_N == pytest.approx(flap.lift_N + ail.lift_N, rel=1e-5)
    np.testing.assert_allclose(
        both.hinge_moments_N_m, flap.hinge_moments_N_m + ail.hinge_moments_N_m, rtol=1e-5
    )
    # the undeflected surface carries only the hinge moment induced by its neighbour
    assert abs(flap.hinge_moments_N_m[1]) < 0.2 * abs(flap.hinge_moments_N_m[0])


def test_overlapping_surfaces_and_a_hinge_that_does_not_fit_are_refused():
    with pytest.raises(CaseError, match="overlaps"):
        rectangular(10.0, 4, 8, surfaces=(("a", 0.2, 0.6, 0.25), ("b", 0.5, 1.0, 0.25)))
    with pytest.raises(CaseError, match="chord_frac"):
        rectangular(10.0, 4, 8, surfaces=(("a", 0.2, 0.5, 0.3), ("b", 0.5, 1.0, 0.25)))
    # two hinge lines (0.7 c and 0.75 c) need three chordwise pieces
    with pytest.raises(CaseError, match=r"discretisation.n_chord=2 .*hinge lines"):
        rectangular(10.0, 2, 8, surfaces=(("a", 0.2, 0.4, 0.3), ("b", 0.5, 1.0, 0.25)))
    with pytest.raises(CaseError, match="beta_rad has shape"):
        pf = rectangular(10.0, 4, 8, surfaces=(("a", 0.2, 0.4, 0.25), ("b", 0.5, 1.0, 0.25)))
        surface_kinematics(pf, beta_rad=0.1)


def test_every_hinge_line_and_span_edge_lies_on_the_lattice():
    pf = rectangular(10.0, 6, 12, surfaces=(("a", 0.1, 0.45, 0.3), ("b", 0.6, 0.9, 0.2)))
    for (_, s0, s1, cf), row in zip(pf.surfaces, pf.surface_hinge_rows, strict=True):
        assert pf.chord_fractions[row] == 1.0 - cf
        assert s0 * pf.semispan_m in pf.span_stations_m
        assert s1 * pf.semispan_m in pf.span_stations_m
