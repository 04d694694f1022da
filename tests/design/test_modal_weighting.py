"""Modal weighting of an LQG design plant (aeroservo.design.plant.ModalWeighting).

References, independent of the code: (1) mass orthogonality of the in-vacuo modes,
``phi_j^T M phi_k = delta_jk``, which fixes what the modal velocity rows read and how much
kinetic energy a noise column injects; (2) the closed-form LQR of an undamped oscillator
``x'' + w^2 x = b u`` with cost ``int(q x'^2 + u^2) dt``: the Riccati solution gives pure
velocity feedback ``u = -sqrt(q) x'``, i.e. a damping ratio ``b sqrt(q) / (2 w)``
(P = [[w^2 p, 0], [0, p]], p = sqrt(q) / b solves A^T P + P A - P B B^T P + Q = 0).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import scipy.linalg

from aeroservo import signals
from aeroservo.design import lqr_design
from aeroservo.design.plant import ModalWeighting, design_plant
from aeroservo.design.spec import load_spec
from aeroservo.errors import CaseError


def _sampled(A, B, C, dt_s, states):
    """ZOH model with the wing's signal names (inputs aileron, gust; outputs twist, rate)."""
    sys = ct.sample_system(ct.ss(A, B, C, np.zeros((C.shape[0], 2))), dt_s, method="zoh")
    return ct.ss(
        sys.A,
        sys.B,
        sys.C,
        sys.D,
        dt_s,
        inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
        outputs=[signals.TIP_TWIST, signals.TWIST_RATE],
        states=states,
    )


def _two_mode_model(dt_s: float = 0.01):
    """A 2-DOF structure with a full mass matrix (coupled modes), discretised by ZOH."""
    M = np.array([[2.0, 0.3], [0.3, 0.5]])
    K = np.array([[800.0, -50.0], [-50.0, 300.0]])
    w2, phi = scipy.linalg.eigh(K, M)  # phi^T M phi = I
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), np.zeros((2, 2))]])
    B = np.vstack([np.zeros((2, 2)), np.linalg.solve(M, np.array([[1.0, 0.2], [0.4, 1.0]]))])
    C = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    sys = _sampled(A, B, C, dt_s, ["q_a", "q_b", "qdot_a", "qdot_b"])
    return sys, M, phi, np.sqrt(w2)


def _plant(sys, weighting, **kw):
    return design_plant(
        sys,
        [signals.TWIST_RATE],
        {signals.TIP_TWIST: kw.pop("max_twist", 0.1)},
        max_deflection_rad=kw.pop("max_deflection", 0.2),
        max_rate_rad_s=kw.pop("max_rate", 5.0),
        modal_weighting=weighting,
        **kw,
    )


def test_modal_rows_and_noise_columns_follow_mass_orthogonality():
    sys, M, phi, _ = _two_mode_model()
    E, N = 0.3, 0.02  # J, J per sample
    w = ModalWeighting(phi[:, [1]], M, np.array([E]), np.array([N]), ("mode2",))
    plant = _plant(sys, w)
    names = list(plant.system.output_labels)
    row = np.asarray(plant.system.C)[names.index("mode2_velocity_scaled")]
    assert plant.performance[-3:] == ("mode2_velocity", *plant.performance[-2:])
    for k, expected in ((0, 0.0), (1, 1.0 / math.sqrt(2 * E))):
        x = np.zeros(plant.system.nstates)
        x[2:4] = phi[:, k]  # the mode's shape as a velocity: eta_dot = delta_k1
        # mass orthogonality is exact to round-off; 1e-12 of the row's scale
        assert row @ x == pytest.approx(expected, abs=1e-12)
    inputs = list(plant.system.input_labels)
    col = np.asarray(plant.system.B)[:, inputs.index("mode2_noise")]
    assert np.allclose(col[[0, 1]], 0) and np.allclose(col[4:], 0)
    # one unit of the noise adds kinetic energy N (1e-12 relative: round-off)
    assert 0.5 * col[2:4] @ M @ col[2:4] == pytest.approx(N, rel=1e-12)
    # the noise drives the other mode not at all
    assert phi[:, 0] @ M @ col[2:4] == pytest.approx(0.0, abs=1e-12)
    # without weighting: the same plant as before, and no extra signals
    bare = _plant(sys, None)
    assert "mode2_noise" not in list(bare.system.input_labels)
    assert bare.system.noutputs == plant.system.noutputs - 1


