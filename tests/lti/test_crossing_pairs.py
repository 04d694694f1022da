"""A loop that touches the unit circle between grid points: the pair of gain crossings is
found and the phase and delay margins are read there.

The loop is ``L = g H(z) z^-d`` with ``H`` the constant-peak-gain digital resonator
(Steiglitz, Computer Music Journal 18(4), 1994; as in tests/verify/test_envelope.py): ``|H|
<= 1`` with ``H = 1`` only at ``w0``, so ``|L| > 1`` only in a band around ``w0`` narrower than
any grid spacing there (r = 0.9999: the resonance is 0.04 rad/s wide, ``|L| > 1`` over a
thirtieth of that, 0.0013 rad/s, for g = 1.0005). The delay turns the peak to ``arg L = -w0 d dt``,
away from -1, so the loop is stable and the margins are those of the two crossings. The
reference is the closed-form ``H`` solved for ``g |H| = 1`` by scipy's brentq on either side
of ``w0``, independent of the certificate's grid and searches.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import scipy.optimize

from aeroservo.design.certificate import analyse_loop, loop_margins
from aeroservo.lti.frequency import SchurResponse

DT, R, W0, DELAY, GAIN = 0.005, 0.9999, 50.0, 6, 1.0005
COS_THETA = math.cos(W0 * DT) * (1 + R**2) / (2 * R)


def _h(w):
    z = np.exp(1j * np.asarray(w, dtype=float) * DT)
    return 0.5 * (1 - R**2) * (1 - z**-2) / (1 - 2 * R * COS_THETA / z + R**2 / z**2)


def _loop(w):
    return GAIN * _h(w) * np.exp(-1j * np.asarray(w, dtype=float) * DT * DELAY)


def _response() -> SchurResponse:
    c = 0.5 * (1 - R**2)
    H = ct.tf([c, 0.0, -c], [1.0, -2 * R * COS_THETA, R**2], DT)
    G = ct.ss(H * ct.tf([1.0], [1.0] + [0.0] * DELAY, DT))
    return SchurResponse(G.A, G.B, G.C, G.D, DT)


def _reference():
    """Phase margin [deg] and delay margin [s] at the two closed-form crossings."""
    f = lambda w: GAIN * abs(_h(w)) - 1.0  # noqa: E731
    brackets = ((W0 - 0.02, W0), (W0, W0 + 0.02))
    crossings = [scipy.optimize.brentq(f, *b, xtol=1e-13) for b in brackets]
    L = _loop(np.array(crossings))
    pm = min(abs((math.degrees(np.angle(x)) + 180.0 + 180.0) % 360.0 - 180.0) for x in L)
    lags = [(np.angle(x) + math.pi) % (2 * math.pi) / w for x, w in zip(L, crossings, strict=True)]
    delay = min(lags)
    return crossings, pm, delay


def test_a_crossing_pair_between_grid_points_sets_the_phase_and_delay_margins():
    crossings, pm_ref, delay_ref = _reference()
    assert 0 < crossings[1] - crossings[0] < 2e-3  # the band where |L| > 1 [rad/s]
    controller = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[-GAIN]]))
    loop = analyse_loop(_response(), controller)
    # the certificate's refined grid has no point with |L| > 1: nothing to see without the search
    assert np.max(np.abs(loop.L)) < 1.0
    assert np.allclose(loop.L, _loop(loop.omega_rad_s), rtol=1e-9, atol=1e-12)
    assert loop.nyquist_unstable_poles == 0
    # the crossings are root-found to 1e-10 relative in omega: the margins to far better
    # than the 1e-6 the issue asks
    assert abs(loop.phase_margin_deg - pm_ref) < 1e-6 * pm_ref
    assert abs(loop.delay_margin_s - delay_ref) < 1e-6 * delay_ref


def test_loop_margins_finds_the_pair_on_a_plain_grid():
    omega = np.linspace(W0 - 5.003, W0 + 4.997, 1001)  # 0.01 rad/s apart, W0 between two
    assert np.max(np.abs(_loop(omega))) < 1.0
    _, _, pm = loop_margins(_loop(omega), omega, _loop)
    assert abs(pm - _reference()[1]) < 1e-6 * pm
