"""The closed-loop flutter boundary against the independent closed-loop speed locus.

Reference: ``speed_locus_summary`` (``aeroservo rootlocus --speeds``) closes the thesis's
law on the velocity-feedback channel cut out of the same linear models
(``velocity_feedback_plant`` + ``closed_loop_matrix``, thesis gains converted per speed) and
tracks all eigenvalues; ``flutter_sweep(..., controller=...)`` closes the loop with
``close_loop`` (the march's timing) and tracks the structural branches. On the coarse
lattice both must give the same aeroelastic dampings at every lattice speed and bracket the
closed-loop flutter speed the same way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.aeroelastic import flutter_sweep
from aeroservo.config import load_case
from aeroservo.verify import thesis_velocity_law

COARSE = ["discretisation.n_chord=2", "discretisation.n_span=8"]
SPEEDS = np.array([70.0, 100.0, 130.0])
ALPHA_DEG = 1.2


@pytest.fixture(scope="module")
def case():
    return load_case("luton1991", COARSE)


def test_closed_loop_boundary_agrees_with_the_speed_locus(case, tmp_path):
    from aeroservo.cli.rootlocus_cmd import speed_locus_summary
    from aeroservo.figures import plot_flutter_open_closed

    law = thesis_velocity_law(case, -5.0, 50.0, SPEEDS)
    common = dict(alpha_rad=math.radians(ALPHA_DEG), curvature="linear", speed_tol_m_s=2.0)
    closed = flutter_sweep(case, SPEEDS, controller=law, **common)
    locus = speed_locus_summary(case, SPEEDS, ALPHA_DEG, (-5.0, 50.0), gain_convention="thesis")
    ref_f = np.array([b["frequency_rad_s"] for b in locus["branches"]]).T  # (speed, branch)
    ref_z = np.array([b["damping_ratio"] for b in locus["branches"]]).T
    for i in range(SPEEDS.size):
        for b in range(closed.damping_ratio.shape[1]):
            w, z = closed.frequencies_rad_s[i, b], closed.damping_ratio[i, b]
            if not (w < 100.0):
                continue
            k = int(np.argmin(np.abs(ref_f[i] - w) + 1e3 * np.abs(ref_z[i] - z)))
            # same eigenvalues of the same closed loop, two assemblies: round-off
            assert ref_f[i, k] == pytest.approx(w, rel=1e-6), (SPEEDS[i], b)
            assert ref_z[i, k] == pytest.approx(z, abs=1e-6), (SPEEDS[i], b)
    first = locus["first_unstable_speed_m_s"]
    if closed.flutter_speed_m_s is None:
        assert first is None or first > SPEEDS[-1]
    else:
        k = int(np.searchsorted(SPEEDS, closed.flutter_speed_m_s))
        assert first is not None and SPEEDS[k - 1] < first <= SPEEDS[k] + 1e-9
    open_loop = flutter_sweep(case, SPEEDS, **common)
    assert open_loop.flutter_speed_m_s is not None and 70 < open_loop.flutter_speed_m_s < 100
    png = plot_flutter_open_closed(open_loop, closed, tmp_path / "f.png")
    assert png.stat().st_size > 10_000


def test_pk_refuses_a_controller(case):
    from aeroservo.errors import CaseError

    law = thesis_velocity_law(case, -5.0, 50.0, SPEEDS)
    with pytest.raises(CaseError, match="uvlm"):
        flutter_sweep(case, SPEEDS, method="pk", controller=law)
