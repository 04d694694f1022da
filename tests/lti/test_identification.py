"""ERA, OKID and free-response identification of a known discrete system.

The truth is an 8-state system: four modes (5, 12, 21, 33 rad/s; damping ratios 0.02, 0.03,
0.05, 0.04) in coordinates mixed by a fixed random similarity, sampled by zero-order hold at
dt = 0.02 s (Nyquist 157 rad/s). Its exact discrete eigenvalues are exp(s dt) of the
continuous ones, so the identified frequencies and damping ratios are compared with these
closed-form values.

Tolerances (brief: frequency <= 0.5 %, damping ratio <= 0.005 at low noise). To first order,
ERA's eigenvalue errors scale with the spectral norm of the noise in the Hankel matrix over
the smallest kept singular value sigma_n (Juang & Pappa 1985); the tests assert that ratio
is small (a few per cent or less) and then the measured errors are 1e-5..1e-3 in frequency
and 1e-5..1e-3 in damping, 5-100 times inside the limits. All noise uses fixed seeds.
"""

import control as ct
import numpy as np
import pytest

from aeroservo.errors import CaseError
from aeroservo.lti.identification import (
    choose_order,
    era,
    free_response_modes,
    markov_from_io,
    markov_parameters,
    modal_parameters,
    okid_era,
)

DT_S = 0.02
OMEGA = np.array([5.0, 12.0, 21.0, 33.0])
ZETA = np.array([0.02, 0.03, 0.05, 0.04])
FREQ_RTOL = 5e-3  # brief: frequency within 0.5 %
ZETA_ATOL = 5e-3  # brief: damping ratio within 0.005


def truth(n_inputs=1, seed=2):
    rng = np.random.default_rng(seed)
    A = np.zeros((8, 8))
    for i, (w, z) in enumerate(zip(OMEGA, ZETA, strict=True)):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[0.0, 1.0], [-(w**2), -2 * z * w]]
    T = rng.standard_normal((8, 8))
    continuous = ct.ss(
        T @ A @ np.linalg.inv(T),
        rng.standard_normal((8, n_inputs)),
        rng.standard_normal((2, 8)),
        np.zeros((2, n_inputs)),
    )
    return ct.sample_system(continuous, DT_S, method="zoh")


def assert_modes_match(system, freq_rtol=FREQ_RTOL, zeta_atol=ZETA_ATOL):
    modes = modal_parameters(system)
    freqs = np.array([m.frequency_rad_s for m in modes])
    zetas = np.array([m.damping_ratio for m in modes])
    assert freqs.size == OMEGA.size
    np.testing.assert_allclose(freqs, OMEGA, rtol=freq_rtol)
    np.testing.assert_allclose(zetas, ZETA, atol=zeta_atol)
    return np.max(np.abs(freqs / OMEGA - 1)), np.max(np.abs(zetas - ZETA))


def chirp(t, f0_hz, f1_hz):
    return np.sin(2 * np.pi * (f0_hz * t + 0.5 * (f1_hz - f0_hz) / t[-1] * t**2))


def test_markov_parameters_follow_python_control_impulse_convention():
    sys = truth(n_inputs=2)
    Y = markov_parameters(sys, 50)
    t = np.arange(50) * DT_S
    response = ct.impulse_response(sys, t)
    # python-control's discrete impulse is a unit-area pulse: its response is C A^k B / dt.
    np.testing.assert_allclose(
        # Round-off of two different recursions, relative to the largest entry.
        response.outputs.transpose(2, 0, 1)[1:] * DT_S,
        Y[1:],
        rtol=0,
        atol=1e-10 * np.abs(Y).max(),
    )


def test_era_exact_pulse_response_recovers_system_and_agrees_with_python_control():
    sys = truth()
    Y = markov_parameters(sys, 200)
    result = era(Y, dt=DT_S)
    assert result.order == 8  # rank of the Hankel matrix; the gap is to round-off
    assert result.system.dt == DT_S
    # Exact data: eigenvalues to round-off of an SVD of a ~1e2-conditioned Hankel matrix.
    np.testing.assert_allclose(
        np.sort_complex(result.eigenvalues), np.sort_complex(np.linalg.eigvals(sys.A)), atol=1e-9
    )
    theirs, _ = ct.eigensys_realization(Y[1:].transpose(1, 2, 0) / DT_S, 8, dt=DT_S)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(theirs.A)),
        np.sort_complex(result.eigenvalues),
        atol=1e-8,
    )


def test_era_noisy_pulse_response_order_and_modes():
    sys = truth()
    Y = markov_parameters(sys, 400)
    rng = np.random.default_rng(5)
    noise_std = 1e-3 * np.max(np.abs(Y))
    result = era(Y + noise_std * rng.standard_normal(Y.shape), dt=DT_S)
    assert result.order == 8  # largest gap: from sigma_8 to the noise floor
    # Premise of the tolerance: noise in the Hankel matrix (spectral norm about
    # std (sqrt(rows) + sqrt(cols))) is small against sigma_8.
    rows, cols = 199 * 2, 200
    assert noise_std * (np.sqrt(rows) + np.sqrt(cols)) / result.singular_values[7] < 0.05
    freq_err, zeta_err = assert_modes_match(result.system)
    assert freq_err < 1e-3 and zeta_err < 1e-3  # measured 4.9e-4 and 1e-5; brief: 5e-3


