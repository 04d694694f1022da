"""Coupled aeroelastic system: integrators, the coupled state equation, statics, time march."""

from aeroservo.coupled.integrators import (
    INTEGRATORS,
    CarriedRhs,
    Hamming,
    HammingHistory,
    Integrator,
    RK4History,
    RungeKutta4,
    StepReport,
    StepState,
    Trajectory,
    get_integrator,
    integrate,
)
from aeroservo.coupled.march import (
    HAMMING_OMEGA_DT_LIMIT,
    Disturbance,
    MarchResult,
    MarchSettings,
    choose_corrector_passes,
    simulate,
)
from aeroservo.coupled.runs import CaseRun, run_march
from aeroservo.coupled.speed_ramp import RampedLaw, RampGust, SpeedRamp
from aeroservo.coupled.static import StaticSolution, aeroelastic_stiffness, solve_static
from aeroservo.coupled.system import SENSOR_STATION_FRAC, AeroelasticSystem
from aeroservo.coupled.trim import divergence_speed_m_s, trim_alpha, trim_guess_rad

__all__ = [
    "HAMMING_OMEGA_DT_LIMIT",
    "SENSOR_STATION_FRAC",
    "AeroelasticSystem",
    "CaseRun",
    "Disturbance",
    "MarchResult",
    "MarchSettings",
    "RampGust",
    "RampedLaw",
    "SpeedRamp",
    "StaticSolution",
    "aeroelastic_stiffness",
    "choose_corrector_passes",
    "run_march",
    "simulate",
    "solve_static",
    "trim_alpha",
    "trim_guess_rad",
    "divergence_speed_m_s",
    "INTEGRATORS",
    "CarriedRhs",
    "Hamming",
    "HammingHistory",
    "Integrator",
    "RK4History",
    "RungeKutta4",
    "StepReport",
    "StepState",
    "Trajectory",
    "get_integrator",
    "integrate",
]
