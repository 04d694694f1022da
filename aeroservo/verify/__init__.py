"""Verification of a controller in the nonlinear march against its linear closed loop,
and the clearance report built from it (docs/verification.md)."""

from aeroservo.verify.fit import ModalFit, fit_predicted_modes, modal_residues
from aeroservo.verify.laws import thesis_velocity_law
from aeroservo.verify.locus import (
    DEFAULT_SCALES,
    designed_loop_locus,
    designed_loop_root_loci,
    scaled_controller,
)
from aeroservo.verify.report import (
    controller_summary,
    design_sections,
    gust_rms_tables,
    verification_report,
)
from aeroservo.verify.runs import (
    DAMPING_TOLERANCE,
    GUST_SIGNALS,
    HISTORY_SIGNALS,
    GustCase,
    RunCheck,
    RunResult,
    VerificationResult,
    VerifyTask,
    run_verify_task,
    trim_at_speed,
    trim_guess_rad,
    verify_controller,
)
from aeroservo.verify.stats import rms

__all__ = [
    "DAMPING_TOLERANCE",
    "DEFAULT_SCALES",
    "GUST_SIGNALS",
    "HISTORY_SIGNALS",
    "GustCase",
    "ModalFit",
    "RunCheck",
    "RunResult",
    "VerificationResult",
    "VerifyTask",
    "controller_summary",
    "design_sections",
    "designed_loop_locus",
    "designed_loop_root_loci",
    "fit_predicted_modes",
    "gust_rms_tables",
    "modal_residues",
    "rms",
    "run_verify_task",
    "scaled_controller",
    "thesis_velocity_law",
    "trim_at_speed",
    "trim_guess_rad",
    "verification_report",
    "verify_controller",
]
