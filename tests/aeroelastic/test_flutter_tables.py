"""Readable flutter tables (issue 11, item 6): branch names by structural content, Nyquist
flags, rows after divergence, counts, a single speed.

References: the energy fractions of pure modal vectors (closed form), and the in-vacuo
frequencies of the Table 5.1 wing (thesis A.21, A.35): at low speed each aeroelastic branch
lies next to the natural frequency of the coordinate that names it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.aeroelastic.flutter import branch_names, flutter_sweep, parse_speeds
from aeroservo.config import load_case
from aeroservo.structure import build_modal_model

COARSE = [
    "discretisation.n_span=8",
    "structure.n_bending_modes=2",
    "structure.n_torsion_modes=1",
]


def test_branch_names_follow_the_energy_fractions():
    energy = np.array([[0.23, 0.0, 0.77], [0.95, 0.05, 0.0], [0.9, 0.0, 0.1]])
    names = branch_names(energy, ("B1", "B2", "C1"))
    assert names == ("C1 (B1 23 %)", "B1", "B1 (C1 10 %)")
    # equal names are numbered in order
    assert branch_names(np.array([[1.0, 0.0], [1.0, 0.0]]), ("B1", "C1")) == ("B1", "B1 #2")


def test_single_speed_is_accepted():
    assert parse_speeds("80").tolist() == [80.0]


@pytest.fixture(scope="module")
def sweep():
    # 30 m/s has an equilibrium; 250 m/s is beyond the static divergence (196 m/s on the
    # preset lattice, docs/coupled.md); 300 m/s then is not analysed
    case = load_case("luton1991", COARSE)
    return case, flutter_sweep(case, [30.0, 250.0, 300.0], alpha_rad=0.0, speed_tol_m_s=5.0)


def test_branches_are_named_by_their_structural_content(sweep):
    case, result = sweep
    model = build_modal_model(case)
    # closed forms (thesis A.21, A.35): (alpha_n / L)^2 sqrt(EI / m), (pi / 2L) sqrt(GJ / I)
    bend = math.sqrt(0.3686e6 / 10.0) / 10.0**2
    omega = {
        "B1": 1.8751**2 * bend,
        "B2": 4.6941**2 * bend,
        "C1": math.pi / 20.0 * math.sqrt(0.2493e6 / 15.0),
    }
    for b, name in enumerate(result.branch_labels):
        dominant = name.split()[0]
        # at 30 m/s (dynamic pressure 1/10 of the flutter's) every branch is within 10 % of
        # the natural frequency of its dominant coordinate
        assert result.frequencies_rad_s[0, b] == pytest.approx(omega[dominant], rel=0.10)
        assert max(result.branch_energy[b], key=result.branch_energy[b].get) == dominant
    assert sorted(n.split()[0] for n in result.branch_labels) == sorted(model.labels)


def test_rows_after_divergence_say_why_and_count(sweep):
    _, result = sweep
    payload = result.to_json()
    rows = payload["table"]
    assert rows[0]["status"] == "solved"
    assert rows[1]["status"].startswith("no equilibrium")
    assert rows[2]["status"] == "after static divergence at 250 m/s"
    assert payload["n_speeds_requested"] == 3 and payload["n_speeds_solved"] == 1
    # the automatic step keeps every retained mode far below pi/dt: nothing flagged
    assert rows[0]["nyquist_rad_s"] == pytest.approx(math.pi * 30.0 / 0.25, rel=1e-9)
    assert not any(m["near_nyquist"] for m in rows[0]["modes"])
    assert result.divergence_speed_m_s is not None and result.divergence_speed_m_s < 250.0