def _oscillator(omega, b, dt_s):
    A = np.array([[0.0, 1.0], [-(omega**2), 0.0]])
    B = np.array([[0.0, 0.0], [b, 0.0]])
    C = np.array([[1.0, 0.0], [0.0, 1.0]])
    return _sampled(A, B, C, dt_s, ["q_a", "qdot_a"])


@pytest.mark.parametrize("zeta_target", [0.05, 0.2])
def test_lqr_on_the_modal_weight_alone_is_the_closed_form_velocity_feedback(zeta_target):
    omega, b = 10.0, 1.0
    # cost q x'^2 + u^2 with q = 1 / (2 E) (the row eta_dot / sqrt(2 E); u scaled by 1 rad)
    q = (2 * zeta_target * omega / b) ** 2
    E = 1.0 / (2 * q)
    errors = []
    for dt in (2e-3, 1e-3):
        sys = _oscillator(omega, b, dt)
        w = ModalWeighting(np.array([[1.0]]), np.array([[1.0]]), np.array([E]), 0.0, ("m1",))
        # tip twist and aileron rate weighted negligibly (1e-12 of the modal term), the
        # deflection at 1 rad: the cost is the closed form's
        plant = _plant(sys, w, max_twist=1e6, max_deflection=1.0, max_rate=1e9)
        E_cl = lqr_design(plant).E
        s = np.log(E_cl.astype(complex)) / dt
        s = s[np.argmin(np.abs(np.abs(s) - omega))]
        errors.append(abs(-s.real / abs(s) - zeta_target) / zeta_target)
    # the sampled LQR converges to the continuous one at second order in omega dt (measured
    # 1.8e-5 -> 4.5e-6 at zeta 0.05): the error must be small and fall ~4x per halving, which
    # a mis-scaled row (a factor sqrt 2 in q: 19 % in zeta) cannot do
    assert errors[1] < 1e-3
    assert 0.15 < errors[1] / errors[0] < 0.35


def test_bad_weighting_is_a_one_line_error():
    with pytest.raises(CaseError, match="energy_J"):
        ModalWeighting(np.eye(2)[:, :1], np.eye(2), np.array([0.0]), 0.0, ("m",))
    with pytest.raises(CaseError, match="noise_energy_J"):
        ModalWeighting(np.eye(2)[:, :1], np.eye(2), np.inf, -1.0, ("m",))
    sys, M, phi, _ = _two_mode_model()
    three = ModalWeighting(np.eye(3)[:, :1], np.eye(3), 1.0, 0.0, ("m",))
    with pytest.raises(CaseError, match="qdot_ states"):
        _plant(sys, three)


_LQG = (
    'structure = "lqg"\nsensors = ["twist_rate_rad_s"]\nsensor_noise_rms = [0.1]\n'
    "[[lqg_points]]\nflutter_ratio = 1.2\n"
)


@pytest.mark.parametrize(
    ("point", "needle"),
    [
        ("weighted_modes = [0]\nmodal_energy_J = 1.0\n", "distinct mode numbers >= 1"),
        ("noise_modes = [4, 4]\nmodal_noise_energy_J = 1.0\n", "distinct mode numbers >= 1"),
        ("weighted_modes = [4, 5]\nmodal_energy_J = [1.0, 2.0, 3.0]\n", "one per mode (2)"),
        ("weighted_modes = [4]\nmodal_energy_J = -1.0\n", "finite and > 0"),
        ("weighted_modes = [4]\nmodal_energy_J = inf\n", "finite and > 0"),
        ("noise_modes = [4]\nmodal_noise_energy_J = -0.1\n", "finite and >= 0"),
        ("weighted_modes = []\nmodal_energy_J = 1.0\n", "weighted_modes names no mode to give"),
    ],
)
def test_bad_modal_spec_is_one_line_naming_the_field(tmp_path, point, needle):
    path = tmp_path / "spec.toml"
    path.write_text(_LQG + point)
    with pytest.raises(CaseError) as info:
        load_spec(str(path))
    message = str(info.value)
    assert needle in message and "lqg_points" in message and "\n" not in message


def test_a_mode_the_case_lacks_is_refused_before_any_work(tmp_path):
    from aeroservo.workflows.design import design_controller

    path = tmp_path / "spec.toml"
    path.write_text(_LQG + "noise_modes = [9]\nmodal_noise_energy_J = 1.0\n")
    # luton1991 has 4 bending + 3 torsion modes; the check precedes the flutter sweep
    with pytest.raises(CaseError, match=r"noise_modes = \[9\]: the case has 7 structural modes"):
        design_controller("luton1991", str(path))
