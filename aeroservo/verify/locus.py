r"""Root locus of the designed loop: full-order closed-loop eigenvalues as the gain is scaled.

At one speed the controller's output is scaled by ``k`` (``u = k K(y)``: a static gain
``k K``, a compensator ``(A_c, B_c, k C_c, k D_c)`` after its discretisation at the march's
step), the loop is closed exactly as the march closes it
(:func:`aeroservo.controllers.close_loop`: sensor delays, actuator model, algebraic loop)
on the full-order linear model, and its aeroelastic eigenvalues (the ``n_q`` of largest
structural share, :func:`aeroservo.aeroelastic.velocity_locus.structural_mode_mask`) are
taken from a dense eigen-decomposition at the first scale (``k = 0``: the open loop with
the actuator in it, the open-loop poles); ``k = 1`` is the design. At each further scale the
branches are continued by their mode shapes (the assignment that maximises the modal
assurance criterion with the previous scale's eigenvectors; on loops of at least
:data:`CONTINUE_MIN_STATES` states each branch is first followed by Newton on the
copies-eliminated characteristic matrix, kept when its mode shape holds), so each column of
:attr:`aeroservo.report.RootLocusData.eigenvalues` is one branch even where a branch's
structural share changes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from aeroservo.errors import CaseError

__all__ = [
    "DEFAULT_SCALES",
    "check_scales",
    "designed_loop_locus",
    "designed_loop_root_loci",
    "scaled_controller",
]

#: Gain scales of the report's root locus: 0 (open loop) to 1.5 times the design in steps
#: of 0.25 (each scale is one dense eigen-decomposition of the full-order loop, a few
#: seconds at 1100 states; pass a finer grid where the branches bend sharply).
DEFAULT_SCALES = tuple(np.round(np.linspace(0.0, 1.5, 7), 12))


def check_scales(scales) -> np.ndarray:
    """Gain scales as a strictly increasing array of finite values >= 0, containing 1.

    Examples
    --------
    >>> check_scales([0.0, 0.5, 1.0]).tolist()
    [0.0, 0.5, 1.0]
    >>> check_scales([0.0, 0.5])
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: root_locus_scales = [0.0, 0.5]: must contain 1 (the design)
    """
    k = np.atleast_1d(np.asarray(scales, dtype=float)).ravel()
    if k.size < 2 or not np.all(np.isfinite(k)) or np.any(k < 0) or np.any(np.diff(k) <= 0):
        raise CaseError(
            f"root_locus_scales = {k.tolist()}: need >= 2 finite scales >= 0, increasing"
        )
    if not np.any(np.isclose(k, 1.0, rtol=0, atol=1e-12)):
        raise CaseError(f"root_locus_scales = {k.tolist()}: must contain 1 (the design)")
    return k


def scaled_controller(controller, scale: float, *, speed_m_s: float, dt_s: float):
    """The controller with its output scaled by ``scale``, bound to one speed and step.

    Returns a ``StaticOutputFeedback`` (no states) or a discrete ``StateSpaceController``
    with sample time ``dt_s`` (the controller's discretisation at the march's step, its
    ``C`` and ``D`` scaled).

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify import thesis_velocity_law
    >>> law = thesis_velocity_law(load_case("luton1991"), -5.0, 50.0, [100.0, 125.0])
    >>> half = scaled_controller(law, 0.5, speed_m_s=100.0, dt_s=0.005)
    >>> half.realisation()[3].tolist()  # D: half the SI gains at 100 m/s
    [[-0.025, 0.0625]]
    """
    from aeroservo.controllers import StateSpaceController, StaticOutputFeedback

    bound = controller.for_march(speed_m_s=speed_m_s, dt_s=dt_s)
    Ac, Bc, Cc, Dc = (np.asarray(M, dtype=float) for M in bound.realisation())
    outputs = getattr(bound, "outputs", None)  # a law on several surfaces keeps its commands
    if Ac.shape[0] == 0 and outputs is None:
        return StaticOutputFeedback(bound.sensors, scale * Dc)
    return StateSpaceController(
        Ac, Bc, scale * Cc, scale * Dc, bound.sensors, dt_s=dt_s, outputs=outputs
    )


def _structural_rows(state_labels) -> np.ndarray:
    return np.array([lab.startswith(("q_", "qdot_")) for lab in state_labels])


def _shapes(vectors: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Unit structural parts (``q``, ``qdot`` rows) of eigenvectors."""
    part = vectors[rows]
    return part / np.maximum(np.linalg.norm(part, axis=0), 1e-300)


