"""Verification of a controller in the nonlinear march against its linear closed loop,
and the clearance report built from it (docs/verification.md)."""

from aeroservo.verify.checks import DAMPING_TOLERANCE
from aeroservo.verify.envelope import (
    EnvelopeCertificate,
    EnvelopeRequirements,
    certify_envelope,
    envelope_defaults,
)
from aeroservo.verify.fit import (
    FreeFit,
    ModalFit,
    fit_predicted_modes,
    free_fit,
    modal_residues,
    pair_modes,
)
from aeroservo.verify.laws import thesis_velocity_law
from aeroservo.verify.locus import (
    DEFAULT_SCALES,
    designed_loop_locus,
    designed_loop_root_loci,
    scaled_controller,
)
from aeroservo.verify.point import trim_at_speed
from aeroservo.verify.report import (
    controller_summary,
    design_sections,
    envelope_report,
    envelope_sections,
    gust_rms_tables,
    verification_report,
)
from aeroservo.verify.results import (
    GUST_SIGNALS,
    HISTORY_SIGNALS,
    GustCase,
    RunCheck,
    RunResult,
    VerificationResult,
)
from aeroservo.verify.runs import VerifySettings, verify_controller
from aeroservo.verify.stats import rms
from aeroservo.verify.task import VerifyTask, run_verify_task

__all__ = [
    "DAMPING_TOLERANCE",
    "DEFAULT_SCALES",
    "EnvelopeCertificate",
    "EnvelopeRequirements",
    "GUST_SIGNALS",
    "HISTORY_SIGNALS",
    "FreeFit",
    "GustCase",
    "ModalFit",
    "RunCheck",
    "RunResult",
    "VerificationResult",
    "VerifySettings",
    "VerifyTask",
    "certify_envelope",
    "controller_summary",
    "design_sections",
    "designed_loop_locus",
    "designed_loop_root_loci",
    "envelope_defaults",
    "envelope_report",
    "envelope_sections",
    "fit_predicted_modes",
    "free_fit",
    "gust_rms_tables",
    "modal_residues",
    "pair_modes",
    "rms",
    "run_verify_task",
    "scaled_controller",
    "thesis_velocity_law",
    "trim_at_speed",
    "verification_report",
    "verify_controller",
]
