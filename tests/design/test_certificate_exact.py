"""The certificate's exact margins and stability count against closed forms.

Each loop here is small enough to be solved by hand or by an independent dense computation:
a second-order loop whose crossings have closed forms, a lightly damped mode (zeta 0.002)
whose crossings fall between the points of the base grid, a delay margin checked by
closing the loop with whole extra steps of delay, and open-loop unstable plants whose
encirclements are known (discrete Nyquist: counter-clockwise encirclements of -1 equal the
open-loop poles outside the unit circle).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo.design.certificate import (
    analyse_loop,
    certify,
    frequency_grid,
    sensor_loop_margins,
)
from aeroservo.design.plant import DesignPlant
from aeroservo.lti.frequency import ChainResponse, SchurResponse, copy_chains

DT = 0.005


def _static(K):
    K = np.atleast_2d(np.asarray(K, dtype=float))
    return (np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((1, 0)), K)


def _tf_response(num, den, dt=DT):
    """A SISO transfer function in z as the certificate's plant response."""
    G = ct.ss(ct.tf(num, den, dt))
    return SchurResponse(G.A, G.B, G.C, G.D, dt)


def _design_plant(A, B, C, dt=DT):
    """A DesignPlant around ``x+ = A x + B u`` with sensors ``C x`` (a gust input and one
    performance output that the certificate does not read)."""
    n, n_y = A.shape[0], C.shape[0]
    B2 = np.hstack([B, np.zeros((n, 1))])
    C2 = np.vstack([C, np.zeros((1, n))])
    system = ct.ss(A, B2, C2, np.zeros((n_y + 1, 2)), dt)
    sensors = ("bending_velocity_m_s", "twist_rate_rad_s")[:n_y]
    return DesignPlant(system, sensors, ("tip_twist_rad",), np.ones(1), 1.0, 100.0, n)


def test_second_order_loop_crossings_and_margins_equal_their_closed_forms():
    """``L = k / ((z - a)(z - b))``: Im L = 0 at ``cos(theta) = (a + b)/2`` where
    ``L = k / (ab - 1)``, so GM = (1 - ab)/k; |L| = 1 where
    ``(1 - 2a c + a^2)(1 - 2b c + b^2) = k^2`` (c = cos theta), PM = 180 deg + arg L
    there, delay margin = PM / omega_c."""
    a, b, k = 0.5, 0.3, 0.4
    loop = analyse_loop(_tf_response([1.0], np.polymul([1, -a], [1, -b])), _static([[-k]]))
    assert loop.gain_margin_high_db == pytest.approx(20 * math.log10((1 - a * b) / k), abs=1e-9)
    assert loop.gain_margin_low_db == -math.inf
    roots = np.roots(np.polysub(np.polymul([-2 * a, 1 + a * a], [-2 * b, 1 + b * b]), [k * k]))
    c = float(next(r.real for r in roots if abs(r.imag) < 1e-12 and -1 <= r.real <= 1))
    theta = math.acos(c)
    z = complex(math.cos(theta), math.sin(theta))
    Lc = k / ((z - a) * (z - b))
    pm = math.degrees(math.atan2(Lc.imag, Lc.real)) + 180.0
    assert loop.phase_margin_deg == pytest.approx(pm, abs=1e-7)
    assert loop.delay_margin_s == pytest.approx(math.radians(pm) / (theta / DT), rel=1e-8)
    assert loop.open_loop_unstable_poles == 0 and loop.nyquist_unstable_poles == 0


def test_delay_margin_in_steps_matches_the_closed_loop_with_whole_step_delays():
    """``L = k z^-1 / (z - a)``: the loop with m extra steps of delay ``z^-m`` is stable for
    m below the delay margin in steps and unstable above it (its eigenvalues, an
    independent computation)."""
    a, k = 0.8, 0.3
    response = _tf_response([1.0], [1.0, -a, 0.0])
    loop = analyse_loop(response, _static([[-k]]))
    steps = loop.delay_margin_s / DT
    assert 1.0 < steps < 100.0 and not math.isclose(steps, round(steps), abs_tol=0.05)

    def stable_with(m):
        den = np.polyadd(np.concatenate([[1.0, -a, 0.0], np.zeros(m)]), [k])
        return bool(np.max(np.abs(np.roots(den))) < 1.0)

    assert stable_with(math.floor(steps)) and not stable_with(math.ceil(steps))


