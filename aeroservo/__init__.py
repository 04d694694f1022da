"""aeroservo: aeroservoelastic toolkit of a flexible wing (SI units).

A flat, curated namespace in the manner of python-control's ``import control as ct``::

    import aeroservo as asv

    case = asv.load_case("luton1991", ["discretisation.n_span=8"])
    model = asv.linearize(case, speed_m_s=100.0, alpha_rad=0.02)
    sweep = asv.flutter_sweep(case, [80.0, 120.0, 160.0], alpha_rad=0.02)

Every name is defined in a layer package (``config``, ``structure``, ``aero``, ``coupled``,
``controllers``, ``lti``, ``linear``, ``aeroelastic``, ``figures``; docs/architecture.md) and
re-exported here. The names are resolved lazily (PEP 562 module ``__getattr__``): ``import
aeroservo`` imports no numerics, so the command line starts fast; the first use of a name
imports its layer (numba, scipy, python-control; a few seconds).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    # case files
    "WingCase": "aeroservo.config.schema",
    "case_to_toml": "aeroservo.config.loader",
    "load_case": "aeroservo.config.loader",
    # structure and aerodynamics
    "ModalModel": "aeroservo.structure.modal",
    "build_modal_model": "aeroservo.structure.modal",
    "AeroOptions": "aeroservo.aero.uvlm",
    "Planform": "aeroservo.aero.lattice",
    "case_panel_chord_m": "aeroservo.aero.lattice",
    "UVLM": "aeroservo.aero.uvlm",
    # coupled system: statics and the nonlinear time march
    "AeroelasticSystem": "aeroservo.coupled.system",
    "StaticSolution": "aeroservo.coupled.static",
    "solve_static": "aeroservo.coupled.static",
    "trim_alpha": "aeroservo.coupled.trim",
    "trim_guess_rad": "aeroservo.coupled.trim",
    "divergence_speed_m_s": "aeroservo.coupled.trim",
    "Disturbance": "aeroservo.coupled.march",
    "MarchResult": "aeroservo.coupled.march",
    "MarchSettings": "aeroservo.coupled.march",
    "simulate": "aeroservo.coupled.march",
    # control laws
    "Actuator": "aeroservo.controllers.actuators",
    "Controller": "aeroservo.controllers.base",
    "SensorNoise": "aeroservo.controllers.base",
    "SpeedBands": "aeroservo.controllers.bands",
    "StateSpaceController": "aeroservo.controllers.laws",
    "StaticOutputFeedback": "aeroservo.controllers.laws",
    "VelocityFeedback": "aeroservo.controllers.laws",
    "close_loop": "aeroservo.controllers.loop",
    "load_controller": "aeroservo.controllers.files",
    "save_controller": "aeroservo.controllers.files",
    # generic LTI tools
    "EigenBranches": "aeroservo.lti.tracking",
    "damping_ratio": "aeroservo.lti.tracking",
    "track_eigenvalues": "aeroservo.lti.tracking",
    "ReductionResult": "aeroservo.lti.reduction",
    "balanced_truncation": "aeroservo.lti.reduction",
    "hankel_singular_values": "aeroservo.lti.reduction",
    "modal_truncation": "aeroservo.lti.reduction",
    "era": "aeroservo.lti.identification",
    "okid_era": "aeroservo.lti.identification",
    "RootLocus": "aeroservo.lti.rootlocus",
    "closed_loop_matrix": "aeroservo.lti.rootlocus",
    "gain_root_locus": "aeroservo.lti.rootlocus",
    "load_statespace": "aeroservo.lti.statespace_io",
    "save_statespace": "aeroservo.lti.statespace_io",
    # the wing's linear models
    "LinearModel": "aeroservo.linear.linearize",
    "linearize": "aeroservo.linear.linearize",
    "SimIdResult": "aeroservo.linear.simid",
    "SimIdSettings": "aeroservo.linear.simid",
    "identify_from_simulator": "aeroservo.linear.simid",
    # aeroelastic analyses
    "FlutterResult": "aeroservo.aeroelastic.flutter",
    "flutter_sweep": "aeroservo.aeroelastic.flutter",
    "PKResult": "aeroservo.aeroelastic.pk",
    "pk_sweep": "aeroservo.aeroelastic.pk",
    "wing_pk": "aeroservo.aeroelastic.pk",
    "FlutterSensitivity": "aeroservo.aeroelastic.sensitivity",
    "flutter_sensitivity": "aeroservo.aeroelastic.sensitivity",
    "velocity_feedback_locus": "aeroservo.aeroelastic.velocity_locus",
    "velocity_feedback_plant": "aeroservo.aeroelastic.velocity_locus",
    "WingGainLocus": "aeroservo.aeroelastic.wing_loci",
    "WingSpeedLocus": "aeroservo.aeroelastic.wing_loci",
    "wing_gain_locus": "aeroservo.aeroelastic.wing_loci",
    "wing_speed_locus": "aeroservo.aeroelastic.wing_loci",
    # runs of the simulator and their summaries
    "run_march": "aeroservo.coupled.runs",
    "CaseRun": "aeroservo.coupled.runs",
    "march_summary": "aeroservo.results.summary",
    "MarchSummary": "aeroservo.results.summary",
    # control design, verification, reports, sweeps
    "DesignSpec": "aeroservo.design.spec",
    "load_spec": "aeroservo.design.spec",
    "parse_spec": "aeroservo.design.spec",
    "DesignResult": "aeroservo.workflows.design",
    "design_controller": "aeroservo.workflows.design",
    "WingEstimate": "aeroservo.workflows.envelope",
    "wing_estimate": "aeroservo.workflows.envelope",
    "modal_authority": "aeroservo.design.authority",
    "design_verdict": "aeroservo.design.authority",
    "certify": "aeroservo.design.certificate",
    "Certificate": "aeroservo.design.certificate",
    "free_fit": "aeroservo.verify.fit",
    "EnvelopeCertificate": "aeroservo.verify.envelope",
    "certify_envelope": "aeroservo.verify.envelope",
    "GustLadder": "aeroservo.verify.ladder",
    "gust_ladder": "aeroservo.verify.ladder",
    "GustLoads": "aeroservo.verify.gust_loads",
    "gust_loads": "aeroservo.verify.gust_loads",
    "SpeedRampResult": "aeroservo.verify.ramp",
    "fly_speed_ramp": "aeroservo.verify.ramp",
    "SurfaceAuthority": "aeroservo.design.authority",
    "surface_authority": "aeroservo.design.authority",
    "MonteCarloClearance": "aeroservo.verify.monte_carlo",
    "monte_carlo_clearance": "aeroservo.verify.monte_carlo",
    "UncertaintyDeclaration": "aeroservo.verify.uncertainty",
    "load_uncertainty": "aeroservo.verify.uncertainty",
    "DemoResult": "aeroservo.demo",
    "run_demo": "aeroservo.demo",
    "compile_kernels": "aeroservo.kernels",
    "VerificationResult": "aeroservo.verify.runs",
    "ClearanceResult": "aeroservo.verify.clearance",
    "clear_controller": "aeroservo.verify.clearance",
    "verify_controller": "aeroservo.verify.runs",
    "VerifySettings": "aeroservo.verify.runs",
    "Report": "aeroservo.report.model",
    "write_report": "aeroservo.report.writer",
    "ExecutorOptions": "aeroservo.sweeps.executor",
    "SweepResult": "aeroservo.sweeps.sweep",
    "run_sweep": "aeroservo.sweeps.sweep",
    "flutter_convergence": "aeroservo.aeroelastic.convergence",
    # figures
    "plot_flutter": "aeroservo.figures.flutter",
    "plot_root_locus": "aeroservo.figures.rootlocus",
    "plot_wing_gain_locus": "aeroservo.figures.rootlocus",
    "plot_wing_speed_locus": "aeroservo.figures.rootlocus",
    # errors
    "AeroservoError": "aeroservo.errors",
    "ArgumentError": "aeroservo.errors",
    "ModelRangeError": "aeroservo.errors",
    "CaseError": "aeroservo.errors",
    "DivergenceError": "aeroservo.errors",
    "SolverError": "aeroservo.errors",
    "ResultsFileError": "aeroservo.results.errors",
}

#: Public submodules reached as attributes (``asv.signals.AILERON_COMMAND``).
_MODULES = ("signals",)

#: Kept literal for static analysers; tests/test_architecture.py checks it matches the table.
__all__ = [
    "Actuator",
    "AeroOptions",
    "AeroelasticSystem",
    "AeroservoError",
    "ArgumentError",
    "CaseError",
    "CaseRun",
    "Certificate",
    "ClearanceResult",
    "Controller",
    "DemoResult",
    "DesignResult",
    "DesignSpec",
    "Disturbance",
    "DivergenceError",
    "EigenBranches",
    "EnvelopeCertificate",
    "ExecutorOptions",
    "FlutterResult",
    "FlutterSensitivity",
    "GustLadder",
    "GustLoads",
    "LinearModel",
    "MarchResult",
    "MarchSettings",
    "MarchSummary",
    "ModalModel",
    "ModelRangeError",
    "MonteCarloClearance",
    "PKResult",
    "Planform",
    "ReductionResult",
    "Report",
    "ResultsFileError",
    "RootLocus",
    "SensorNoise",
    "SimIdResult",
    "SimIdSettings",
    "SolverError",
    "SpeedBands",
    "SpeedRampResult",
    "StateSpaceController",
    "StaticOutputFeedback",
    "StaticSolution",
    "SurfaceAuthority",
    "SweepResult",
    "UVLM",
    "UncertaintyDeclaration",
    "VelocityFeedback",
    "VerificationResult",
    "VerifySettings",
    "WingCase",
    "WingEstimate",
    "WingGainLocus",
    "WingSpeedLocus",
    "__version__",
    "balanced_truncation",
    "build_modal_model",
    "case_panel_chord_m",
    "case_to_toml",
    "certify",
    "certify_envelope",
    "clear_controller",
    "close_loop",
    "closed_loop_matrix",
    "compile_kernels",
    "damping_ratio",
    "design_controller",
    "design_verdict",
    "divergence_speed_m_s",
    "era",
    "flutter_convergence",
    "flutter_sensitivity",
    "flutter_sweep",
    "fly_speed_ramp",
    "free_fit",
    "gain_root_locus",
    "gust_ladder",
    "gust_loads",
    "hankel_singular_values",
    "identify_from_simulator",
    "linearize",
    "load_case",
    "load_controller",
    "load_spec",
    "load_statespace",
    "load_uncertainty",
    "march_summary",
    "modal_authority",
    "modal_truncation",
    "monte_carlo_clearance",
    "okid_era",
    "parse_spec",
    "pk_sweep",
    "plot_flutter",
    "plot_root_locus",
    "plot_wing_gain_locus",
    "plot_wing_speed_locus",
    "run_demo",
    "run_march",
    "run_sweep",
    "save_controller",
    "save_statespace",
    "signals",
    "simulate",
    "solve_static",
    "surface_authority",
    "track_eigenvalues",
    "trim_alpha",
    "trim_guess_rad",
    "velocity_feedback_locus",
    "velocity_feedback_plant",
    "verify_controller",
    "wing_estimate",
    "wing_gain_locus",
    "wing_pk",
    "wing_speed_locus",
    "write_report",
]


def __getattr__(name: str):
    if name == "__version__":  # one home: aeroservo.version (the distribution's metadata)
        value = importlib.import_module(f"{__name__}.version").__version__
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later look-ups bypass __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # static analysers and IDEs see the eager imports (each name from its layer)
    from aeroservo import signals
    from aeroservo.aero import UVLM, AeroOptions, Planform, case_panel_chord_m
    from aeroservo.aeroelastic import (
        FlutterResult,
        FlutterSensitivity,
        PKResult,
        WingGainLocus,
        WingSpeedLocus,
        flutter_convergence,
        flutter_sensitivity,
        flutter_sweep,
        pk_sweep,
        velocity_feedback_locus,
        velocity_feedback_plant,
        wing_gain_locus,
        wing_pk,
        wing_speed_locus,
    )
    from aeroservo.config import WingCase, case_to_toml, load_case
    from aeroservo.controllers import (
        Actuator,
        Controller,
        SensorNoise,
        SpeedBands,
        StateSpaceController,
        StaticOutputFeedback,
        VelocityFeedback,
        close_loop,
        load_controller,
        save_controller,
    )
    from aeroservo.coupled import (
        AeroelasticSystem,
        CaseRun,
        Disturbance,
        MarchResult,
        MarchSettings,
        StaticSolution,
        run_march,
        simulate,
        solve_static,
        trim_alpha,
    )
    from aeroservo.coupled.trim import divergence_speed_m_s, trim_guess_rad
    from aeroservo.demo import DemoResult, run_demo
    from aeroservo.design import DesignSpec, load_spec
    from aeroservo.design.authority import (
        SurfaceAuthority,
        design_verdict,
        modal_authority,
        surface_authority,
    )
    from aeroservo.design.certificate import Certificate, certify
    from aeroservo.design.spec import parse_spec
    from aeroservo.errors import (
        AeroservoError,
        ArgumentError,
        CaseError,
        DivergenceError,
        ModelRangeError,
        SolverError,
    )
    from aeroservo.figures import (
        plot_flutter,
        plot_root_locus,
        plot_wing_gain_locus,
        plot_wing_speed_locus,
    )
    from aeroservo.kernels import compile_kernels
    from aeroservo.linear import (
        LinearModel,
        SimIdResult,
        SimIdSettings,
        identify_from_simulator,
        linearize,
    )
    from aeroservo.lti import (
        EigenBranches,
        ReductionResult,
        RootLocus,
        balanced_truncation,
        closed_loop_matrix,
        damping_ratio,
        era,
        gain_root_locus,
        hankel_singular_values,
        load_statespace,
        modal_truncation,
        okid_era,
        save_statespace,
        track_eigenvalues,
    )
    from aeroservo.report import Report, write_report
    from aeroservo.results import MarchSummary, ResultsFileError, march_summary
    from aeroservo.structure import ModalModel, build_modal_model
    from aeroservo.sweeps import ExecutorOptions, SweepResult, run_sweep
    from aeroservo.verify import VerificationResult, VerifySettings, verify_controller
    from aeroservo.verify.clearance import ClearanceResult, clear_controller
    from aeroservo.verify.envelope import EnvelopeCertificate, certify_envelope
    from aeroservo.verify.fit import free_fit
    from aeroservo.verify.gust_loads import GustLoads, gust_loads
    from aeroservo.verify.ladder import GustLadder, gust_ladder
    from aeroservo.verify.monte_carlo import MonteCarloClearance, monte_carlo_clearance
    from aeroservo.verify.ramp import SpeedRampResult, fly_speed_ramp
    from aeroservo.verify.uncertainty import UncertaintyDeclaration, load_uncertainty
    from aeroservo.version import __version__
    from aeroservo.workflows import DesignResult, design_controller
    from aeroservo.workflows.envelope import WingEstimate, wing_estimate
