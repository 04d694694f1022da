"""Generic LTI tools: nothing of the wing.

Eigenvalue helpers and branch tracking (:mod:`~aeroservo.lti.tracking`), balanced and modal
reduction (:mod:`~aeroservo.lti.reduction`), ERA/OKID identification and modal parameters
(:mod:`~aeroservo.lti.identification`), gain root loci of static output feedback
(:mod:`~aeroservo.lti.rootlocus`) and state-space save/load
(:mod:`~aeroservo.lti.statespace_io`). These modules import only :mod:`aeroservo.errors`
and :mod:`aeroservo.signals` of the package (docs/architecture.md).
"""

from aeroservo.lti.identification import (
    IdentificationResult,
    Mode,
    choose_order,
    era,
    free_response_modes,
    markov_from_io,
    markov_parameters,
    modal_parameters,
    okid_era,
)
from aeroservo.lti.reduction import (
    ReductionResult,
    balanced_truncation,
    hankel_singular_values,
    modal_truncation,
)
from aeroservo.lti.rootlocus import (
    RootLocus,
    StabilityChange,
    closed_loop_matrix,
    gain_root_locus,
    siso_root_locus,
)
from aeroservo.lti.statespace_io import LoadedStateSpace, load_statespace, save_statespace
from aeroservo.lti.tracking import (
    BisectionResult,
    EigenBranches,
    bisect_speed,
    crossing,
    damping_ratio,
    discrete_to_continuous,
    growth_rate_indicator,
    natural_frequency_rad_s,
    track_eigenvalues,
)

__all__ = [
    "BisectionResult",
    "EigenBranches",
    "IdentificationResult",
    "LoadedStateSpace",
    "Mode",
    "ReductionResult",
    "RootLocus",
    "StabilityChange",
    "balanced_truncation",
    "bisect_speed",
    "choose_order",
    "closed_loop_matrix",
    "crossing",
    "damping_ratio",
    "discrete_to_continuous",
    "era",
    "free_response_modes",
    "gain_root_locus",
    "growth_rate_indicator",
    "hankel_singular_values",
    "load_statespace",
    "markov_from_io",
    "markov_parameters",
    "modal_parameters",
    "modal_truncation",
    "natural_frequency_rad_s",
    "okid_era",
    "save_statespace",
    "siso_root_locus",
    "track_eigenvalues",
]