def _lightly_damped_loop(zeta=0.002, omega_n=100.0, gain=-0.02):
    """A ZOH-sampled mode ``omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2)`` with one step
    of delay, loop ``L = gain * G z^-1`` (numerator, denominator in z)."""
    G = ct.sample_system(ct.tf([omega_n**2], [1.0, 2 * zeta * omega_n, omega_n**2]), DT, "zoh")
    num = gain * np.asarray(G.num[0][0], dtype=float)
    den = np.polymul(np.asarray(G.den[0][0], dtype=float), [1.0, 0.0])
    return num, den


def _dense_margins(num, den):
    """Margins by brute force: the polynomial ratio on 2.4e6 points (1e-5 rad/s apart over
    the resonance), every crossing interpolated linearly, the real ends z = +-1 included."""
    w = np.concatenate(
        [
            np.linspace(0.0, 90.0, 200_000),
            np.linspace(90.0, 110.0, 2_000_001),
            np.linspace(110.0, math.pi / DT, 200_000),
        ]
    )
    z = np.exp(1j * w * DT)
    L = np.polyval(num, z) / np.polyval(den, z)
    crit, pms = [], []
    for m, is_axis in ((L.imag, True), (np.abs(L) - 1.0, False)):
        for i in np.flatnonzero(np.sign(m[:-1]) * np.sign(m[1:]) < 0):
            Lc = L[i] + m[i] / (m[i] - m[i + 1]) * (L[i + 1] - L[i])
            if is_axis and Lc.real < 0:
                crit.append(-1.0 / Lc.real)
            if not is_axis:
                pms.append(abs((math.degrees(math.atan2(Lc.imag, Lc.real)) + 360) % 360 - 180))
    for end in (L[0], L[-1]):  # z = 1 and z = -1: L is real
        if end.real < 0:
            crit.append(-1.0 / end.real)
    crit = np.array(crit)
    above, below = crit[crit > 1], crit[crit < 1]
    high = 20 * math.log10(above.min()) if above.size else math.inf
    low = 20 * math.log10(below.max()) if below.size else -math.inf
    return high, low, min(pms)


def test_lightly_damped_crossing_between_grid_points_is_found_and_refined():
    """zeta = 0.002 at 100 rad/s: the resonance (half-power width 2 zeta omega = 0.4 rad/s)
    is narrower than the base grid's spacing there (0.74 rad/s), so its crossings fall
    between grid points; the refined margins equal the brute-force ones (interpolation
    error of the 1e-5 rad/s scan: below 1e-6 dB and 1e-5 deg)."""
    num, den = _lightly_damped_loop()
    assert np.max(np.abs(np.roots(np.polyadd(den, num)))) < 1.0  # closed loop stable
    grid = frequency_grid(DT)
    near = grid[(grid > 99.0) & (grid < 101.0)]
    assert np.min(np.diff(near)) > 2 * 0.002 * 100.0  # the grid steps over the resonance
    G = ct.ss(ct.tf(num, den, DT))
    loop = analyse_loop(SchurResponse(G.A, G.B, G.C, G.D, DT), _static([[-1.0]]))
    high, low, pm = _dense_margins(num, den)
    assert math.isfinite(high) and math.isfinite(pm)
    assert loop.gain_margin_high_db == pytest.approx(high, abs=1e-5)
    assert loop.gain_margin_low_db == pytest.approx(low, abs=1e-5)
    assert loop.phase_margin_deg == pytest.approx(pm, abs=1e-4)
    # on the base grid alone the resonance's crossings are missed: |L| < 1 at every point
    L_grid = np.polyval(num, np.exp(1j * grid * DT)) / np.polyval(den, np.exp(1j * grid * DT))
    assert np.max(np.abs(L_grid)) < np.max(np.abs(loop.L))


