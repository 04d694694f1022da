"""Synthesis from any start (issue 22 item 2): the stabilisation phase before IPOPT.

References, all closed forms independent of the eigenvalue solver the phase uses:

- a second-order plant in controllable canonical form under a static gain on both states
  has the closed-loop polynomial ``z^2 + (p1 - k2) z + (p0 - k1)``, affine in the gains, so
  the set of gains that puts both roots inside ``|z| < rho`` is a triangle given by the Jury
  inequalities; two such models whose triangles overlap in a sliver have a narrow common
  stabilising set of known area, which seeded box samples miss;
- a scalar plant ``x+ = a x + b u`` under ``u = k x`` has the pole ``a + b k``: a model
  whose stabilising gains lie outside the box resists at the box edge with radius
  ``|a + b k_edge|``;
- a mode that the input cannot reach (PBH) is a pole of every closed loop.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo.design.output_feedback import ControllerStructure, synthesize
from aeroservo.design.plant import DesignPlant
from aeroservo.design.stabilise import NoStabilisingPointError, stabilise
from aeroservo.errors import CaseError

DT_S = 0.01
SIGMA_1_S = 0.5
RHO = math.exp(-SIGMA_1_S * DT_S)
#: width of the common triangle in the Jury coordinates (its area in gain space is
#: rho^3 EPS^2 = 3.9e-4 of the box's 4)
EPS = 0.02
#: the common triangle's apex region sits at these gains (far from the box's centre)
K_STAR = (0.6, -0.3)


def _plant(A, Bu, Cy, speed_m_s, sensors):
    """A design plant from its state matrices: a unit gust on every state, the first
    state as the performance output."""
    n, ny = A.shape[0], Cy.shape[0]
    B = np.hstack([Bu, np.ones((n, 1))])
    C = np.vstack([Cy, np.eye(1, n)])
    system = ct.ss(A, B, C, np.zeros((ny + 1, 2)), DT_S)
    return DesignPlant(system, sensors, ("x1",), np.ones(1), 1.0, speed_m_s, n)


def _canonical(p0, p1, speed_m_s):
    A = np.array([[0.0, 1.0], [-p0, -p1]])
    return _plant(A, np.array([[0.0], [1.0]]), np.eye(2), speed_m_s, ("x1", "x2"))


def _sliver_family():
    """Two models whose Jury triangles (decay circle rho) share only a sliver of width EPS
    near K_STAR: model 2's constant coefficient is model 1's plus rho^2 (2 - EPS)."""
    p0 = K_STAR[0] + RHO**2 * (-1.0 + EPS / 2)
    p1 = K_STAR[1]
    return [_canonical(p0, p1, 70.0), _canonical(p0 + RHO**2 * (2.0 - EPS), p1, 140.0)]


def _in_jury_triangle(plant, k, rho=RHO):
    """Both roots of z^2 + (p1 - k2) z + (p0 - k1) inside |z| < rho (Jury, closed form)."""
    A = plant.matrices()[0]
    p0, p1 = -A[1, 0], -A[1, 1]
    c1, c0 = (p1 - k[1]) / rho, (p0 - k[0]) / rho**2
    return c0 < 1.0 and 1.0 + c1 + c0 > 0.0 and 1.0 - c1 + c0 > 0.0


def test_phase_finds_a_narrow_stabilising_set_that_the_samples_miss():
    """No seeded box sample lies in the common triangle (checked by the Jury inequalities,
    not by eigenvalues), the open loop (the phase's start) is unstable at 140 m/s, and the
    synthesis still designs: the stabilisation phase reaches the triangle and IPOPT's end
    point lies in it too, for both models."""
    plants = _sliver_family()
    structure = ControllerStructure(("x1", "x2"), (1.0, 1.0))

    samples = np.random.default_rng(0)
    hits = 0
    for _i in range(200):  # the synthesis's own sampler: seed 0, the same draws
        th = samples.uniform(-1, 1, 2) * 10 ** samples.uniform(-2, 0)
        hits += all(_in_jury_triangle(p, th) for p in plants)
    assert hits == 0
    assert not _in_jury_triangle(plants[1], (0.0, 0.0), rho=1.0)
    result = synthesize(plants, structure, decay_rate_1_s=SIGMA_1_S, n_starts=1, max_samples=200)
    phase = result.solver["stabilisation"]
    assert phase[0]["met"] and phase[0]["theta0"] == [0.0, 0.0]
    assert all(_in_jury_triangle(p, phase[0]["theta"]) for p in plants)
    assert result.starts[0]["stabilised"]
    assert all(_in_jury_triangle(p, result.theta) for p in plants)
    assert math.isfinite(result.objective)


def test_no_gain_in_the_box_stabilises_the_error_names_the_model_that_resists():
    """Scalar models: at 70 and 80 m/s ``x+ = 0.5 x + u`` (stable for k in (-1.5, 0.5)); at
    140 m/s ``x+ = 1.5 x + 0.1 u`` needs k < -5, outside |k| <= 1. The best point of the
    box is the edge k = -1: radii 0.5, 0.5 and |1.5 - 0.1| = 1.4 (closed form), which the
    error names with the resisting speed."""
    one = np.ones((1, 1))

    def scalar(a, b, v):
        return _plant(a * one, b * one, one, v, ("x1",))

    plants = [scalar(0.5, 1.0, 70.0), scalar(0.5, 1.0, 80.0), scalar(1.5, 0.1, 140.0)]
    structure = ControllerStructure(("x1",), (1.0,))
    with pytest.raises(NoStabilisingPointError) as err:
        synthesize(plants, structure, decay_rate_1_s=0.0, n_starts=1, max_samples=20)
    text = str(err.value)
    assert "\n" not in text
    assert "140 m/s resists, spectral radius 1.40000" in text
    assert "70 m/s 0.50000, 80 m/s 0.50000, 140 m/s 1.40000" in text


def test_a_mode_no_input_reaches_is_named_before_any_search():
    """A second state that the input does not reach (PBH): unstable (z = 1.02), no
    controller stabilises the loop; stable but slow (z = 0.999: 0.1 1/s at 10 ms), the decay
    rate 0.5 1/s is out of reach and the error names the field and what is allowed."""

    def plant(z2):
        A = np.diag([0.5, z2])
        return _plant(A, np.array([[1.0], [0.0]]), np.eye(1, 2), 100.0, ("x1",))

    structure = ControllerStructure(("x1",), (1.0,))
    with pytest.raises(NoStabilisingPointError, match="at 100 m/s .* uncontrollable"):
        synthesize([plant(1.02)], structure, n_starts=1)
    with pytest.raises(CaseError, match=r"decay_rate_1_s = 0.5: .* allowed: below .*0\.1"):
        synthesize([plant(0.999)], structure, decay_rate_1_s=0.5, n_starts=1)


def test_phase_from_a_dynamic_start_meets_the_decay_rate_on_exact_eigenvalues():
    """A first-order compensator on the sliver family from a random start (seeded): the
    phase's end point meets the decay rate at both models, checked on NumPy's eigenvalues
    of the closed loops (the phase's gradient uses its own eigenvector sensitivities)."""
    from aeroservo.design.closed_loop import closed_loop_matrices

    plants = _sliver_family()
    structure = ControllerStructure(("x1", "x2"), (1.0, 1.0), n_states=1, pole_bound_rad_s=50.0)
    start = np.random.default_rng(5).uniform(-1, 1, structure.n_params)
    found = stabilise(plants, structure, start, SIGMA_1_S)
    assert found.met
    for p in plants:
        A = closed_loop_matrices(p.matrices(), *structure.discrete(found.theta, 0.0, DT_S))[0]
        assert np.max(np.abs(np.linalg.eigvals(A))) < RHO
