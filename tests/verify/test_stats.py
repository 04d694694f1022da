"""RMS of the verification's histories (aeroservo.verify.rms) against closed forms.

References: the RMS of a sum of sinusoids over whole periods, sqrt(c^2 + sum a_k^2 / 2);
Parseval's theorem for a random record (the mean square equals the discrete spectrum's
energy / N^2, computed by numpy's FFT).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.verify import rms


def test_rms_of_sinusoids_over_whole_periods_is_the_closed_form():
    n, dt = 2000, 1e-3  # 2 s: whole periods of 1, 3.5 and 12 Hz
    t = np.arange(n) * dt
    x = 0.3 + 2.0 * np.sin(2 * math.pi * 1.0 * t) + 0.5 * np.cos(2 * math.pi * 3.5 * t + 0.4)
    x += 0.1 * np.sin(2 * math.pi * 12.0 * t)
    expected = math.sqrt(0.3**2 + (2.0**2 + 0.5**2 + 0.1**2) / 2)
    assert rms(x) == pytest.approx(expected, rel=1e-12)


def test_rms_satisfies_parseval_for_a_seeded_random_record():
    x = np.random.default_rng(7).normal(scale=3.0, size=4097)
    spectrum = np.fft.fft(x)
    assert rms(x) == pytest.approx(math.sqrt(np.sum(np.abs(spectrum) ** 2)) / x.size, rel=1e-12)
    assert rms([]) == 0.0
