"""Every core busy during design (issue 24 items 3, 4): the same results as serial.

References, independent of the parallel code paths:

- the serial design of the same case and spec (``executor=None``: the chain as it ran
  before the executor existed); every task is the same computation on the same inputs
  (a lift trim's guesses are the serial chain's), and IPOPT (MUMPS, one thread per worker)
  is deterministic, so the parallel design must equal it **bit for bit** (gains, every
  certificate's numbers);
- the IPOPT starts of a toy synthesis run in two fresh processes (a process pool, not the
  dask executor) against the same starts in this process: bit for bit;
- a worker killed in the middle of a task: the round still returns every task's result
  (the scheduler reruns the lost task), counted by the tasks' own marker files;
- the warm start: the previous law's gains written to the work folder are the next
  design's first IPOPT start, refitted to changed bounds by the closed form of
  :func:`aeroservo.workflows.design.warm_theta` (checked against hand arithmetic).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
from pathlib import Path

import numpy as np
import pytest

from aeroservo.design.output_feedback import ControllerStructure, synthesize
from aeroservo.design.plant import torsion_mode_plant
from aeroservo.design.spec import parse_spec
from aeroservo.workflows.design import WARM_START, design_controller, warm_record, warm_theta

#: The coarse two-gain design: 2 speeds, 2 starts, trimmed to the case's lift (the parallel
#: linearisations trim from the serial chain's guesses), the open-loop point given and the
#: closed-loop search skipped (no sweeps: their executor path is tests/sweeps'), reduced to
#: a Hankel tolerance of 0.05 (small NLPs: the test compares the machinery, not the law).
SPEC = {
    "structure": "velocity",
    "sensors": ["bending_velocity_m_s", "twist_rate_rad_s"],
    "gain_bounds": [0.2, 0.5],
    "speeds": {
        "min_m_s": 60.0,
        "max_flutter_ratio": 1.4,
        "count": 2,
        "closed_loop_max_flutter_ratio": 0.0,
        "open_loop_flutter_m_s": 85.0,
        "open_loop_flutter_frequency_rad_s": 19.0,
    },
    "trim": {"lift_N": 7819.0},
    "objective": {"n_starts": 2, "seed": 0, "hankel_tol": 0.05},
}

#: Certificate numbers compared bit for bit.
NUMBERS = (
    "spectral_radius",
    "min_damping_ratio",
    "flutter_branch_damping_ratio",
    "gain_margin_db",
    "phase_margin_deg",
    "disk_margin",
)


def _call(payload: bytes) -> bytes:
    import cloudpickle

    fn, task = cloudpickle.loads(payload)
    return cloudpickle.dumps(fn(task))


class _PoolSession:
    """A session-like executor over a spawned process pool (independent of dask; the
    tasks travel by cloudpickle, as dask sends them: python-control state spaces hold
    lambdas)."""

    serial = False

    def __init__(self, pool):
        self.pool = pool

    def map(self, fn, tasks, on_result=None):
        import cloudpickle

        payloads = [cloudpickle.dumps((fn, task)) for task in tasks]
        out = [cloudpickle.loads(b) for b in self.pool.map(_call, payloads)]
        for result in out:
            if on_result is not None:
                on_result(result)
        return out


@pytest.mark.slow  # two spawned processes import the design layer (seconds each)
def test_ipopt_starts_in_other_processes_equal_serial_bit_for_bit():
    plants = [torsion_mode_plant(), torsion_mode_plant(dt_s=0.004)]
    structure = ControllerStructure(("twist_rate_rad_s",), (0.2,))
    kwargs = {"decay_rate_1_s": 0.05, "n_starts": 3, "seed": 1}
    serial = synthesize(plants, structure, **kwargs)
    spawn = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=spawn) as pool:
        other = synthesize(plants, structure, executor=_PoolSession(pool), **kwargs)
    assert np.array_equal(serial.theta, other.theta)
    assert serial.objective == other.objective
    for a, b in zip(serial.starts, other.starts, strict=True):
        assert a["theta"] == b["theta"] and a["ipopt_iterations"] == b["ipopt_iterations"]


def test_warm_theta_refits_a_changed_schedule_and_bounds():
    old = ControllerStructure(
        ("bending_velocity_m_s", "twist_rate_rad_s"),
        (0.2, 0.5),
        schedule="linear",
        reference_speed_m_s=100.0,
    )
    record = warm_record(old, [0.5, -0.4, 0.1, 0.2], [60.0, 140.0])
    # K(V) = (K0 + v K1) bounds, v = (V - 100)/100: at 60 m/s (0.5 - 0.04) 0.2 = 0.092 and
    # (-0.4 - 0.08) 0.5 = -0.24; at 140 m/s 0.108 and -0.16
    assert np.allclose(record["gains"], [[0.092, -0.24], [0.108, -0.16]], rtol=0, atol=1e-15)
    new = ControllerStructure(("bending_velocity_m_s", "twist_rate_rad_s"), (0.4, 0.5))
    # unscheduled: the least-squares constant is the mean gain, over the new bounds
    theta = warm_theta(record, new, [60.0, 140.0])
    assert np.allclose(theta, [0.1 / 0.4, -0.2 / 0.5], rtol=0, atol=1e-15)
    dynamic = ControllerStructure(("bending_velocity_m_s", "twist_rate_rad_s"), (0.4, 0.5), 1)
    assert warm_theta(record, dynamic, [60.0]) is None


def _die_once(marker_dir: str) -> int:
    """Kill this worker the first time (a marker file says it was tried), then return."""
    marker = Path(marker_dir) / "tried"
    if not marker.exists():
        marker.write_text(str(os.getpid()))
        os._exit(1)  # noqa: SLF001 - the worker process dies mid-task
    return os.getpid()


@pytest.fixture(scope="module")
def session():
    from aeroservo.sweeps import ExecutorOptions

    with ExecutorOptions(workers=2, dashboard=False).session() as open_session:
        yield open_session


@pytest.mark.slow
def test_a_killed_worker_loses_no_task(session, tmp_path):
    pid = session.map(_die_once, [str(tmp_path)])[0]
    assert (tmp_path / "tried").read_text() != str(pid)  # a second process finished it


@pytest.mark.slow
def test_design_on_two_workers_equals_serial_bit_for_bit(coarse_case, session, tmp_path):
    spec = parse_spec(SPEC)
    serial = design_controller(coarse_case, spec)
    on_two = design_controller(coarse_case, spec, executor=session, work_dir=tmp_path)
    assert np.array_equal(serial.synthesis.theta, on_two.synthesis.theta)
    assert serial.synthesis.objective == on_two.synthesis.objective
    for a, b in zip(serial.certificates, on_two.certificates, strict=True):
        for name in NUMBERS:
            assert getattr(a, name) == getattr(b, name), (a.speed_m_s, name)
    # the work folder kept every linear model and every IPOPT start as it arrived, and the
    # law for a warm start
    kept = set(os.listdir(tmp_path))
    assert {f"model_{float(v)!r}.pkl" for v in on_two.design_speeds_m_s} <= kept
    assert {"start_0.pkl", "start_1.pkl", WARM_START} <= kept
    # a neighbour spec (one start) in the same folder: nothing resumed, the previous law is
    # the only IPOPT start
    neighbour = SPEC | {"objective": {**SPEC["objective"], "n_starts": 1}}
    warm = design_controller(coarse_case, parse_spec(neighbour), work_dir=tmp_path)
    # (through the SI gains and back: equal to rounding)
    start = np.asarray(warm.synthesis.starts[0]["theta0"])
    assert np.allclose(start, on_two.synthesis.theta, rtol=1e-12, atol=1e-15)
    assert any("warm start" in note for note in warm.notes)
    # IPOPT started at the previous optimum stays there (its tolerance 1e-8 on the scaled
    # problem): the objective no worse than before, to 1e-6
    assert warm.synthesis.objective <= on_two.synthesis.objective * (1 + 1e-6)
