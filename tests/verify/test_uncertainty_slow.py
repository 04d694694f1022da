"""Monte Carlo clearance on the 8 x 2 lattice: the re-assembly against the full
re-linearisation of a trimmed perturbed wing, each sample's verdict against an independent
closed loop (the march's loop, ``controllers.close_loop``, and dense eigenvalues of the
perturbed case's own linearisation), a rerun that resumes from the work folder, and the same
samples on two dask workers as serially."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aeroservo.config import with_overrides
from aeroservo.verify.uncertainty import Distribution, UncertaintyDeclaration, perturbed_case

pytestmark = pytest.mark.slow

SPEED_M_S = 95.0


def test_reassembly_follows_the_full_relinearisation_of_a_trimmed_wing(coarse_case):
    """Trimmed to the case's lift, a stiffer or softer, heavier or lighter wing deflects
    differently, so the nominal aerodynamics are an approximation (the module notes). The
    re-assembly must still carry nearly all of what the perturbation does to each oscillatory
    aeroelastic eigenvalue: the distance to the full re-linearisation at most 5 % of the
    eigenvalue's shift from the nominal (measured: 1.7 % at most), and the damping ratio of
    the lightly damped modes within 5e-4 (a thirtieth of the 0.015 requirement; measured
    1.5e-4)."""
    from aeroservo.linear import linearize
    from aeroservo.linear.perturbed import aero_part, reassemble

    kw = {"trim_lift_N": float(coarse_case.flight.trim_lift_N)}
    nominal = linearize(coarse_case, speed_m_s=90.0, **kw)
    wing = perturbed_case(
        coarse_case,
        {"bending_stiffness_factor": 0.9, "torsion_stiffness_factor": 0.9, "mass_factor": 1.05},
    )
    reused = reassemble(aero_part(nominal), wing)
    pinned = with_overrides(wing, [f"discretisation.time_step_s={nominal.dt_s!r}"])
    full = linearize(pinned, speed_m_s=90.0, **kw)
    assert full.operating_point["alpha_rad"] != nominal.operating_point["alpha_rad"]
    modes = zip(
        nominal.aeroelastic_modes(),
        reused.aeroelastic_modes(),
        full.aeroelastic_modes(),
        strict=True,
    )
    checked = 0
    for n, r, f in modes:
        if f["damping_ratio"] >= 0.99:  # a real (aerodynamic lag) root, not a vibration mode
            continue
        shift = abs(f["eigenvalue_s"] - n["eigenvalue_s"])
        assert abs(r["eigenvalue_s"] - f["eigenvalue_s"]) <= 0.05 * shift
        if f["damping_ratio"] < 0.1:
            assert abs(r["damping_ratio"] - f["damping_ratio"]) <= 5e-4
        checked += 1
    assert checked >= 5


@pytest.fixture(scope="module")
def untrimmed(coarse_case):
    """Gravity off at zero incidence: the equilibrium does not move with the structure, so
    the re-assembly is exact and an independent closed loop can be held to round-off."""
    return with_overrides(coarse_case, ["flight.gravity=false"])


@pytest.fixture(scope="module")
def declaration():
    return UncertaintyDeclaration(
        {
            "torsion_stiffness_factor": Distribution("uniform", low=0.85, high=1.15),
            "actuator_lag_s": Distribution("uniform", low=0.0, high=0.02),
        },
        seed=5,
    )


@pytest.fixture(scope="module")
def law(untrimmed):
    from aeroservo.verify import thesis_velocity_law

    return thesis_velocity_law(untrimmed, -5.0, 50.0, [100.0])


@pytest.fixture(scope="module")
def serial_run(untrimmed, declaration, law, tmp_path_factory):
    from aeroservo.verify.monte_carlo import monte_carlo_clearance

    work = tmp_path_factory.mktemp("mc")
    result = monte_carlo_clearance(
        untrimmed,
        law,
        declaration,
        n_samples=4,
        speeds_m_s=[SPEED_M_S],
        linearize_kwargs={"alpha_rad": 0.0},
        work_dir=work,
        worst_case_starts=1,
        worst_case_evaluations=4,
    )
    return result, work


def test_each_verdict_matches_an_independent_closed_loop(serial_run, untrimmed, law):
    from aeroservo.controllers import Actuator, close_loop
    from aeroservo.coupled.system import time_step_for_case
    from aeroservo.linear import linearize

    result, _ = serial_run
    dt_s = time_step_for_case(untrimmed, SPEED_M_S).dt_s  # the nominal step (module notes)
    for sample in result.samples[:2]:
        params = sample["parameters"]
        wing = perturbed_case(untrimmed, params)
        pinned = with_overrides(wing, [f"discretisation.time_step_s={dt_s!r}"])
        model = linearize(pinned, speed_m_s=SPEED_M_S, alpha_rad=0.0)
        actuator = Actuator(time_constant_s=params["actuator_lag_s"])
        loop = close_loop(model.system, law, speed_m_s=SPEED_M_S, actuator=actuator)
        radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))
        assert float(sample["values"]["stable"]) == pytest.approx(max(radius, 0.0), abs=1e-9)
        assert ("stable" in sample["failures"]) == (radius >= 1.0)


def test_result_json_histogram_and_worst_case(serial_run, tmp_path):
    from aeroservo.report.figures import png_size

    result, _ = serial_run
    data = result.to_json()
    assert data["samples"] == 4
    assert data["cleared_fraction"] == sum(s["passed"] for s in result.samples) / 4
    low, high = data["confidence_interval"]
    assert low <= data["cleared_fraction"] <= high
    worst = data["worst"]
    box = result.declaration.parameters
    for name, value in worst["parameters"].items():
        lo, hi = box[name].box()
        assert lo - 1e-12 <= value <= hi + 1e-12
    lowest = min(float(s["score"]) for s in result.samples)
    assert float(worst["score"]) <= lowest  # the search starts from the lowest sample
    assert worst["failing_requirement"] in ("stable", "min_damping_ratio", "gain_margin_db",
                                            "phase_margin_deg")  # fmt: skip
    json.dumps(data)
    width, height = png_size(result.write_histogram(tmp_path / "mc.png").read_bytes())
    assert width > 300 and height > 100


def test_a_rerun_resumes_from_the_work_folder(serial_run, untrimmed, declaration, law, monkeypatch):
    import aeroservo.verify.monte_carlo as mc

    result, work = serial_run
    assert len(list(work.glob("sample_*.json"))) == 4

    def refuse(task):
        raise AssertionError("a finished sample was computed again")

    monkeypatch.setattr(mc, "run_sample", refuse)
    again = mc.monte_carlo_clearance(
        untrimmed, law, declaration, n_samples=4, speeds_m_s=[SPEED_M_S],
        linearize_kwargs={"alpha_rad": 0.0}, work_dir=work, worst_case_starts=0,
    )  # fmt: skip
    assert again.samples == result.samples


def test_dask_workers_give_the_serial_samples(
    serial_run, untrimmed, declaration, law, verify_cluster
):
    from aeroservo.sweeps.executor import ExecutorOptions
    from aeroservo.verify.monte_carlo import monte_carlo_clearance

    result, _ = serial_run
    on_dask = monte_carlo_clearance(
        untrimmed, law, declaration, n_samples=4, speeds_m_s=[SPEED_M_S],
        linearize_kwargs={"alpha_rad": 0.0}, worst_case_starts=0,
        executor=ExecutorOptions(scheduler=verify_cluster),
    )  # fmt: skip
    for a, b in zip(on_dask.samples, result.samples, strict=True):
        assert a["parameters"] == b["parameters"] and a["failures"] == b["failures"]
        assert a["values"] == pytest.approx(b["values"], rel=1e-9)
