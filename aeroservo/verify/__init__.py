"""Verification of a controller in the nonlinear march against its linear closed loop,
and the clearance report built from it (docs/verification.md)."""

from aeroservo.verify.laws import thesis_velocity_law
from aeroservo.verify.report import controller_summary, design_sections, verification_report
from aeroservo.verify.runs import (
    DAMPING_TOLERANCE,
    HISTORY_SIGNALS,
    GustCase,
    RunCheck,
    RunResult,
    VerificationResult,
    verify_controller,
)

__all__ = [
    "DAMPING_TOLERANCE",
    "HISTORY_SIGNALS",
    "GustCase",
    "RunCheck",
    "RunResult",
    "VerificationResult",
    "controller_summary",
    "design_sections",
    "thesis_velocity_law",
    "verification_report",
    "verify_controller",
]
