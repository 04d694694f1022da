"""``aeroservo demo``: what the README says the demo prints, checked on the demo's own output.

The README's quick start (and docs/design.md, "Measured: the demo's two laws") claims, for
``make demo`` on luton1991: open-loop flutter 81.2 m/s; both laws meet every certified
requirement (flutter-branch and every-mode damping, 6 dB / 45 deg at the actuator,
closed-loop flutter >= 1.5 x: two-gain stable to 2.0 x, LQG 1.95 x); the two-gain law's
kicks (at 1.23, 1.54 and 1.85 x the flutter speed) pass, the march matching the linear
damping to 4.3e-4; the LQG's kick passes (march 0.167 against linear 0.176) and its gust run
FAILs (the gust raises the tip twist); in the gust the LQG cuts the RMS root bending moment by
25 % and raises the RMS tip twist x 2.11. This test runs
the demo as ``make demo`` does (printed text, no ``--json``) and reads the numbers from the
printed lines: one run per session (``demo_run`` in tests/conftest.py), one test per claim.
"""

from __future__ import annotations

import json
import re

import pytest

pytestmark = pytest.mark.slow  # the demo: about four minutes

README_FLUTTER_M_S = 81.2
README_FLUTTER_RAD_S = 19.20  # docs/design.md; printed to 0.1 rad/s


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"the demo printed no line matching {pattern!r}"
    return float(match.group(1))


def _law_block(text: str, name: str) -> str:
    """The printed block of one law: its summary line and the indented lines below it."""
    match = re.search(rf"^{re.escape(name)}: closed-loop flutter .*?(?=^\S|\Z)", text, re.M | re.S)
    assert match, f"the demo printed no block for {name}"
    return match.group(0)


@pytest.fixture(scope="module")
def demo(demo_run):
    """``(printed text, out directory)`` of the session's demo run, which exited 0."""
    status, text, out = demo_run
    assert status == 0, text[-2000:]
    return text, out


@pytest.fixture(scope="module")
def laws(demo):
    """The printed blocks of the two laws: ``(two-gain, LQG)``."""
    text, _ = demo
    return _law_block(text, "velocity-multipoint"), _law_block(text, "lqg-accelerometers")


@pytest.fixture(scope="module")
def v_f(demo) -> float:
    """The printed open-loop flutter speed of the UVLM linear models [m/s]."""
    return _number(r"UVLM linear models: flutter ([\d.]+) m/s", demo[0])


def test_open_loop_flutter_is_the_readme_s(demo, v_f):
    text, _ = demo
    # open-loop flutter of the linear UVLM models at constant lift: the bisection closes the
    # bracket to 0.1 m/s and the line prints 1 decimal, the README rounds to 0.1 m/s
    w_f = _number(r"UVLM linear models: flutter [\d.]+ m/s at ([\d.]+) rad/s", text)
    assert v_f == pytest.approx(README_FLUTTER_M_S, abs=0.15)
    assert w_f == pytest.approx(README_FLUTTER_RAD_S, abs=0.06)
    # strip-theory p-k of the thesis wing (docs/pk.md: 75.8 m/s, 19.3 rad/s), an independent
    # estimate printed beside it
    assert _number(r"strip-theory p-k:\s+flutter ([\d.]+) m/s", text) == pytest.approx(
        75.8, abs=0.1
    )


def test_both_laws_meet_every_requirement_with_the_readme_s_margins(laws, v_f):
    two_gain, lqg = laws
    for block in (two_gain, lqg):
        # "both laws meet every certified requirement": no "not met" line
        assert "not met:" not in block, block
        # each law's open loop is the printed open-loop flutter speed
        assert _number(r"\(open loop ([\d.]+)\)", block) == pytest.approx(v_f, abs=0.05)
        # the margins at the actuator meet the requirement (6 dB, 45 deg; PM printed to 1 deg)
        gm = _number(r"GM ([\d.]+) dB", block)
        pm = _number(r"PM ([\d.]+) deg", block)
        assert gm >= 6.0 and pm >= 45.0, block
    # docs/design.md's margins (two-gain 9.6 dB / 45.9 deg, LQG 7.8 dB / 47.9 deg), printed to
    # 0.1 dB and 1 deg: the rounding (0.05 dB + 0.05 dB; 0.5 deg + 0.05 deg) plus 0.15 dB /
    # 0.5 deg for the optimiser's stopping tolerance on another machine's BLAS
    assert _number(r"GM ([\d.]+) dB", two_gain) == pytest.approx(9.6, abs=0.25)
    assert _number(r"PM ([\d.]+) deg", two_gain) == pytest.approx(45.9, abs=1.1)
    assert _number(r"GM ([\d.]+) dB", lqg) == pytest.approx(7.8, abs=0.25)
    assert _number(r"PM ([\d.]+) deg", lqg) == pytest.approx(47.9, abs=1.1)


