"""Workflows: one layer above the analyses, chaining them for a user task.

:func:`design_controller` composes the design's stages (:mod:`aeroservo.workflows.stages`,
each a function with a named result), after the wing's own estimates and the feasibility
checks (:mod:`aeroservo.workflows.envelope`), keeping each stage's results in a work folder
when asked (:mod:`aeroservo.workflows.store`).
"""

from aeroservo.workflows.design import DesignResult, design_controller
from aeroservo.workflows.envelope import WingEstimate, check_feasible, speed_limit, wing_estimate
from aeroservo.workflows.stages import (
    Certification,
    ClosedLoopFlutter,
    DesignPlants,
    DesignSpeeds,
    LawSynthesis,
    OpenLoopFlutter,
    PlantOptions,
    PlantReductions,
    certify_law,
    closed_loop_flutter,
    design_plants,
    design_speeds,
    open_loop_flutter,
    plant_options,
    reduce_design_plants,
    requirement_rows,
    synthesize_law,
)
from aeroservo.workflows.store import DesignStore

__all__ = [
    "Certification",
    "ClosedLoopFlutter",
    "DesignPlants",
    "DesignResult",
    "DesignSpeeds",
    "DesignStore",
    "LawSynthesis",
    "OpenLoopFlutter",
    "PlantOptions",
    "PlantReductions",
    "WingEstimate",
    "certify_law",
    "check_feasible",
    "closed_loop_flutter",
    "design_controller",
    "design_plants",
    "design_speeds",
    "open_loop_flutter",
    "plant_options",
    "reduce_design_plants",
    "requirement_rows",
    "speed_limit",
    "synthesize_law",
    "wing_estimate",
]