def test_okid_full_band_chirp_from_rest():
    sys = truth()
    t = np.arange(3000) * DT_S
    u = chirp(t, 0.1, 24.0)[:, None]  # sweeps up to 0.96 of the Nyquist frequency (25 Hz)
    y = ct.forced_response(sys, t, u.T).outputs.T
    rng = np.random.default_rng(9)
    noisy = y + 1e-3 * np.std(y, axis=0) * rng.standard_normal(y.shape)
    result = okid_era(u, noisy, DT_S)
    assert result.order == 8
    freq_err, zeta_err = assert_modes_match(result.system)
    assert freq_err < 1e-3 and zeta_err < 1e-3  # measured 8e-6 and 9e-6


def test_okid_band_limited_chirp_with_regularisation():
    sys = truth()
    t = np.arange(3000) * DT_S
    u = chirp(t, 0.3, 8.0)[:, None]  # 1.9-50 rad/s: covers the modes, not the whole band
    y = ct.forced_response(sys, t, u.T).outputs.T
    rng = np.random.default_rng(4)
    noisy = y + 1e-3 * np.std(y, axis=0) * rng.standard_normal(y.shape)
    result = okid_era(u, noisy, DT_S, rcond=1e-3)
    assert result.order == 8
    # Truncating the unexcited directions biases the fit slightly (measured 0.13 % and 4e-4);
    # still inside the brief's limits.
    assert_modes_match(result.system)


def test_markov_from_io_is_exact_on_noise_free_data():
    sys = truth(n_inputs=2)
    rng = np.random.default_rng(1)
    u = rng.standard_normal((600, 2))
    # Start from a nonzero state: OKID uses samples k >= q only, so the initial condition is
    # absorbed by the observer (dead-beat once q p >= n).
    x0 = rng.standard_normal(8)
    t = np.arange(600) * DT_S
    y = ct.forced_response(sys, t, u.T, initial_state=x0).outputs.T
    Y = markov_from_io(u, y, 60, observer_order=8)
    # Least squares on exact data: round-off amplified by the regression's conditioning.
    np.testing.assert_allclose(Y, markov_parameters(sys, 60), atol=1e-8 * np.abs(Y).max())
    at_rest = ct.forced_response(sys, t, u.T).outputs.T
    Y_rest = markov_from_io(u, at_rest, 60, observer_order=8, from_rest=True)
    np.testing.assert_allclose(Y_rest, markov_parameters(sys, 60), atol=1e-8 * np.abs(Y).max())


def test_free_response_modes_from_released_initial_condition():
    sys = truth()
    rng = np.random.default_rng(8)
    x0 = rng.standard_normal(8)
    n = 600
    x = np.empty((n, 8))
    x[0] = x0
    for k in range(1, n):
        x[k] = sys.A @ x[k - 1]
    y = x @ sys.C.T
    noisy = y + 1e-3 * np.std(y, axis=0) * rng.standard_normal(y.shape)
    result = free_response_modes(noisy, DT_S)
    assert result.order == 8
    freq_err, zeta_err = assert_modes_match(result.system)
    assert freq_err < 1e-3 and zeta_err < 1e-3


def test_modal_parameters_closed_form_and_nyquist():
    omega, zeta = 40.0, 0.1
    s = -zeta * omega + 1j * omega * np.sqrt(1 - zeta**2)
    z = np.exp(s * DT_S)
    A = np.array([[z.real, -z.imag], [z.imag, z.real]])
    A = np.block([[A, np.zeros((2, 1))], [np.zeros((1, 2)), np.array([[-0.5]])]])
    modes = modal_parameters(ct.ss(A, np.ones((3, 1)), np.ones((1, 3)), 0, DT_S))
    assert len(modes) == 2
    frequency, damping = modes[0]
    assert frequency == pytest.approx(omega, rel=1e-12)
    assert damping == pytest.approx(zeta, rel=1e-10)
    # z = -0.5: a mode at the Nyquist frequency pi/dt with s = ln 0.5 / dt + i pi/dt.
    nyquist = modes[1]
    assert nyquist.eigenvalue.imag == pytest.approx(np.pi / DT_S)
    assert nyquist.eigenvalue.real == pytest.approx(np.log(0.5) / DT_S)
    continuous = modal_parameters(ct.ss([[0, 1], [-4, -0.4]], [[0], [1]], [[1, 0]], 0))
    assert continuous[0].frequency_rad_s == pytest.approx(2.0)
    assert continuous[0].damping_ratio == pytest.approx(0.1)


def test_choose_order_rules():
    sv = np.array([10.0, 8.0, 5.0, 4.0, 1e-3, 9e-4, 8e-4])
    assert choose_order(sv, "gap") == 4
    assert choose_order(sv, "energy", energy_fraction=0.9) == 3  # 189/205.0 >= 0.9
    assert choose_order(sv, "gap", max_order=2) == 2
    with pytest.raises(CaseError, match="method"):
        choose_order(sv, "aic")


def test_bad_input_raises_case_error():
    with pytest.raises(CaseError, match="dt"):
        era(np.ones((10, 1, 1)), dt=0.0)
    with pytest.raises(CaseError, match="markov"):
        era(np.ones((10, 2)), dt=0.1)
    with pytest.raises(CaseError, match="same n_steps"):
        markov_from_io(np.ones((10, 1)), np.ones((9, 1)), 5, 2)
    with pytest.raises(CaseError, match="observer_order"):
        markov_from_io(np.ones((10, 1)), np.ones((10, 1)), 5, 20)
    with pytest.raises(CaseError, match="order"):
        era(markov_parameters(truth(), 40), order=100, dt=DT_S)
