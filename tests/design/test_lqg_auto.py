"""The LQG preset's modal weighting chosen from the open-loop model
(aeroservo.workflows.lqg_points: ``weighted_modes = "auto"`` and its kin).

References, independent of the code:

(1) a hand-built modal model of known damping: a 3-DOF structure ``M q'' + C q' + K q = 0``
    with ``C = M Phi diag(2 zeta_k omega_k) Phi^T M`` (``Phi`` mass-normalised), whose
    eigenvalues are exactly ``-zeta_k omega_k +- i omega_k sqrt(1 - zeta_k^2)`` and whose
    eigenvectors are the in-vacuo shapes: which mode falls short of a requirement is read off
    the ``zeta_k`` we put in;
(2) the uniform cantilever's torsion modes (closed form): ``phi_n(y) = sqrt(2 / (I L))
    sin((2n - 1) pi y / 2L)``, ``omega_n = (2n - 1) (pi / 2L) sqrt(GJ / I)``, so at the
    amplitude with which they twist the tip by ``theta`` their kinetic energy is
    ``(2n - 1)^2 pi^2 GJ theta^2 / (16 L)``;
(3) the steady energy of a sampled lightly damped oscillator under per-sample velocity jumps
    of energy ``N``: a discrete Lyapunov equation (scipy), against ``N / (2 zeta omega dt)``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg

from aeroservo.config import load_case
from aeroservo.design.spec import LQGPoint, Requirements, load_spec, parse_spec
from aeroservo.errors import CaseError
from aeroservo.lti.tracking import damping_ratio
from aeroservo.structure.modal import build_modal_model
from aeroservo.workflows.lqg_points import (
    OpenLoopModes,
    auto_modal_choice,
    check_modal_modes,
    dominant_modes,
    modal_weighting,
    open_loop_modes,
    point_modal_terms,
)

_M = np.array([[2.0, 0.3, 0.0], [0.3, 1.0, 0.2], [0.0, 0.2, 0.5]])
_K = np.array([[400.0, -100.0, 0.0], [-100.0, 900.0, -200.0], [0.0, -200.0, 2500.0]])


def _structure():
    w2, phi = scipy.linalg.eigh(_K, _M)  # phi^T M phi = I, ascending frequency
    return phi, np.sqrt(w2)


def _model(zetas, dt_s=0.004):
    """A stand-in for LinearModel: the damped structure's discrete eigenpairs (upper half
    plane), states q then qdot."""
    phi, omega = _structure()
    C = _M @ phi @ np.diag(2 * np.asarray(zetas) * omega) @ phi.T @ _M
    Minv = np.linalg.inv(_M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Minv @ _K, -Minv @ C]])
    s, V = np.linalg.eig(A)
    upper = s.imag > 0
    z = np.exp(s[upper] * dt_s)
    return SimpleNamespace(eigen=lambda: (z, V[:, upper], None), n_q=3, dt_s=dt_s)


def _modal(tip_twist_per_mode=(0.0, 0.1, 0.1)):
    phi, omega = _structure()
    twist = np.asarray(tip_twist_per_mode)
    return SimpleNamespace(
        mode_vectors=phi,
        mass_matrix=_M,
        natural_frequencies_rad_s=omega,
        # tip twist linear in q, chosen so that mode k twists the tip by twist[k]
        tip_twist=lambda q: np.asarray(q) @ np.linalg.solve(phi.T, twist),
    )


def test_each_pole_goes_to_its_own_mode_with_the_damping_put_in():
    phi, omega = _structure()
    zetas = [0.2, 0.01, 0.004]
    model = _model(zetas)
    z, V, _ = model.eigen()
    s = np.log(z) / model.dt_s
    owner = dominant_modes(V[:3], phi, _M, omega)
    # proportional damping keeps the in-vacuo shapes: pole k is mode k, its damping zeta_k
    # (to round-off of eig and log: 1e-9)
    for k, value in zip(owner, damping_ratio(s), strict=True):
        assert value == pytest.approx(zetas[k], abs=1e-9)
    assert sorted(owner.tolist()) == [0, 1, 2]


def test_strain_energy_not_amplitude_names_the_mode():
    # equal-looking amplitudes: 0.7 of a 1 rad/s mode against 0.3 of a 10 rad/s mode holds
    # 0.49 vs 9 units of strain energy, so the second mode owns the pole
    q = np.array([[0.7], [0.3]])
    assert dominant_modes(q, np.eye(2), np.eye(2), [1.0, 10.0]).tolist() == [1]


def _modes_of(zeta_sets, speeds, flutter_frequency):
    models = [_model(z) for z in zeta_sets]
    return open_loop_modes(_modal(), speeds, models, flutter_frequency)


def test_the_rule_picks_the_modes_short_of_the_requirement_inside_the_band():
    phi, omega = _structure()
    # mode 1 (omega_1) is the flutter branch: its damping falls through zero; mode 3 is
    # short (0.008 < 0.015) everywhere, mode 2 only at the top speed, outside the low band
    zeta_sets = [[0.02, 0.05, 0.008], [0.0, 0.03, 0.009], [-0.02, 0.010, 0.012]]
    speeds = np.array([60.0, 80.0, 120.0])
    modes = _modes_of(zeta_sets, speeds, omega[0])
    assert modes.flutter_mode == 1
    assert modes.flutter_branch_damping_ratio == pytest.approx([0.02, 0.0, -0.02], abs=1e-9)
    low = auto_modal_choice(modes, (0.0, 100.0), 0.015, 0.03, shaped_gust=True)
    assert low.weighted_modes == (3,)
    assert low.noise_modes == (1, 3)  # the flutter mode, under a shaped gust
    assert low.short_of[3] == pytest.approx((0.008, 0.015), abs=1e-9)
    high = auto_modal_choice(modes, (100.0, math.inf), 0.015, 0.03, shaped_gust=False)
    assert high.weighted_modes == (2, 3)
    assert high.noise_modes == (2, 3)  # white gust: no noise on the flutter mode
    # every mode above its requirement: nothing chosen
    calm = _modes_of([[0.05, 0.05, 0.05]] * 3, speeds, omega[0])
    none = auto_modal_choice(calm, (0.0, math.inf), 0.015, 0.03, shaped_gust=True)
    assert none.weighted_modes == () and none.noise_modes == () and not none.short_of


def test_tip_twist_energy_is_the_uniform_cantilevers_closed_form():
    case = load_case("luton1991")
    modal = build_modal_model(case)
    modes = OpenLoopModes(
        np.array([60.0]),
        np.array([4e-3]),
        np.zeros((1, modal.n_q)),
        np.zeros(1),
        np.asarray(modal.natural_frequencies_rad_s),
        2,
        np.asarray(modal.tip_twist(modal.mode_vectors.T)),
    )
    theta = math.radians(1.0)
    gj = case.sections.torsion_stiffness_N_m2
    length = case.geometry.semispan_m
    energy = modes.tip_twist_energy_J(theta)
    # torsion mode n: omega_n = (2n - 1) omega_1, every one twisting the tip alike, so its
    # energy at the first one's amplitude is (2n - 1)^2 pi^2 GJ theta^2 / (16 L); the torsion
    # shapes are exact sines in the assumed modes: 1e-6 of the FE and quadrature
    torsion = [1, 3, 4]  # modes 2, 4, 5 (0-based) of the ascending in-vacuo list
    for n, k in enumerate(torsion, start=1):
        expected = (2 * n - 1) ** 2 * math.pi**2 * gj * theta**2 / (16 * length)
        assert energy[k] == pytest.approx(expected, rel=1e-6)


def test_the_noise_holds_a_mode_damped_as_required_at_its_bryson_energy():
    zeta, omega, dt, energy = 0.015, 60.0, 4e-3, 4.7
    modes = OpenLoopModes(
        np.array([60.0]),
        np.array([dt]),
        np.array([[0.5, 0.001]]),
        np.array([0.5]),
        np.array([20.0, omega]),
        1,
        np.array([0.1, 0.1]),
    )
    point = LQGPoint(speed_m_s=60.0, modal_energy_J=energy)
    req = Requirements(min_damping_ratio=zeta)
    weights, noise, choice = point_modal_terms(point, modes, (0.0, math.inf), req, dt, 0.01)
    assert choice.weighted_modes == (2,) and weights == {2: energy}
    # an exactly sampled oscillator of damping zeta, a velocity jump of energy N per sample
    A = np.array([[0.0, 1.0], [-(omega**2), -2 * zeta * omega]])
    Ad = scipy.linalg.expm(A * dt)
    g = np.array([[0.0], [math.sqrt(2 * noise[2])]])
    X = scipy.linalg.solve_discrete_lyapunov(Ad, g @ g.T)
    mean_energy = 0.5 * X[1, 1] + 0.5 * omega**2 * X[0, 0]
    # N / (2 zeta omega dt) neglects the loss's curvature in one step (zeta omega dt = 0.4 %)
    # and the ripple of the energy within a cycle (order zeta): 2 %
    assert mean_energy == pytest.approx(energy, rel=0.02)


def test_explicit_values_override_field_by_field():
    explicit = LQGPoint(
        speed_m_s=80.0,
        weighted_modes=[4, 5],
        modal_energy_J=1.0,
        noise_modes=[2, 4, 5],
        modal_noise_energy_J=[0.001, 0.01, 0.01],
    )
    req = Requirements()
    # no open-loop models needed: nothing is "auto"
    energy, noise, choice = point_modal_terms(explicit, None, (0.0, 90.0), req, 4e-3, 0.01)
    assert energy == {4: 1.0, 5: 1.0} and noise == {2: 0.001, 4: 0.01, 5: 0.01}
    assert choice is None
    # explicit modes, energies "auto": 2 zeta x the tip-twist energy; no noise modes
    modes = OpenLoopModes(
        np.array([60.0]),
        np.array([4e-3]),
        np.array([[0.5, 0.5]]),
        np.array([0.5]),
        np.array([20.0, 60.0]),
        1,
        np.array([0.1, 0.1]),
    )
    mixed = LQGPoint(speed_m_s=80.0, weighted_modes=[2], noise_modes=[])
    energy, noise, _ = point_modal_terms(mixed, modes, (0.0, 90.0), req, 4e-3, 0.01)
    # mode 2 is not the flutter mode (1): every mode's requirement, zeta 0.015
    assert energy == {2: pytest.approx(2 * 0.015 * 0.5 * (60.0 * 0.01 / 0.1) ** 2)}
    assert noise == {}
    assert modal_weighting(load_case("luton1991"), {}, {}) is None
    with pytest.raises(CaseError, match="needs the open-loop models"):
        point_modal_terms(LQGPoint(speed_m_s=80.0), None, (0.0, 90.0), req, 4e-3, 0.01)


def test_auto_is_the_default_and_the_preset_lists_no_modes():
    point = LQGPoint(flutter_ratio=1.2)
    assert [point.is_auto(n) for n in ("weighted_modes", "noise_modes")] == [True, True]
    gust, flutter = load_spec("lqg-accelerometers").lqg_points
    for p in (gust, flutter):  # the modes are the rule's in both bands
        assert p.weighted_modes == "auto" and p.noise_modes == "auto"
    assert gust.modal_noise_energy_J == "auto"
    # "auto" passes the case's mode check (nothing listed to check)
    check_modal_modes(load_case("luton1991"), load_spec("lqg-accelerometers"))


@pytest.mark.parametrize(
    ("point", "needle"),
    [
        ({"weighted_modes": [], "modal_energy_J": 1.0}, "names no mode to give it to"),
        ({"modal_noise_energy_J": [0.1, 0.2]}, "one value (the modes are 'auto')"),
        ({"weighted_modes": "all"}, "lqg_points.0.weighted_modes"),
    ],
)
def test_bad_auto_fields_are_one_line_errors(point, needle):
    data = {
        "structure": "lqg",
        "sensors": ["twist_rate_rad_s"],
        "sensor_noise_rms": [0.1],
        "lqg_points": [{"flutter_ratio": 1.2, **point}],
    }
    with pytest.raises(CaseError) as info:
        parse_spec(data)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_slicots_accuracy_warning_falls_back_to_scipys_riccati(monkeypatch):
    """design/lqg.py's _riccati: python-control raises SLICOT's "may be inaccurate" warning
    as an error (the Goland LQG's Kalman DARE did); the fallback is SciPy's Schur solver,
    whose gain must be SLICOT's own on a plant where SLICOT does not warn (1e-9: both end in
    the same two Newton steps)."""
    import control as ct
    import slycot.exceptions

    from aeroservo.design import lqg_design
    from aeroservo.design.plant import torsion_mode_plant

    plant = torsion_mode_plant()
    reference = lqg_design(plant, [0.01])
    calls = []

    def warns_unless_scipy(real):
        def solver(*args, **kwargs):
            calls.append(kwargs.get("method"))
            if kwargs.get("method") != "scipy":
                raise slycot.exceptions.SlycotResultWarning("may be inaccurate", 1, 0)
            return real(*args, **kwargs)

        return solver

    monkeypatch.setattr(ct, "dlqr", warns_unless_scipy(ct.dlqr))
    monkeypatch.setattr(ct, "dlqe", warns_unless_scipy(ct.dlqe))
    fallback = lqg_design(plant, [0.01])
    assert calls == [None, "scipy", None, "scipy"]
    np.testing.assert_allclose(fallback.lqr.K, reference.lqr.K, rtol=1e-9)
    np.testing.assert_allclose(fallback.L, reference.L, rtol=1e-9)