def _continue(prev_s, prev_shapes, s_candidates, shapes) -> np.ndarray:
    """Indices of the candidates continuing the previous branches: the assignment
    (Hungarian) minimising, per branch, the relative move ``|s - s_prev| / |s_prev|`` plus
    ``1 - MAC`` of the structural mode shapes (MAC = ``|u^H v|``, unit vectors)."""
    from scipy.optimize import linear_sum_assignment

    move = np.abs(prev_s[:, None] - s_candidates[None, :]) / np.maximum(
        np.abs(prev_s)[:, None], 1.0
    )
    mac = np.abs(prev_shapes.conj().T @ shapes)
    _, cols = linear_sum_assignment(move + (1.0 - mac))
    return cols


#: Loops of at least this many states continue their branches from one scale to the next by
#: Newton on the copies-eliminated characteristic matrix instead of a dense eigen-
#: decomposition per scale (Goland's loops at 0.67 ms: 2400-5700 states, one dense
#: decomposition with vectors a minute or more); the first scale is dense either way.
CONTINUE_MIN_STATES = 2500
#: A continued branch keeps its mode: the MAC of its structural shape with the previous
#: scale's at least this, else the scale is decomposed densely.
CONTINUE_MIN_MAC = 0.9


def _newton_branches(A, dt, z_prev, V_prev, prev_shapes, structural):
    """``(s, shapes, (z, V))`` of the branches continued from ``(z_prev, V_prev)`` (the
    previous scale's eigenpairs, full vectors) by Newton on ``S(z)``
    (:meth:`aeroservo.lti.frequency.ChainResponse.eigenpair`), or None when one does not
    converge, lands on another branch's eigenvalue or changes mode shape (MAC below
    :data:`CONTINUE_MIN_MAC`)."""
    from aeroservo.lti.frequency import ChainResponse

    n = A.shape[0]
    response = ChainResponse(A, np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1)), dt)
    zs, vs = [], []
    for z0, v0 in zip(z_prev, V_prev.T, strict=True):
        pair = response.eigenpair(z0, v0)
        if pair is None or any(abs(pair[0] - w) <= 1e-8 * abs(w) for w in zs):
            return None
        zs.append(pair[0])
        vs.append(pair[1])
    z, V = np.array(zs), np.array(vs).T
    shapes = _shapes(V, structural)
    mac = np.abs(np.sum(prev_shapes.conj() * shapes, axis=0))
    if np.any(mac < CONTINUE_MIN_MAC):
        return None
    return np.log(z.astype(complex)) / dt, shapes, (z, V)