@pytest.mark.parametrize(
    ("poles", "k", "unstable_open", "unstable_closed"),
    [
        ((1.2,), 1.0, 1, 0),  # closed-loop pole 0.2
        ((1.2,), 2.5, 1, 1),  # closed-loop pole -1.3
        ((1.1, -1.1), 1.0, 2, 0),  # z^2 - 1.21 + k: |z|^2 = 0.21
        ((1.1, -1.1), 2.5, 2, 2),  # |z|^2 = 1.29
    ],
)
def test_nyquist_count_of_open_loop_unstable_plants(poles, k, unstable_open, unstable_closed):
    """``G = 1 / prod(z - p)`` under ``u = -k y``: the closed-loop characteristic polynomial
    is ``prod(z - p) + k``; the Nyquist count against the open-loop poles outside the unit
    circle equals its roots outside, and the certificate's two counts agree."""
    den = np.poly(poles)
    response = _tf_response([1.0], den)
    loop = analyse_loop(response, _static([[-k]]))
    expected = int(np.sum(np.abs(np.roots(np.polyadd(den, [k]))) > 1.0))
    assert expected == unstable_closed
    assert loop.open_loop_unstable_poles == unstable_open
    assert loop.nyquist_unstable_poles == unstable_closed
    G = ct.ss(ct.tf([1.0], den, DT))
    cert = certify(_design_plant(G.A, G.B, G.C), _static([[-k]]))
    assert cert.stability_agrees and cert.eigenvalue_unstable_poles == unstable_closed
    assert cert.stable == (unstable_closed == 0)


def test_first_order_unstable_loop_two_sided_gain_margin():
    """``G = 1/(z - 1.2)``, ``u = -y``: the loop ``k/(z - 1.2)`` is stable for
    0.2 < k < 2.2 (closed-loop pole 1.2 - k): GM low 20 log10 0.2, high 20 log10 2.2."""
    loop = analyse_loop(_tf_response([1.0], [1.0, -1.2]), _static([[-1.0]]))
    assert loop.gain_margin_low_db == pytest.approx(20 * math.log10(0.2), abs=1e-9)
    assert loop.gain_margin_high_db == pytest.approx(20 * math.log10(2.2), abs=1e-9)


def test_disk_margin_and_peaks_equal_a_dense_scan():
    """The disk margin ``min 1/|S - 1/2|`` and the peaks of |S|, |T|, |KS| refined at the
    grid extrema equal their minimum / maximum on a 2e6-point scan of the polynomial ratio
    (to the scan's resolution, 1e-8 relative at these smooth extrema)."""
    num, den = _lightly_damped_loop(zeta=0.02, gain=-0.01)
    G = ct.ss(ct.tf(num, den, DT))
    loop = analyse_loop(SchurResponse(G.A, G.B, G.C, G.D, DT), _static([[-1.0]]))
    w = np.linspace(0.0, math.pi / DT, 2_000_001)
    z = np.exp(1j * w * DT)
    L = np.polyval(num, z) / np.polyval(den, z)
    S = 1.0 / (1.0 + L)
    assert loop.disk_margin == pytest.approx(np.min(1.0 / np.abs(S - 0.5)), rel=1e-7)
    assert loop.sensitivity_peak_db == pytest.approx(20 * np.log10(np.max(np.abs(S))), abs=1e-6)
    T = np.max(np.abs(L * S))
    assert loop.complementary_peak_db == pytest.approx(20 * np.log10(T), abs=1e-6)
    assert loop.control_sensitivity_peak_db == pytest.approx(loop.sensitivity_peak_db, abs=1e-9)


def test_loop_at_each_sensor_equals_an_eigenvalue_scan_of_its_gain():
    """Two sensors, one loop broken at a time: the gain margins at sensor j equal the range
    of scales of K_j (the other gain fixed) that keep the closed-loop eigenvalues inside the
    unit circle (scanned, then each edge bisected on the eigenvalues to 1e-9 in scale)."""
    rng = np.random.default_rng(3)
    A = np.array([[0.95, 0.2, 0.0], [-0.2, 0.95, 0.1], [0.0, 0.0, 0.5]])
    B = np.array([[0.0], [0.1], [0.3]])
    C = rng.standard_normal((2, 3))
    K = np.array([[0.4, -0.3]])
    plant = _design_plant(A, B, C)
    cert = certify(plant, _static(K))
    assert cert.stable and cert.stability_agrees

    def radius(j, s):
        Kj = K.copy()
        Kj[0, j] *= s
        return np.max(np.abs(np.linalg.eigvals(A + B @ Kj @ C)))

    scales = np.logspace(-3, 3, 6001)
    for j, margins in enumerate(cert.sensor_margins):
        ok = np.array([radius(j, s) < 1.0 for s in scales])
        i1 = int(np.searchsorted(scales, 1.0))
        lo, hi = i1, i1
        while lo > 0 and ok[lo - 1]:
            lo -= 1
        while hi < scales.size - 1 and ok[hi + 1]:
            hi += 1

        def edge(inside, outside, j=j):
            for _ in range(60):
                mid = math.sqrt(inside * outside)
                inside, outside = (mid, outside) if radius(j, mid) < 1.0 else (inside, mid)
            return 20 * math.log10(inside)

        want_low = -math.inf if lo == 0 else edge(scales[lo], scales[lo - 1])
        want_high = math.inf if hi == scales.size - 1 else edge(scales[hi], scales[hi + 1])
        for got, want in (
            (margins["gain_margin_low_db"], want_low),
            (margins["gain_margin_high_db"], want_high),
        ):
            if math.isinf(want):
                assert got == want
            else:
                assert got == pytest.approx(want, abs=1e-6)
    response = SchurResponse(A, B, C, np.zeros((2, 1)), DT)
    again = sensor_loop_margins(analyse_loop(response, _static(K)), response, _static(K))
    assert again[0]["gain_margin_high_db"] == cert.sensor_margins[0]["gain_margin_high_db"]


