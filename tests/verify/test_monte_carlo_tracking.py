"""The envelope's cheaper points (issue 20 item 3): closed-loop eigenvalues continued from a
neighbouring speed's, proven by the argument principle, and the nominal aerodynamics shared
through the work folder's store.

References, independent of what they check: ``numpy.linalg.eigvals`` of the closed loop (every
eigenvalue, dense LAPACK), the same certificate with its eigenvalues found by Arnoldi, and
the linearisation the store saved. On the 8 x 2 lattice (306 wing states: the Arnoldi path of
the certificate), gravity off at zero incidence as in test_monte_carlo_envelope.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo import signals
from aeroservo.config import with_overrides
from aeroservo.controllers import Actuator, StaticOutputFeedback, close_loop
from aeroservo.lti.frequency import ChainResponse

SENSORS = ["bending_velocity_m_s", "twist_rate_rad_s"]
#: the demo velocity law's gains near 100 m/s (they stabilise the coarse wing there)
ON = StaticOutputFeedback(SENSORS, [[0.0066, 0.082]])
#: no feedback: the coarse wing's open loop, unstable at 94 m/s (checked below by dense
#: eigenvalues)
OFF = StaticOutputFeedback(SENSORS, [[0.0, 0.0]])


def test_eigenpair_of_a_shift_register_system_matches_dense_eigenvalues():
    """Newton on the copies-eliminated S(z) from a perturbed start converges to the dense
    eigenvalue next to it, its vector an eigenvector of the full A (a random kept block with
    chains of copies of depth 1-3: a UVLM-like structure)."""
    rng = np.random.default_rng(4)
    n_kept, depths = 6, (1, 2, 3, 1, 2)
    n = n_kept + sum(depths)
    A = np.zeros((n, n))
    A[:n_kept, :n_kept] = 0.3 * rng.standard_normal((n_kept, n_kept))
    row = n_kept
    for head, d in enumerate(depths):
        src = head
        for _ in range(d):
            A[row, src] = 1.0
            A[:n_kept, row] = 0.2 * rng.standard_normal(n_kept)  # the kept rows read the copy
            src, row = row, row + 1
    z_all, V_all = np.linalg.eig(A)
    response = ChainResponse(A, np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1)), 0.01)
    assert response.n_kept == n_kept
    for k in np.argsort(-np.abs(z_all))[:6]:
        start = V_all[:, k] + 0.01 * rng.standard_normal(n)
        z, v = response.eigenpair(z_all[k] * (1 + 0.01), start)
        assert abs(z - z_all[k]) < 1e-10 * abs(z_all[k])
        # an eigenvector of the whole A (copies rebuilt as z^-d times their head)
        assert np.linalg.norm(A @ v - z * v) < 1e-10


@pytest.fixture(scope="module")
def untrimmed(coarse_case):
    """Gravity off at zero incidence (the equilibrium does not move with the speed)."""
    return with_overrides(coarse_case, ["flight.gravity=false"])


def _loop(case, law, v, model=None):
    """``(plant, controller, closed-loop A, selector)`` as the envelope certifies a point."""
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.design.plant import design_plant
    from aeroservo.linear import linearize
    from aeroservo.workflows.stages import MIN_STRUCTURAL_SHARE

    model = model or linearize(case, speed_m_s=v, alpha_rad=0.0)
    act = Actuator(max_deflection_rad=math.radians(15.0), max_rate_rad_s=math.radians(200.0))
    plant = design_plant(
        model.system,
        SENSORS,
        {signals.TIP_TWIST: math.radians(1.0)},
        max_deflection_rad=act.max_deflection_rad,
        max_rate_rad_s=act.max_rate_rad_s,
        actuator=act,
        speed_m_s=v,
    )
    A = np.asarray(close_loop(model.system, law, speed_m_s=v, actuator=act).A)
    labels = list(model.system.state_labels)
    circ = math.pi * v * case.geometry.root_chord_m

    def select(z, V):
        return structural_mode_mask(z, V, labels, model.n_q, circ, min_share=MIN_STRUCTURAL_SHARE)

    flown = law.for_march(speed_m_s=v, dt_s=plant.dt_s).realisation()
    return plant, flown, A, select


def _outer_dense(A, radius):
    z = np.linalg.eigvals(A)
    return np.sort_complex(z[np.abs(z) > radius])


@pytest.fixture(scope="module")
def neighbour(untrimmed):
    """The ON law's certificate at 92 m/s, its eigenpairs kept (the next speed's start; on
    this lattice the step is fixed, so the wake's rows, the states, change with the speed:
    92 and 94 m/s have the same 333)."""
    from aeroservo.design.certificate import certify

    plant, law, A, select = _loop(untrimmed, ON, 92.0)
    empty = np.zeros((A.shape[0], 0))
    return certify(plant, law, select_modes=select, closed_loop_A=A, spectrum_start=empty)


@pytest.mark.slow
@pytest.mark.parametrize("law", [ON, OFF], ids=["stable", "built-to-fail"])
def test_tracked_certificate_equals_the_arnoldi_one_and_dense_eigenvalues(
    untrimmed, neighbour, law
):
    """At 94 m/s, tracked from the stable 92 m/s loop: the same numbers as the certificate
    that finds its eigenvalues by Arnoldi, and the outer eigenvalues those of the dense
    eigen-decomposition; the open loop (OFF, unstable there) comes out unstable with the
    dense spectral radius -- tracking from a stable neighbour does not hide it."""
    from aeroservo.design.certificate import certify

    assert neighbour.eigenvalue_method == "arnoldi" and neighbour.outer_pairs is not None
    plant, flown, A, select = _loop(untrimmed, law, 94.0)
    start = neighbour.outer_pairs[1]
    assert start.shape[0] == A.shape[0]
    tracked = certify(plant, flown, select_modes=select, closed_loop_A=A, spectrum_start=start)
    cold = certify(plant, flown, select_modes=select, closed_loop_A=A)
    assert tracked.eigenvalue_method in ("tracked", "arnoldi", "dense")
    if law is ON:
        assert tracked.eigenvalue_method == "tracked"  # a 2 % step: continued and proven
    assert cold.eigenvalue_method == "arnoldi"
    radius = tracked.eigenvalue_circle_radius
    dense = _outer_dense(A, radius)
    found = np.sort_complex(tracked.eigenvalues_z)
    assert found.size == dense.size
    assert np.max(np.abs(found - dense)) < 1e-9
    dense_radius = float(np.max(np.abs(np.linalg.eigvals(A))))
    assert tracked.spectral_radius == pytest.approx(dense_radius, rel=1e-10)
    assert tracked.stable is (law is ON) and (dense_radius < 1.0) is (law is ON)
    # the same certificate as Arnoldi's: eigenvalue-derived numbers to rounding, the
    # frequency-domain numbers identical (the same computation)
    assert tracked.min_damping_ratio == pytest.approx(cold.min_damping_ratio, rel=1e-8)
    assert np.sort_complex(tracked.aeroelastic_s) == pytest.approx(
        np.sort_complex(cold.aeroelastic_s), rel=1e-8
    )
    for name in ("gain_margin_db", "phase_margin_deg", "sensitivity_peak_db", "stable"):
        assert getattr(tracked, name) == getattr(cold, name)


@pytest.mark.slow
def test_a_wrong_start_still_gives_the_dense_outer_eigenvalues(untrimmed):
    """A start unrelated to the loop (random vectors): whatever the continuation finds is
    counted by the argument principle, and Arnoldi takes over where it is not all: the outer
    eigenvalues are still the dense ones."""
    from aeroservo.design.certificate import certify

    plant, flown, A, select = _loop(untrimmed, ON, 94.0)
    start = np.random.default_rng(1).standard_normal((A.shape[0], 40)).astype(complex)
    cert = certify(plant, flown, select_modes=select, closed_loop_A=A, spectrum_start=start)
    dense = _outer_dense(A, cert.eigenvalue_circle_radius)
    assert np.max(np.abs(np.sort_complex(cert.eigenvalues_z) - dense)) < 1e-9


@pytest.mark.slow
def test_nominal_store_is_read_back_by_another_process_bit_for_bit(untrimmed, tmp_path):
    """A second NominalAero on the same store (another worker, a rerun) reads the speed
    instead of linearising it, and the re-assembled model is the first's bit for bit; a
    stale claim on a speed is taken over."""
    from aeroservo.linear.perturbed import reassemble
    from aeroservo.verify.monte_carlo import NominalAero
    from aeroservo.verify.uncertainty import perturbed_case

    first = NominalAero(untrimmed, {"alpha_rad": 0.0}, store=tmp_path / "nominal")
    second = NominalAero(untrimmed, {"alpha_rad": 0.0}, store=tmp_path / "nominal")
    wing = perturbed_case(untrimmed, {"torsion_stiffness_factor": 0.93})
    a = reassemble(first.at(90.0), wing)
    b = reassemble(second.at(90.0), wing)
    assert (first.linearisations, second.linearisations) == (1, 0)
    for M, N in zip(a.system.A, b.system.A, strict=True):
        assert np.array_equal(M, N)
    assert np.array_equal(np.asarray(a.system.B), np.asarray(b.system.B))
    # a claim left by a killed worker (older than the wait) does not block the next one
    import os

    from aeroservo.verify.monte_carlo import CLAIM_WAIT_S

    claim = tmp_path / "nominal" / f"aero_{95.0!r}.claim"
    claim.mkdir()
    old = claim.stat().st_mtime - 2 * CLAIM_WAIT_S
    os.utime(claim, (old, old))
    assert second.at(95.0).speed_m_s == 95.0 and second.linearisations == 1
    assert (tmp_path / "nominal" / f"aero_{95.0!r}.pkl").exists() and not claim.exists()