def test_closed_loop_flutter_ratios_are_the_readme_s(laws, v_f):
    two_gain, lqg = laws
    # closed-loop flutter >= 1.5 x: the two-gain law stable to 2.0 x (the search's end), the
    # LQG 1.95 x (158.6 m/s); ratios of values printed to 0.1 m/s (0.001 each) against the
    # README's 2 decimals (0.005), plus 0.006 for the bisection brackets (0.1 m/s at 81 m/s
    # and at 159 m/s); the two-gain law's search ends at 2.0 x the unrounded V_f
    searched = _number(r"closed-loop flutter none up to ([\d.]+) m/s", two_gain)
    assert searched / v_f == pytest.approx(2.0, abs=0.01)
    lqg_flutter = _number(r"closed-loop flutter ([\d.]+) m/s", lqg)
    assert lqg_flutter / v_f == pytest.approx(1.95, abs=0.013)
    assert lqg_flutter / v_f >= 1.5


def test_pass_fail_per_run_is_the_readme_s(laws, v_f):
    two_gain, lqg = laws
    # PASS/FAIL per run, as printed: the two-gain law's three kicks pass, at the README's
    # ratios of the flutter speed (printed to 0.1 m/s: 0.05 m/s over 81 m/s is 6e-4 of ratio,
    # the ratios are exact in the spec); the LQG's kick passes, its gust run FAILs
    two_gain_runs = dict(re.findall(r"^  (\S+).*: (pass|FAIL)$", two_gain, re.M))
    lqg_runs = dict(re.findall(r"^  (\S+).*: (pass|FAIL)$", lqg, re.M))
    assert sorted(two_gain_runs.values()) == ["pass"] * 3, two_gain
    speeds = [float(v.replace("p", ".")) for v in re.findall(r"kick_([\dp]+)mps", two_gain)]
    assert [v / v_f for v in speeds] == pytest.approx([1.23, 1.54, 1.85], abs=2e-3)
    verdict_by_kind = {name.split("_")[0]: verdict for name, verdict in lqg_runs.items()}
    assert verdict_by_kind == {"kick": "pass", "gust1": "FAIL"}, lqg


def test_march_matches_the_linear_damping(laws):
    two_gain, lqg = laws
    # the two-gain law: the march's freely identified damping matches the linear loop's to
    # the README's 4.3e-4 (measured 4.28e-4 at 99.9 m/s: 0.09693 against 0.09736), plus the
    # printing to 4 decimals (5e-5 on each value)
    pairs = re.findall(r"zeta march ([+-][\d.]+) / linear ([+-][\d.]+)", two_gain)
    assert len(pairs) == 3
    for zn, zl in pairs:
        assert float(zn) == pytest.approx(float(zl), abs=5.3e-4)
    # the LQG's kick: the README's 0.167 (march) against 0.176 (linear) on the flutter branch,
    # printed to 4 decimals and stated to 3 (5e-4 each)
    ((zn, zl),) = re.findall(r"zeta march ([+-][\d.]+) / linear ([+-][\d.]+)", lqg)
    assert float(zn) == pytest.approx(0.167, abs=6e-4)
    assert float(zl) == pytest.approx(0.176, abs=6e-4)


def test_gust_alleviation_is_the_readme_s(laws):
    _, lqg = laws
    # the gust at 0.8 x V_f (3 s records, seeded): README RBM -25 %, tip twist x 2.11, printed
    # as whole per cent (0.5 % each)
    rbm, twist = GUST_RE.search(lqg).groups()
    assert float(rbm) == pytest.approx(-25, abs=0.5) and float(rbm) <= -20
    assert float(twist) == pytest.approx(111, abs=0.5)


def test_reports_and_files_are_the_readme_s(demo):
    _, out = demo
    # the reports' verdicts: the two-gain law PASS, the LQG FAIL (its kick and gust runs)
    verdicts = {
        name: json.loads((out / name / "report.json").read_text())["verdict"]
        for name in ("velocity", "lqg")
    }
    assert verdicts == {"velocity": "PASS", "lqg": "FAIL"}
    # the files the README says the demo writes
    for name in ("velocity", "lqg"):
        for file in ("runs.rrd", "controller.json", "report.html", "report.json"):
            assert (out / name / file).stat().st_size > 0, f"{name}/{file}"
    summary = json.loads((out / "summary.json").read_text())
    # the LQG flies two bands: gust alleviation below V_f, flutter suppression above
    assert [b["up_to_m_s"] is None for b in summary["lqg"]["design"]["bands"]] == [False, True]


GUST_RE = re.compile(
    r"gust [\d.]+ m/s \(.*\): RMS root bending moment .*\(([+-]\d+) %\), "
    r"RMS tip twist ([+-]\d+) %"
)
