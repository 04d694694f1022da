r"""Root loci of the wing's velocity feedback (thesis eq. 5.1) and the aeroelastic branch filters.

The law ``beta = k (G1 vdot + G2 phidot)`` feeds the bending velocity and twist rate at
0.95 L back to the aileron. :func:`velocity_feedback_plant` cuts that channel out of a wing
model (with an optional first-order actuator lag), :func:`velocity_feedback_locus` closes it
along the scale ``k`` with the generic :func:`aeroservo.lti.rootlocus.gain_root_locus`, and
:func:`aeroelastic_selector` / :func:`structural_mode_mask` pick the structural branches
among the wake and reduced-model roots.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from aeroservo import signals
from aeroservo.controllers.actuators import Actuator
from aeroservo.errors import CaseError
from aeroservo.lti.rootlocus import RootLocus, gain_root_locus
from aeroservo.lti.tracking import damping_ratio

__all__ = [
    "VELOCITY_SENSOR_OUTPUTS",
    "aeroelastic_selector",
    "circulation_scale_m2_s",
    "structural_mode_mask",
    "velocity_feedback_locus",
    "velocity_feedback_plant",
]

#: Outputs the thesis's law (eq. 5.1) feeds back: bending velocity and twist rate at 0.95 L
#: (:mod:`aeroservo.signals`).
VELOCITY_SENSOR_OUTPUTS = signals.VELOCITY_SENSORS


def velocity_feedback_plant(
    sys: ct.StateSpace, actuator_time_constant_s: float = 0.0
) -> ct.StateSpace:
    """The aileron-to-sensor-rates channel of a wing model, for the law of thesis eq. 5.1.

    Parameters
    ----------
    sys : control.StateSpace
        A model with an aileron input (``aileron_deflection_rad``, or ``aileron_command_rad``
        when it already holds the actuator [rad]) and the outputs
        :data:`VELOCITY_SENSOR_OUTPUTS` ([m/s], [rad/s]; optionally prefixed ``sensor_``).
    actuator_time_constant_s : float
        First-order actuator lag between the command and the aileron [s]; 0: ideal (the
        command is the deflection). A discrete model gets the exact zero-order-hold lag
        ``beta_{k+1} = a beta_k + (1 - a) u_k``, ``a = exp(-dt/tau)``, as one more state
        ``actuator_deflection_rad`` (a command computed at step k acts from step k on, so as
        tau -> 0 it becomes a one-sample delay, as in a sampled controller; the march
        integrates the lag implicitly and has no such delay); a continuous model gets
        ``beta' = (u - beta)/tau``.

    Returns
    -------
    control.StateSpace
        One input (``aileron_command_rad`` [rad]), two outputs (bending velocity [m/s], twist rate
        [rad/s]).
    """
    tau = float(actuator_time_constant_s)
    if not (math.isfinite(tau) and tau >= 0.0):
        raise CaseError(f"actuator_time_constant_s = {actuator_time_constant_s!r}: must be >= 0")
    if not isinstance(sys, ct.StateSpace):
        raise CaseError(f"sys is a {type(sys).__name__}; a control.StateSpace is required")
    inputs, outputs = list(sys.input_labels), list(sys.output_labels)
    # the deflection of a wing model, or the command of a plant that already holds an actuator
    choices = (signals.AILERON_DEFLECTION, signals.AILERON_COMMAND)
    aileron = next((name for name in choices if name in inputs), None)
    if aileron is None:
        raise CaseError(f"model inputs {inputs} hold no aileron input; need one of {list(choices)}")
    missing = [name for name in VELOCITY_SENSOR_OUTPUTS if name not in outputs]
    if missing:
        raise CaseError(
            f"model outputs {outputs} lack {missing} (the law feeds back "
            f"{list(VELOCITY_SENSOR_OUTPUTS)} at 0.95 L)"
        )
    i = inputs.index(aileron)
    rows = [outputs.index(o) for o in VELOCITY_SENSOR_OUTPUTS]
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    A, B, C, D = A, B[:, [i]], C[rows], D[np.ix_(rows, [i])]
    states = list(sys.state_labels)
    if tau > 0.0:
        # the actuator's own linear model (controllers.Actuator; the zero-order hold here)
        n = A.shape[0]
        discrete = bool(sys.dt) and sys.dt is not True
        actuator = Actuator(time_constant_s=tau)
        lag = (
            actuator.linear_model(float(sys.dt), hold="zoh")
            if discrete
            else actuator.continuous_model()
        )
        Aa, Ba, Ca, Da = (np.asarray(M, dtype=float) for M in (lag.A, lag.B, lag.C, lag.D))
        A = np.block([[A, B @ Ca], [np.zeros((Aa.shape[0], n)), Aa]])
        B = np.vstack([B @ Da, Ba])
        C = np.hstack([C, D @ Ca])
        D = D @ Da
        states.extend(lag.state_labels)
    return ct.ss(
        A,
        B,
        C,
        D,
        sys.dt,
        inputs=[signals.AILERON_COMMAND],
        outputs=list(VELOCITY_SENSOR_OUTPUTS),
        states=states,
        name=f"{sys.name}_rates",
    )


def aeroelastic_selector(max_frequency_rad_s: float, dt_s: float | None, max_damping: float = 0.6):
    """A ``select`` mask for :func:`gain_root_locus`: the structural (aeroelastic) region.

    Keeps complex roots in the upper half-plane with ``|s| <= max_frequency_rad_s`` and
    damping ratio ``<= max_damping``, and real roots with ``|s| <= max_frequency_rad_s / 10``
    (an overdamped bending root); wake and reduced-model roots lie outside.

    Parameters
    ----------
    max_frequency_rad_s : float
        Upper frequency of the region [rad/s] (e.g. 1.2 x the highest in-vacuo frequency).
    dt_s : float or None
        Sample time of discrete eigenvalues [s]; None for continuous ones.
    max_damping : float
        Largest damping ratio of a kept complex root [-].
    """

    def select(eigenvalues: np.ndarray) -> np.ndarray:
        z = np.asarray(eigenvalues, dtype=complex)
        if dt_s is None:
            s = z
        else:
            with np.errstate(divide="ignore"):
                s = np.log(z) / dt_s
        mag = np.abs(s)
        zeta = damping_ratio(s)
        tol = 1e-9 * np.maximum(mag, 1.0)
        complex_root = (s.imag > tol) & (mag <= max_frequency_rad_s) & (zeta <= max_damping)
        real_root = (np.abs(z.imag) <= 1e-12) & (mag <= max_frequency_rad_s / 10.0)
        if dt_s is not None:
            real_root &= z.real > 0
        return complex_root | real_root

    return select


def circulation_scale_m2_s(case, speed_m_s: float) -> float:
    """Circulation of unit incidence, ``pi V c`` with the root chord ``c`` [m^2/s].

    The ``circulation_scale`` of :func:`structural_mode_mask`: circulation states divided by
    it are comparable with the generalised coordinates.

    Parameters
    ----------
    case : WingCase
        Reads ``geometry.root_chord_m``.
    speed_m_s : float
        Freestream speed [m/s].

    Returns
    -------
    float
        ``pi * speed_m_s * root_chord_m`` [m^2/s].

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> case = load_case("luton1991")
    >>> round(circulation_scale_m2_s(case, 100.0) / case.geometry.root_chord_m, 6)
    314.159265
    """
    return math.pi * speed_m_s * case.geometry.root_chord_m


def structural_mode_mask(
    eigenvalues,
    eigenvectors,
    state_labels,
    n_modes: int,
    circulation_scale: float,
    min_share: float | None = None,
) -> np.ndarray:
    """The ``n_modes`` eigenvalues of a wing model with the largest structural share.

    Parameters
    ----------
    eigenvalues : array_like, shape (n,), complex
    eigenvectors : array_like, shape (n_states, n), complex
    state_labels : sequence of str, length n_states
        ``q_*`` states are the generalised coordinates [m, rad]; ``wake_*`` and ``bound_*``
        are circulations [m^2/s] (the names of :mod:`aeroservo.linear.linearize`).
    n_modes : int
        Number of modes (a conjugate pair counts once), usually the number of coordinates.
    circulation_scale : float
        Circulation per unit incidence, ``pi V c`` [m^2/s]: circulations divided by it are
        comparable with the coordinates.
    min_share : float, optional
        Also choose every eigenvalue whose structural share is at least this: a closed loop
        adds poles of large structural share (the controller's and actuator's, slow and
        real), which can push a structural mode out of the ``n_modes`` largest shares.

    Returns
    -------
    ndarray, shape (n,), bool
        True for the chosen eigenvalues, upper half-plane (or real) members only.

    Notes
    -----
    Share = ``|v_q|^2 / (|v_q|^2 + |v_circ / (pi V c)|^2)``. On the thesis wing the n_q
    structural (aeroelastic) modes have shares 6e-3..0.9, the next (aerodynamic lag) modes
    below 1.5e-3.
    """
    values = np.asarray(eigenvalues, dtype=complex)
    vectors = np.asarray(eigenvectors, dtype=complex)
    labels = list(state_labels)
    if vectors.shape != (len(labels), values.size):
        raise CaseError(
            f"eigenvectors have shape {vectors.shape}; ({len(labels)}, {values.size}) is required"
        )
    q = np.array([lab.startswith("q_") for lab in labels])
    circ = np.array([lab.startswith(("wake_", "bound_")) for lab in labels])
    if not q.any():
        raise CaseError("state_labels hold no q_* state; a wing model from linearize is required")
    sq = np.sum(np.abs(vectors[q]) ** 2, axis=0)
    sc = np.sum(np.abs(vectors[circ] / circulation_scale) ** 2, axis=0)
    share = sq / np.maximum(sq + sc, 1e-300)
    # a mode moves the generalised coordinates themselves: a vector that lives only in the
    # march's history copies (``q_hist*``: a pure delay, z = 0, as Goland's 5700-state loops
    # have by the thousand) has a share of 1 without being one
    own = np.array([lab.startswith("q_") and not lab.startswith("q_hist") for lab in labels])
    moves = np.sum(np.abs(vectors[own]) ** 2, axis=0) > 1e-24 * np.maximum(sq, 1e-300)
    upper = (values.imag >= -1e-12 * np.maximum(np.abs(values), 1.0)) & moves
    candidates = np.flatnonzero(upper)
    chosen = candidates[np.argsort(-share[candidates], kind="stable")[:n_modes]]
    mask = np.zeros(values.size, dtype=bool)
    mask[chosen] = True
    if min_share is not None:
        mask[candidates[share[candidates] >= min_share]] = True
    return mask


def velocity_feedback_locus(
    sys: ct.StateSpace,
    g1_rad_per_m_s: float,
    g2_s: float,
    scales,
    *,
    select=None,
    min_overlap: float = 0.5,
) -> RootLocus:
    """Root locus of ``beta = k (G1 vdot + G2 phidot)`` (thesis eq. 5.1) over the scale ``k``.

    Parameters
    ----------
    sys : control.StateSpace
        Wing model (see :func:`velocity_feedback_plant` for the signals it needs).
    g1_rad_per_m_s : float
        Gain on the bending velocity at 0.95 L [rad/(m/s)] (SI convention).
    g2_s : float
        Gain on the twist rate at 0.95 L [s].
    scales : array_like, shape (n_scales,)
        Values of ``k`` [-], strictly increasing.
    select, min_overlap
        As :func:`gain_root_locus`.

    Returns
    -------
    RootLocus
        With ``gain_direction = [[G1, G2]]`` on the two-output plant.

    Examples
    --------
    >>> import math, aeroservo as asv
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> model = asv.linearize(case, speed_m_s=100.0, alpha_rad=math.radians(1.2))  # doctest: +SKIP
    >>> law = asv.VelocityFeedback.from_convention(
    ...     -5.0, 50.0, "thesis", speed_m_s=100.0, panel_chord_m=asv.case_panel_chord_m(case))
    >>> locus = asv.velocity_feedback_locus(
    ...     model.system, law.g1_rad_per_m_s, law.g2_s, [0.0, 0.5, 1.0])  # doctest: +SKIP
    >>> locus.stable.tolist()  # doctest: +SKIP
    [False, True, True]
    """
    for name, value in (("g1_rad_per_m_s", g1_rad_per_m_s), ("g2_s", g2_s)):
        if not math.isfinite(value):
            raise CaseError(f"{name} = {value!r}: must be a finite number")
    plant = velocity_feedback_plant(sys)
    return gain_root_locus(
        plant, [[g1_rad_per_m_s, g2_s]], scales, select=select, min_overlap=min_overlap
    )
