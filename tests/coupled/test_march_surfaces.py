"""The march of a wing with several control surfaces: a command vector, an actuator each.

Reference: the single-surface marches of the same geometry. ``luton1991-two-surface`` on the
uniform 8-strip lattice has its span edges (0.25, 0.625, 0.75 L) and its hinge (0.75 c) on
panel lines, so the flap-only and the aileron-only wings have the same panels; a march of the
two-surface wing commanding one surface and holding the other at zero must reproduce the
single-surface march (the scalar path, unchanged since before several surfaces existed) to
round-off of the geometry's assembly (1e-10 relative over 30 steps near flutter).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aeroservo.config import load_case
from aeroservo.controllers import Actuator, SurfaceActuators
from aeroservo.coupled.march import MarchSettings, simulate
from aeroservo.coupled.system import AeroelasticSystem
from aeroservo.errors import CaseError

FLAP_ONLY = "control_surfaces=[{name='flap', span_start_frac=0.25, span_end_frac=0.625}]"
CHANNELS = ("tip_twist_rad", "root_bending_moment_N_m", "CL", "bending_acceleration_m_s2")


class _Sine:
    """A 0.2 s sine command of 0.01 rad on one surface (``index``) or, as a scalar, on the one."""

    def __init__(self, index=None):
        self.index = index

    def command_rad(self, readings):
        u = 0.01 * math.sin(2.0 * math.pi * readings.t_s / 0.2) if readings.t_s < 0.2 else 0.0
        if self.index is None:
            return u
        out = np.zeros(2)
        out[self.index] = u
        return out


def _march(case, law, actuator=None, n_steps=30):
    system = AeroelasticSystem(case, speed_m_s=90.0, alpha_rad=math.radians(1.5))
    settings = MarchSettings(n_steps=n_steps, controller=law, actuator=actuator or Actuator())
    return simulate(system, settings).dataset


@pytest.mark.slow
def test_one_commanded_surface_reproduces_its_single_surface_march(surface_overrides):
    two = load_case("luton1991-two-surface", surface_overrides)
    for index, single in (
        (0, load_case("luton1991-two-surface", [*surface_overrides, FLAP_ONLY])),
        (1, load_case("luton1991", surface_overrides)),
    ):
        vector = _march(two, _Sine(index))
        scalar = _march(single, _Sine())
        for key in CHANNELS:
            ref = np.asarray(scalar[key])
            assert np.abs(np.asarray(vector[key]) - ref).max() <= 1e-10 * np.abs(ref).max(), key
        name = ("flap", "aileron")[index]
        np.testing.assert_array_equal(
            np.asarray(vector[f"{name}_deflection_rad"]),
            np.asarray(scalar["aileron_deflection_rad"]),  # the one surface's legacy channel
        )
        other = ("flap", "aileron")[1 - index]
        assert not np.any(np.asarray(vector[f"{other}_deflection_rad"]))


def test_each_surface_has_its_own_actuator_and_limits(surface_overrides):
    # a first-order flap (tau = 20 ms) and an ideal aileron with a 0.5 deg stop: the ideal
    # surface takes the saturated command at once, the lag follows 1 - exp(-t / tau)
    two = load_case("luton1991-two-surface", surface_overrides)
    bank = SurfaceActuators(
        ("flap", "aileron"),
        (Actuator(time_constant_s=0.02), Actuator(max_deflection_rad=math.radians(0.5))),
    )

    class Step:
        def command_rad(self, readings):
            return np.array([0.01, 0.02])

    data = _march(two, Step(), bank, n_steps=6)
    t = np.asarray(data["time"])
    flap = np.asarray(data["flap_deflection_rad"])
    aileron = np.asarray(data["aileron_deflection_rad"])
    assert aileron[1:] == pytest.approx(math.radians(0.5), rel=1e-12)
    # Hamming's corrector integrates the lag to its truncation error (dt / tau = 0.28)
    np.testing.assert_allclose(flap[1:], 0.01 * (1.0 - np.exp(-t[1:] / 0.02)), rtol=2e-3)


def test_a_scalar_command_or_a_single_actuator_is_refused_for_two_surfaces(surface_overrides):
    two = load_case("luton1991-two-surface", surface_overrides)
    with pytest.raises(CaseError, match="controller command has shape"):
        _march(two, _Sine(), n_steps=2)
    with pytest.raises(CaseError, match="allowed: a SurfaceActuators"):
        _march(two, _Sine(0), Actuator(time_constant_s=0.01), n_steps=2)


@pytest.mark.slow
def test_a_two_output_law_saved_and_flown_equals_its_one_output_law(tmp_path, surface_overrides):
    # the state-space law [flap; aileron] = [[0, 0], [g1, g2]] [vdot; phidot] (flap held) on
    # the two-surface wing against the one-output law [g1, g2] on the aileron-only wing
    from aeroservo.controllers import StateSpaceController, load_controller, save_controller

    sensors = ("bending_velocity_m_s", "twist_rate_rad_s")
    g = [[0.05, 0.02]]
    two_law = StateSpaceController(
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        np.zeros((2, 0)),
        [[0.0, 0.0], *g],
        sensors,
        outputs=("flap_command_rad", "aileron_command_rad"),
    )
    path = save_controller(tmp_path / "two.json", two_law)
    loaded = load_controller(path)
    assert loaded.outputs == two_law.outputs
    np.testing.assert_array_equal(loaded.D, two_law.D)
    one_law = StateSpaceController(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), g, sensors)
    vector = _march(load_case("luton1991-two-surface", surface_overrides), loaded)
    scalar = _march(load_case("luton1991", surface_overrides), one_law)
    for key in CHANNELS:
        ref = np.asarray(scalar[key])
        assert np.abs(np.asarray(vector[key]) - ref).max() <= 1e-10 * np.abs(ref).max(), key
    assert not np.any(np.asarray(vector["flap_deflection_rad"]))
    with pytest.raises(CaseError, match="controller outputs"):
        swapped = dataclasses.replace(two_law, outputs=("aileron_command_rad", "flap_command_rad"))
        _march(load_case("luton1991-two-surface", surface_overrides), swapped, n_steps=2)


@pytest.mark.slow
def test_trim_with_the_flap_down_needs_less_incidence_by_the_flaps_lift_ratio(surface_overrides):
    # independent of the trim's root finder: the static equilibria's own lift derivatives in
    # alpha and in the flap deflection at the trimmed point; the lift is linear in both to
    # O(alpha^2) (0.1 % at these angles), 0.5 % allowed
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.trim import trim_alpha

    case = load_case("luton1991-two-surface", surface_overrides)

    def make(alpha):
        return AeroelasticSystem(case, speed_m_s=60.0, alpha_rad=alpha)

    target = 2000.0
    flap = np.array([math.radians(2.0), 0.0])
    alpha0, _ = trim_alpha(make, target)
    alpha1, trimmed = trim_alpha(make, target, deflection_rad=flap)
    assert trimmed.lift_N == pytest.approx(target, rel=1e-5)
    h = 1e-4
    lift = {s: solve_static(make(alpha0 + s * h)).lift_N for s in (1.0, -1.0)}
    dlift_dalpha = (lift[1.0] - lift[-1.0]) / (2 * h)
    dlift_dflap = (
        solve_static(make(alpha0), deflection_rad=flap).lift_N - solve_static(make(alpha0)).lift_N
    ) / flap[0]
    assert alpha0 - alpha1 == pytest.approx(dlift_dflap / dlift_dalpha * flap[0], rel=5e-3)