def designed_loop_locus(
    model,
    controller,
    *,
    speed_m_s: float,
    actuator=None,
    scales: Sequence[float] = DEFAULT_SCALES,
    circulation_scale: float | None = None,
):
    """Root locus of the designed loop at one speed on a full-order wing model.

    Parameters
    ----------
    model : LinearModel
        Full-order model (``aeroservo.linear.linearize``) at ``speed_m_s``.
    controller : Controller
    speed_m_s : float
        [m/s]
    actuator : Actuator, optional
        As flown (its linear model is in the loop); default ideal.
    scales : sequence of float
        Gain scales, increasing, containing 1 (:data:`DEFAULT_SCALES`).
    circulation_scale : float, optional
        ``pi V c`` [m^2/s] of the structural share; default from the model's speed and a
        1 m chord.

    Returns
    -------
    aeroservo.report.RootLocusData
        s-plane eigenvalues [1/s], shape (n_scales, n_q), sorted at scale 0 by frequency.

    Examples
    --------
    The locus needs a full-order linear model (a linearisation, seconds to minutes);
    ``tests/verify/test_locus.py`` runs it against independently closed loops:

    >>> import aeroservo as asv
    >>> from aeroservo.verify import thesis_velocity_law
    >>> case = asv.load_case("luton1991")
    >>> model = asv.linearize(case, speed_m_s=100.0, alpha_rad=0.02)  # doctest: +SKIP
    >>> law = thesis_velocity_law(case, -1.0, 10.0, [100.0])
    >>> locus = designed_loop_locus(model, law, speed_m_s=100.0)  # doctest: +SKIP
    >>> locus.scales[-1]  # doctest: +SKIP
    1.5
    """
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.controllers import close_loop
    from aeroservo.report import RootLocusData

    k = check_scales(scales)
    plant = model.system
    dt = float(plant.dt)
    share_scale = circulation_scale or math.pi * speed_m_s
    rows: list[np.ndarray] = []
    prev_shapes = prev = None
    for scale in k:
        law = scaled_controller(controller, float(scale), speed_m_s=speed_m_s, dt_s=dt)
        loop = close_loop(plant, law, speed_m_s=speed_m_s, actuator=actuator)
        structural = _structural_rows(loop.state_labels)
        A = np.asarray(loop.A)
        if prev is not None and A.shape[0] >= CONTINUE_MIN_STATES:
            continued = _newton_branches(A, dt, *prev, prev_shapes, structural)
            if continued is not None:
                s, shapes, prev = continued
                rows.append(s)
                prev_shapes = shapes
                continue
        values, vectors = np.linalg.eig(A)
        # candidates: the modes of largest structural share (the open loop's n_q of them
        # are the aeroelastic modes; three times as many leave room for them to move)
        n_pick = model.n_q if not rows else 3 * model.n_q
        mask = structural_mode_mask(values, vectors, loop.state_labels, n_pick, share_scale)
        idx = np.flatnonzero(mask)
        s = np.log(values[idx].astype(complex)) / dt
        shapes = _shapes(vectors[:, idx], structural)
        if prev_shapes is not None:  # continue the branches by mode shape and proximity
            cols = _continue(rows[-1], prev_shapes, s, shapes)
        else:
            cols = np.argsort(np.abs(s), kind="stable")
        s, shapes, idx = s[cols], shapes[:, cols], idx[cols]
        rows.append(s)
        prev_shapes = shapes
        prev = (values[idx], vectors[:, idx])
    eig = np.vstack(rows)
    return RootLocusData(k, eig, dt_s=0.0, speed_m_s=float(speed_m_s))


def designed_loop_root_loci(
    case,
    controller,
    speeds_m_s: Sequence[float],
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    actuator=None,
    scales: Sequence[float] = DEFAULT_SCALES,
) -> tuple:
    """:func:`designed_loop_locus` at each speed (e.g. the design speeds), each on the
    full-order model linearised about that speed's equilibrium (fixed angle, or trimmed
    to ``trim_lift_N``: :func:`aeroservo.verify.point.equilibrium_model`).

    Returns
    -------
    tuple of aeroservo.report.RootLocusData
        One per speed (pass as ``root_loci=`` to :func:`aeroservo.verify.verification_report`).

    Examples
    --------
    One linearisation per speed (minutes); ``tests/verify/test_verify.py`` draws the loci
    through :func:`aeroservo.verify.verify_controller` (``root_locus_scales``):

    >>> import aeroservo as asv
    >>> from aeroservo.verify import thesis_velocity_law
    >>> case = asv.load_case("luton1991")
    >>> law = thesis_velocity_law(case, -1.0, 10.0, [100.0, 125.0])
    >>> loci = designed_loop_root_loci(  # doctest: +SKIP
    ...     case, law, [100.0, 125.0], trim_lift_N=7819.0
    ... )
    >>> [locus.speed_m_s for locus in loci]  # doctest: +SKIP
    [100.0, 125.0]
    """
    from aeroservo.verify.point import equilibrium_model

    if (alpha_rad is None) == (trim_lift_N is None):
        raise CaseError("give one of alpha_rad [rad] or trim_lift_N [N]")
    check_scales(scales)
    loci = []
    for v in np.atleast_1d(np.asarray(speeds_m_s, dtype=float)):
        v = float(v)
        _, _, model = equilibrium_model(case, v, alpha_rad, trim_lift_N)
        loci.append(
            designed_loop_locus(
                model,
                controller,
                speed_m_s=v,
                actuator=actuator,
                scales=scales,
                circulation_scale=math.pi * v * case.geometry.root_chord_m,
            )
        )
    return tuple(loci)