def _wake_like(rng, n_osc=4, n_rows=30, width=3):
    """Oscillators feeding a shift register of ``n_rows`` blocks of ``width`` states that
    acts back on them (the UVLM wake's structure; the register's rows take no input)."""
    n_k = 2 * n_osc + width
    n = n_k + (n_rows - 1) * width
    A = np.zeros((n, n))
    A[:n_k, :n_k] = 0.3 * rng.standard_normal((n_k, n_k)) / math.sqrt(n_k)
    for r in range(1, n_rows):
        rows = n_k + (r - 1) * width + np.arange(width)
        src = rows - width if r > 1 else 2 * n_osc + np.arange(width)
        A[rows, src] = 1.0
    A[:n_k, n_k:] = 0.02 * rng.standard_normal((n_k, n - n_k))
    B = np.zeros((n, 1))
    B[:n_k] = rng.standard_normal((n_k, 1))
    return A, B, rng.standard_normal((2, n)), rng.standard_normal((2, 1))


def test_chain_response_equals_python_control_and_counts_the_unstable_poles():
    """The shift registers eliminated (no factorisation of A): the response equals SLICOT
    TB05AD's (python-control) to round-off, and the winding of ``det S`` on the unit circle
    counts the eigenvalues outside it (dense eigenvalues)."""
    rng = np.random.default_rng(11)
    A, B, C, D = _wake_like(rng)
    copies, heads, depths = copy_chains(A, B)
    assert copies.size == 29 * 3 and depths.max() == 29
    omega = np.linspace(0.0, math.pi / DT, 301)
    ours = ChainResponse(A, B, C, D, DT)(omega)
    ref = np.moveaxis(np.asarray(ct.ss(A, B, C, D, DT).frequency_response(omega).complex), -1, 0)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
    for scale in (1.0, 4.0):  # stable, and with eigenvalues pushed outside
        As = A.copy()
        As[: 2 * 4 + 3, : 2 * 4 + 3] *= scale
        loop = analyse_loop(ChainResponse(As, B, C[:1], D[:1], DT), _static([[0.0]]))
        outside = int(np.sum(np.abs(np.linalg.eigvals(As)) > 1.0))
        assert loop.open_loop_unstable_poles == outside
        assert loop.nyquist_unstable_poles == outside  # no feedback: the open loop's
    assert scale == 4.0 and outside > 0


def _chain_loop(rng, n_heads=10, depth=30):
    """Three lightly damped modes (12, 31, 57 rad/s) read back from ``n_heads`` shift
    registers of ``depth`` copies (a wake-like closed loop of 316 states, 95 % copies) whose
    heads the modes drive; one input on the first mode, a sensor on the second."""
    blocks = []
    for w, zeta in ((12.0, 0.01), (31.0, 0.003), (57.0, 0.02)):
        p = np.exp(complex(-zeta * w, w * math.sqrt(1 - zeta**2)) * DT)
        blocks.append(np.array([[p.real, -p.imag], [p.imag, p.real]]))
    n_m = 2 * len(blocks)
    n_p = n_m + n_heads
    n = n_p + n_heads * depth
    A = np.zeros((n, n))
    for i, b in enumerate(blocks):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = b
    A[n_m:n_p, n_m:n_p] = np.diag(rng.uniform(0.1, 0.3, n_heads))
    A[n_m:n_p, :n_m] = 0.1 * rng.standard_normal((n_heads, n_m))
    for h in range(n_heads):
        for d in range(depth):
            row = n_p + h * depth + d
            A[row, n_m + h if d == 0 else row - 1] = 1.0
            A[:n_m, row] = 0.02 * 0.4**d * rng.standard_normal(n_m)
    B, C = np.zeros((n, 1)), np.zeros((1, n))
    B[1, 0], C[0, 3] = 1.0, 1.0
    return A, B, C


@pytest.mark.parametrize("gain", [0.0, 0.4, -3.0])
def test_outer_eigenvalues_of_a_shift_register_loop_equal_the_dense_ones(gain):
    """A mostly shift-register closed loop: the certificate's eigenvalues come from Arnoldi
    (only those outside a circle, its count confirmed by the argument principle), and its
    spectral radius, minimum damping ratio of the band ``|s| <= 0.2 pi / dt`` and unstable
    count equal numpy's dense eigenvalues (to 1e-9 relative: ARPACK and LAPACK both
    converge to round-off, ~1e-13 on these well-separated eigenvalues)."""
    A, B, C = _chain_loop(np.random.default_rng(5))
    plant = _design_plant(A, B, C)
    controller = _static([[gain]])
    cert = certify(plant, controller, n_frequencies=200)
    A_cl = A + gain * B @ C  # u = K y, positive feedback
    z = np.linalg.eigvals(A_cl)
    s = np.log(z.astype(complex)) / DT
    band = (np.abs(s) <= 0.2 * math.pi / DT) & (z.imag >= 0)
    zeta = -s[band].real / np.abs(s[band])
    assert cert.eigenvalues_z.size < A.shape[0] / 4  # the Arnoldi path, not a dense solve
    assert cert.spectral_radius == pytest.approx(np.max(np.abs(z)), rel=1e-9)
    assert cert.min_damping_ratio == pytest.approx(np.min(zeta), rel=1e-9)
    assert cert.eigenvalue_unstable_poles == int(np.sum(np.abs(z) >= 1.0))
    assert cert.stability_agrees


@pytest.mark.slow
def test_demo_certificates_eigen_numbers_equal_the_dense_decomposition():
    """The demo's two-gain law on two default-mesh luton1991 design plants (1166 states):
    the certificate's spectral radius, minimum aeroelastic damping ratio and flutter-branch
    damping (Arnoldi, verified by the argument principle) equal those of numpy's dense
    eigen-decomposition of the same closed loop with the same structural selector, to 1e-9
    relative (both at round-off: ~1e-11 seen)."""
    import importlib.util
    import pathlib

    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.controllers import close_loop
    from aeroservo.workflows.stages import MIN_STRUCTURAL_SHARE, certify_law

    path = pathlib.Path(__file__).parents[2] / "benchmarks" / "certificate.py"
    spec = importlib.util.spec_from_file_location("certificate_benchmark", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    law = bench.demo_law()
    case, plants = bench.plants_for(law, 2)
    certs = certify_law(case, law, plants).certificates
    actuator = plants.options.actuator()
    items = zip(plants.models, plants.plants, plants.flutter_references, certs, strict=True)
    for model, full, (idx, ref), cert in items:
        A = np.asarray(close_loop(model.system, law, speed_m_s=full.speed_m_s, actuator=actuator).A)
        z, V = np.linalg.eig(A)
        circ = math.pi * model.operating_point["speed_m_s"] * case.geometry.root_chord_m
        labels = list(model.system.state_labels)
        mask = structural_mode_mask(
            z, V[: full.n_wing_states], labels, model.n_q, circ, min_share=MIN_STRUCTURAL_SHARE
        )
        s = np.log(z[mask]) / full.dt_s
        zeta = -s.real / np.abs(s)
        W = V[np.asarray(idx)][:, mask]
        branch = int(np.argmax(np.abs(np.conj(ref) @ (W / np.linalg.norm(W, axis=0)))))
        assert cert.eigenvalues_z.size < A.shape[0] / 10  # Arnoldi's outer eigenvalues
        assert cert.spectral_radius == pytest.approx(np.max(np.abs(z)), rel=1e-9)
        assert cert.min_damping_ratio == pytest.approx(np.min(zeta), rel=1e-9)
        assert cert.flutter_branch_damping_ratio == pytest.approx(zeta[branch], rel=1e-9)
        assert cert.eigenvalue_unstable_poles == int(np.sum(np.abs(z) >= 1.0))
