"""The LQG synthesis stage of a design: one compensator per design point, each on its own
reduced plant (the point's weights, gust filter and modal weighting), carried to continuous
time; two or more points fly as :class:`~aeroservo.controllers.SpeedBands`
(docs/design.md, "Speed-banded LQG").

**Operating points chosen from the open-loop model** (:func:`auto_design_points`; a point's
``flutter_ratio`` / ``up_to_flutter_ratio`` = ``"auto"``): the band edge at the open-loop
flutter speed; each band's design speed the one of the spec's design speeds in the band whose
design plant is the band's centre in Vinnicombe's nu-gap (:func:`nu_gap`,
:func:`band_centre`): the least largest nu-gap to the band's other plants.

**Modal weighting chosen from the open-loop model** (a point's ``weighted_modes``,
``modal_energy_J``, ``noise_modes``, ``modal_noise_energy_J`` = ``"auto"``, the default;
explicit values override field by field):

- *which modes* (:func:`auto_modal_choice`): the open-loop poles of the linear models at the
  design speeds the point's compensator flies, each given to the in-vacuo mode holding most
  of its strain energy (:func:`dominant_modes`); a mode falls short when one of its poles is
  damped less than the every-mode requirement there. The flutter branch (the pole nearest
  the open-loop flutter frequency) is judged against the flutter-branch requirement. The
  regulator weighs the modes that fall short but the flutter mode (the tip-twist cost is
  its measure); the predictor gets noise on the same modes and, with a Dryden gust, on the
  flutter mode, which the filtered gust no longer excites in its model.
- *how much* (:func:`point_modal_terms`), both in terms of the loss factor
  ``eta_k = 2 zeta_k`` the requirement asks of mode ``k`` (``zeta_k`` every mode's, or the
  flutter branch's for the flutter mode), the energy a mode so damped loses per radian of
  its oscillation over its energy: the Bryson energy of a weighted mode is
  ``E_k = eta_k T_k``, ``T_k`` its kinetic energy at the tip-twist Bryson amplitude
  (:meth:`OpenLoopModes.tip_twist_energy_J`: the amplitude at which the wing's most
  twisting mode twists the tip by the limit), so the regulator pays one tip-twist unit for
  the energy the required damping takes out of the mode at that amplitude in one radian;
  the noise is ``N_k = eta_k omega_k dt E_k`` per sample, the energy that damping takes out
  in one step at ``E_k``, so in the predictor's model the noise holds a mode damped as
  required at its Bryson energy. On the thesis wing (1 deg, zeta 0.015 / 0.03): modes 4
  and 5 at 1.26 and 3.5 J, noise 0.0089 and 0.041 J at 0.8 V_f, the flutter mode's 0.0013 J
  (the hand-set preset had 1 J, 0.01 J and 0.001 J). With these energies the demo-size
  certificate fell short (every mode 0.0112, flutter branch 0.0272, phase margin 36.9 deg);
  ``lqg-accelerometers`` leaves the modes and the gust band's noise "auto" and states
  the modal energy (1 J) and the flutter band's noise (0.01 J) (its comment says why).

**Amounts relative to the wing** (:func:`resolve_wing_relative`, before the synthesis): a
point's ``modal_energy_ratio``, ``modal_noise_energy_ratio`` (of :func:`wing_energy_scale_J`)
and ``root_bending_moment_ratio`` (of :func:`wing_load`'s root bending moment), the spec's
``sensor_noise_ratio`` (of :func:`sensor_scales`) are made absolute on the wing at hand; the
preset states its 1 J, 0.01 J, 10000 N m and sensor noise so (on luton1991 they resolve to
those values to 2e-5).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aeroservo import signals
from aeroservo.controllers import SpeedBands, StateSpaceController
from aeroservo.coupled.system import SENSOR_STATION_FRAC
from aeroservo.design.lqg import inverse_tustin, lqg_design
from aeroservo.design.plant import ModalWeighting, design_plant
from aeroservo.design.reduce import reduce_controller, reduce_plant
from aeroservo.design.region import damping_disk
from aeroservo.design.spec import DesignSpec, LQGSpec
from aeroservo.errors import CaseError
from aeroservo.lti.tracking import damping_ratio

__all__ = [
    "NU_GAP_TIE",
    "ModalChoice",
    "OpenLoopModes",
    "WingLoad",
    "auto_design_points",
    "auto_modal_choice",
    "band_centre",
    "check_modal_modes",
    "dominant_modes",
    "graph_distance",
    "lqg_law",
    "modal_weighting",
    "natural_gains",
    "nu_gap",
    "nu_gap_grid",
    "open_loop_modes",
    "point_modal_terms",
    "point_plant_kwargs",
    "resolve_auto_points",
    "resolve_wing_relative",
    "sensor_scales",
    "wing_energy_scale_J",
    "wing_load",
]


def check_modal_modes(case, spec: DesignSpec) -> None:
    """Every LQG point's weighted and noise modes are structural modes of the case (1..n_q).

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
        Only an :class:`~aeroservo.design.spec.LQGSpec` has points to check.

    Raises
    ------
    CaseError
        Naming the point, the field and the modes the case has.

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.spec import load_spec
    >>> from aeroservo.workflows.lqg_points import check_modal_modes
    >>> check_modal_modes(load_case("luton1991"), load_spec("lqg-accelerometers"))  # "auto"
    """
    if not isinstance(spec, LQGSpec):
        return
    n_q = case.structure.n_bending_modes + case.structure.n_torsion_modes
    for k, point in enumerate(spec.lqg_points or []):
        for name in ("weighted_modes", "noise_modes"):
            modes = getattr(point, name)
            if isinstance(modes, list) and modes and max(modes) > n_q:
                raise CaseError(
                    f"lqg_points[{k}].{name} = {modes}: the case has {n_q} structural "
                    f"modes (numbers 1..{n_q}, ascending in-vacuo frequency)"
                )


def point_plant_kwargs(point, plant_kwargs: dict, speed_m_s: float) -> dict:
    """The design plant's keywords at an LQG point: the spec's, with the point's weights
    (tip twist, root bending moment) and its Dryden gust filter.

    Parameters
    ----------
    point : LQGPoint or None
        None: the spec's keywords unchanged.
    plant_kwargs : dict
        The spec's (:meth:`~aeroservo.workflows.stages.PlantOptions.plant_kwargs`).
    speed_m_s : float
        The point's design speed [m/s] (the gust filter's).

    Returns
    -------
    dict

    Examples
    --------
    >>> from aeroservo.design.spec import LQGPoint
    >>> from aeroservo.workflows.lqg_points import point_plant_kwargs
    >>> kw = point_plant_kwargs(LQGPoint(speed_m_s=80.0, gust_length_m=100.0),
    ...                         {"performance_max": {"tip_twist_rad": 0.0175}}, 80.0)
    >>> kw["gust_length_m"], kw["speed_m_s"]
    (100.0, 80.0)
    """
    kw = dict(plant_kwargs)
    if point is None:
        return kw
    perf = dict(kw["performance_max"])
    if point.max_tip_twist_deg is not None:
        perf[signals.TIP_TWIST] = math.radians(point.max_tip_twist_deg)
    if point.max_root_bending_moment_N_m is not None:
        perf[signals.ROOT_BENDING_MOMENT] = point.max_root_bending_moment_N_m
    kw["performance_max"] = perf
    if point.gust_length_m is not None:
        kw["gust_length_m"] = point.gust_length_m
        kw["gust_rms_m_s"] = point.gust_rms_m_s
        kw["speed_m_s"] = float(speed_m_s)
    return kw


def modal_weighting(case, energy_J: dict, noise_energy_J: dict) -> ModalWeighting | None:
    """The :class:`~aeroservo.design.plant.ModalWeighting` of the case's mass-normalised
    in-vacuo modes by number (1 = lowest); None without weighted or noise modes.

    Parameters
    ----------
    case : WingCase
    energy_J : dict
        ``{mode: Bryson energy [J]}`` of the weighted modes.
    noise_energy_J : dict
        ``{mode: fictitious noise [J per sample]}`` of the noise modes.

    Returns
    -------
    ModalWeighting or None

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.workflows.lqg_points import modal_weighting
    >>> modal_weighting(load_case("luton1991"), {4: 1.0, 5: 1.0},
    ...                 {2: 0.001, 4: 0.01, 5: 0.01}).labels
    ('mode2', 'mode4', 'mode5')
    """
    from aeroservo.structure.modal import build_modal_model

    modes = sorted(set(energy_J) | set(noise_energy_J))
    if not modes:
        return None
    modal = build_modal_model(case)
    return ModalWeighting(
        mode_shapes=modal.mode_vectors[:, [m - 1 for m in modes]],
        mass_matrix=modal.mass_matrix,
        energy_J=np.array([energy_J.get(m, math.inf) for m in modes], dtype=float),
        noise_energy_J=np.array([noise_energy_J.get(m, 0.0) for m in modes], dtype=float),
        labels=tuple(f"mode{m}" for m in modes),
    )


def _listed(modes, value, auto_value):
    """``{mode: value}`` of one modal field pair (an "auto" value from ``auto_value(mode)``)."""
    if value == "auto":
        return {m: auto_value(m) for m in modes}
    each = value if isinstance(value, list) else [value] * len(modes)
    return dict(zip(modes, each, strict=True))


def point_modal_terms(point, modes, band_m_s, requirements, dt_s, max_tip_twist_rad):
    """The modal weights and noise of one LQG point, its "auto" fields chosen by
    :func:`auto_modal_choice` and scaled to the wing.

    Energies (the module notes): a weighted mode's Bryson energy is ``E_k = 2 zeta_k T_k``,
    ``T_k`` its kinetic energy at the tip-twist Bryson amplitude
    (:meth:`OpenLoopModes.tip_twist_energy_J`), ``zeta_k`` its requirement (every mode's, or
    the flutter branch's for the flutter mode). Noise: ``N_k = 2 zeta_k omega_k dt E_k`` per
    sample, the energy a mode of exactly the required damping loses in one step at ``E_k``:
    the fictitious noise holds it at its Bryson energy in the predictor's model.

    Parameters
    ----------
    point : LQGPoint or None
        None: no modal terms.
    modes : OpenLoopModes or None
        Needed when a field is "auto".
    band_m_s : (float, float)
        The speeds the point's compensator flies [m/s].
    requirements : Requirements
        The spec's (``min_damping_ratio``, ``flutter_branch_min_damping_ratio``).
    dt_s : float
        The point's plant step [s].
    max_tip_twist_rad : float
        The point's tip-twist Bryson scale [rad].

    Returns
    -------
    energy_J, noise_energy_J : dict
        ``{mode: value}`` (:func:`modal_weighting`'s arguments).
    choice : ModalChoice or None
        The automatic choice, when one was made.

    Examples
    --------
    >>> from aeroservo.design.spec import LQGPoint, Requirements
    >>> from aeroservo.workflows.lqg_points import point_modal_terms
    >>> point = LQGPoint(speed_m_s=80.0, weighted_modes=[4, 5], modal_energy_J=1.0,
    ...                  noise_modes=[4, 5], modal_noise_energy_J=0.01)
    >>> point_modal_terms(point, None, (0.0, 90.0), Requirements(), 0.004, 0.0175)[:2]
    ({4: 1.0, 5: 1.0}, {4: 0.01, 5: 0.01})
    """
    if point is None:
        return {}, {}, None
    names = ("weighted_modes", "modal_energy_J", "noise_modes", "modal_noise_energy_J")
    if any(point.is_auto(n) for n in names) and modes is None:
        raise CaseError("lqg_points: an 'auto' modal field needs the open-loop models")
    choice = None
    if point.is_auto("weighted_modes") or point.is_auto("noise_modes"):
        choice = auto_modal_choice(
            modes,
            band_m_s,
            requirements.min_damping_ratio,
            requirements.flutter_branch_min_damping_ratio,
            shaped_gust=point.gust_length_m is not None,
        )
    weighted = point.weighted_modes or ()
    noisy = point.noise_modes or ()
    weighted = choice.weighted_modes if weighted == "auto" else weighted
    noisy = choice.noise_modes if noisy == "auto" else noisy

    def loss_factor(m):  # 2 zeta: the energy the required damping removes per radian
        if modes is not None and m == modes.flutter_mode:
            return 2.0 * requirements.flutter_branch_min_damping_ratio
        return 2.0 * requirements.min_damping_ratio

    def bryson(m):
        return loss_factor(m) * modes.tip_twist_energy_J(max_tip_twist_rad)[m - 1]

    energy = _listed(weighted, point.modal_energy_J, bryson)

    def noise(m):
        omega = modes.frequencies_rad_s[m - 1]
        return loss_factor(m) * omega * dt_s * energy.get(m, bryson(m))

    return energy, _listed(noisy, point.modal_noise_energy_J, noise), choice


def dominant_modes(q_vectors, mode_shapes, mass_matrix, frequencies_rad_s) -> np.ndarray:
    """The in-vacuo mode (0-based) that holds the largest share of each eigenvector's strain
    energy.

    An aeroelastic eigenvector's generalised coordinates ``q`` have the modal amplitudes
    ``eta = Phi^T M q`` (``Phi`` mass-normalised, ``Phi^T M Phi = I``); mode ``k`` holds the
    strain energy ``omega_k^2 |eta_k|^2 / 2``. Strain, not kinetic, energy: in one eigenvector
    every mode moves at the same frequency, so the kinetic shares are the amplitude shares,
    which a soft low mode of large amplitude dominates (the thesis wing's flutter branch is
    70 % first bending in amplitude, 80 % first torsion in strain energy).

    Parameters
    ----------
    q_vectors : array_like, shape (n_q, n_poles), complex
        The eigenvectors' ``q`` parts.
    mode_shapes : array_like, shape (n_q, n_modes)
        Mass-normalised in-vacuo shapes.
    mass_matrix : array_like, shape (n_q, n_q)
    frequencies_rad_s : array_like, shape (n_modes,)
        In-vacuo frequencies [rad/s].

    Returns
    -------
    ndarray of int, shape (n_poles,)

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.workflows.lqg_points import dominant_modes
    >>> q = np.array([[0.7, 1.0], [0.3, 0.0]])   # two poles in the modal coordinates
    >>> dominant_modes(q, np.eye(2), np.eye(2), [1.0, 10.0]).tolist()
    [1, 0]
    """
    phi = np.asarray(mode_shapes, dtype=float)
    eta = phi.T @ np.asarray(mass_matrix, dtype=float) @ np.asarray(q_vectors)
    strain = np.asarray(frequencies_rad_s, dtype=float)[:, None] ** 2 * np.abs(eta) ** 2
    return np.argmax(strain, axis=0)


@dataclasses.dataclass(frozen=True, eq=False)
class OpenLoopModes:
    """The open-loop damping of the wing's in-vacuo modes at the design speeds.

    Attributes
    ----------
    speeds_m_s : ndarray, shape (n_speeds,)
    dt_s : ndarray, shape (n_speeds,)
        The models' steps [s].
    damping_ratio : ndarray, shape (n_speeds, n_modes)
        Per speed and in-vacuo mode the least damping ratio of the aeroelastic poles it
        dominates (:func:`dominant_modes`), the flutter branch's pole left out; NaN where
        it dominates none.
    flutter_branch_damping_ratio : ndarray, shape (n_speeds,)
        The flutter branch's damping ratio: the pole nearest the open-loop flutter
        frequency, which above the flutter speed can be dominated by a bending mode.
    frequencies_rad_s : ndarray, shape (n_modes,)
        In-vacuo frequencies [rad/s].
    flutter_mode : int
        The in-vacuo mode (1-based) the flutter branch grows from: the one holding most of
        its strain energy at the lowest design speed; 0: none.
    tip_twist_per_mode : ndarray, shape (n_modes,)
        Tip twist of each mass-normalised mode [rad per unit modal coordinate].
    """

    speeds_m_s: np.ndarray
    dt_s: np.ndarray
    damping_ratio: np.ndarray
    flutter_branch_damping_ratio: np.ndarray
    frequencies_rad_s: np.ndarray
    flutter_mode: int
    tip_twist_per_mode: np.ndarray

    def tip_twist_energy_J(self, max_tip_twist_rad: float) -> np.ndarray:
        """Each mode's kinetic energy at the tip-twist Bryson amplitude [J], shape (n_modes,):
        ``(omega_k eta_max)^2 / 2`` with ``eta_max = theta_max / max_j |theta_j|``, the
        modal amplitude at which the wing's most twisting mode twists the tip by the limit
        (on the thesis wing every torsion mode twists the tip alike, 0.115 rad per unit:
        4.7, 42 and 117 J for the three torsion modes at 1 deg).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.workflows.lqg_points import OpenLoopModes
        >>> modes = OpenLoopModes(np.array([60.0]), np.array([0.004]), np.zeros((1, 2)),
        ...                       np.zeros(1), np.array([10.0, 20.0]), 2, np.array([0.0, 0.1]))
        >>> modes.tip_twist_energy_J(0.01).round(6).tolist()   # (omega x 0.01 / 0.1)^2 / 2
        [0.5, 2.0]
        """
        twist = float(np.max(np.abs(self.tip_twist_per_mode)))
        if not twist > 0:
            raise CaseError(
                "lqg_points: modal_energy_J = 'auto' needs a mode that twists the tip (the "
                "tip-twist Bryson scale); no in-vacuo mode does: give modal_energy_J"
            )
        return 0.5 * (self.frequencies_rad_s * max_tip_twist_rad / twist) ** 2


def open_loop_modes(modal, speeds, models, flutter_frequency_rad_s=None):
    """:class:`OpenLoopModes` of the design plants' linear models.

    Parameters
    ----------
    modal : ModalModel
        The case's (:func:`aeroservo.structure.build_modal_model`): ``mode_vectors``
        (mass-normalised), ``mass_matrix``, ``natural_frequencies_rad_s``, ``tip_twist``.
    speeds : array_like, shape (n_speeds,)
        Design speeds [m/s].
    models : list of LinearModel
        The open-loop models at those speeds (``LinearModel.eigen``: the ``n_q`` poles of
        largest structural share).
    flutter_frequency_rad_s : float, optional
        The open-loop flutter frequency [rad/s]: at each speed the flutter branch is the pole
        nearest it (None: the least damped pole).

    Returns
    -------
    OpenLoopModes

    Examples
    --------
    >>> modes = open_loop_modes(modal, speeds, models, 19.2)  # doctest: +SKIP

    (On a hand-built modal model of known damping: tests/design/test_lqg_auto.py.)
    """
    phi, mass = modal.mode_vectors, modal.mass_matrix
    omega = np.asarray(modal.natural_frequencies_rad_s, dtype=float)
    zeta = np.full((len(models), phi.shape[1]), np.nan)
    branch = np.full(len(models), np.nan)
    # the branch is named after the mode it grows from: its owner at the lowest speed, where
    # the airflow couples the modes least (above flutter a bending mode can hold most of it)
    first = int(np.argmin(np.asarray(speeds, dtype=float)))
    flutter_mode = 0
    for i, model in enumerate(models):
        z, vectors, _ = model.eigen()
        s = np.log(z.astype(complex)) / model.dt_s
        owner = dominant_modes(vectors[: model.n_q], phi, mass, omega)
        values = damping_ratio(s)
        if flutter_frequency_rad_s is None:
            j = int(np.argmin(np.abs(values)))
        else:
            j = int(np.argmin(np.abs(np.abs(s) - flutter_frequency_rad_s)))
        branch[i] = values[j]
        if i == first:
            flutter_mode = int(owner[j]) + 1
        for k, value in enumerate(values):
            if k != j:
                zeta[i, owner[k]] = np.fmin(zeta[i, owner[k]], value)
    return OpenLoopModes(
        speeds_m_s=np.asarray(speeds, dtype=float),
        dt_s=np.array([m.dt_s for m in models]),
        damping_ratio=zeta,
        flutter_branch_damping_ratio=branch,
        frequencies_rad_s=omega,
        flutter_mode=flutter_mode,
        tip_twist_per_mode=np.asarray(modal.tip_twist(phi.T), dtype=float),
    )


@dataclasses.dataclass(frozen=True)
class ModalChoice:
    """The modal weighting chosen for one LQG point (:func:`auto_modal_choice`).

    Attributes
    ----------
    weighted_modes, noise_modes : tuple of int
        In-vacuo mode numbers (1-based), ascending.
    short_of : dict
        ``{mode: (least open-loop damping ratio in the band, its requirement)}`` of every
        mode that falls short.
    """

    weighted_modes: tuple
    noise_modes: tuple
    short_of: dict


def auto_modal_choice(
    modes: OpenLoopModes,
    band_m_s: tuple,
    min_damping_ratio: float,
    flutter_branch_min_damping_ratio: float,
    *,
    shaped_gust: bool,
) -> ModalChoice:
    """The modes an LQG point weighs and the modes its predictor gets fictitious noise on.

    The rule (the module notes): a mode falls short when, at some design speed the point's
    compensator flies (``band_m_s``), an open-loop pole it dominates is damped less than the
    every-mode requirement; the flutter branch falls short below the flutter-branch
    requirement (its pole is left out of its modes' own).

    - **Weights**: every mode that falls short but the flutter mode, whose measure the
      tip-twist cost already is (weighing it again would count its energy twice).
    - **Noise**: the weighted modes (the predictor must track what the regulator damps);
      with a shaped (Dryden) gust also the flutter mode when the flutter branch falls short:
      the gust filter, whose corner ``V / L`` lies far below the flutter frequency, hardly
      excites it in the predictor's model (a white gust does).

    Parameters
    ----------
    modes : OpenLoopModes
    band_m_s : (float, float)
        The point's band ``[low, high)`` [m/s] (``high`` may be inf).
    min_damping_ratio, flutter_branch_min_damping_ratio : float
        The spec's requirements.
    shaped_gust : bool
        The point's design plant has a Dryden gust filter.

    Returns
    -------
    ModalChoice

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.workflows.lqg_points import OpenLoopModes, auto_modal_choice
    >>> zeta = np.array([[0.5, np.nan, 0.2, 0.008],    # 60 m/s
    ...                  [0.5, np.nan, 0.2, 0.012]])   # 120 m/s
    >>> branch = np.array([0.01, -0.02])              # the flutter branch (mode 2)
    >>> modes = OpenLoopModes(np.array([60.0, 120.0]), np.array([4e-3, 2e-3]), zeta, branch,
    ...                       np.array([5.0, 20.0, 40.0, 60.0]), 2, np.array([0, .1, 0, .1]))
    >>> choice = auto_modal_choice(modes, (0.0, 100.0), 0.015, 0.03, shaped_gust=True)
    >>> choice.weighted_modes, choice.noise_modes
    ((4,), (2, 4))
    """
    low, high = band_m_s
    inside = (modes.speeds_m_s >= low) & (modes.speeds_m_s < high)
    if not np.any(inside):
        inside = np.ones(modes.speeds_m_s.size, dtype=bool)
    zeta = modes.damping_ratio[inside]
    least = np.min(np.where(np.isnan(zeta), np.inf, zeta), axis=0)
    short = {}
    for k, value in enumerate(least, start=1):
        if value < min_damping_ratio and k != modes.flutter_mode:
            short[k] = (float(value), float(min_damping_ratio))
    weighted = tuple(sorted(short))
    noise = set(weighted)
    branch = float(np.min(modes.flutter_branch_damping_ratio[inside]))
    if modes.flutter_mode and branch < flutter_branch_min_damping_ratio:
        short[modes.flutter_mode] = (branch, float(flutter_branch_min_damping_ratio))
        if shaped_gust:
            noise.add(modes.flutter_mode)
    return ModalChoice(weighted, tuple(sorted(noise)), short)


def _point_index(point, speeds, v_f) -> int:
    target = 0.8 * v_f if point is None else point.design_speed(v_f)
    return int(np.argmin(np.abs(np.asarray(speeds) - target)))


def _own(point, name, default):
    value = None if point is None else getattr(point, name)
    return default if value is None else value


def wing_energy_scale_J(modes: OpenLoopModes, max_tip_twist_rad: float) -> float:
    """The wing's energy scale [J]: the flutter mode's kinetic energy at the tip-twist
    Bryson amplitude (:meth:`OpenLoopModes.tip_twist_energy_J`), the unit of the LQG
    points' ``modal_energy_ratio`` and ``modal_noise_energy_ratio``.

    The flutter mode is the one the requirement is about; its energy at the amplitude that
    twists the tip by the limit is what the tip-twist cost itself charges as one unit, so a
    modal energy stated as a fraction of it weighs the other modes against the tip twist
    alike on every wing (about 4.7 J on the thesis wing at 1 deg).

    Parameters
    ----------
    modes : OpenLoopModes
        Its ``flutter_mode`` must name a mode.
    max_tip_twist_rad : float
        The tip-twist Bryson scale [rad].

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.workflows.lqg_points import OpenLoopModes, wing_energy_scale_J
    >>> modes = OpenLoopModes(np.array([60.0]), np.array([0.004]), np.zeros((1, 2)),
    ...                       np.zeros(1), np.array([10.0, 20.0]), 2, np.array([0.0, 0.1]))
    >>> round(wing_energy_scale_J(modes, 0.01), 6)   # (20 x 0.01 / 0.1)^2 / 2
    2.0
    """
    if not modes.flutter_mode:
        raise CaseError(
            "lqg_points: a wing-relative modal energy needs the flutter mode (the open-loop "
            "models name none): give modal_energy_J / modal_noise_energy_J"
        )
    return float(modes.tip_twist_energy_J(max_tip_twist_rad)[modes.flutter_mode - 1])


@dataclasses.dataclass(frozen=True)
class WingLoad:
    """The steady load the wing-relative amounts are scaled to (:func:`wing_load`).

    Attributes
    ----------
    q : ndarray, shape (n_q,)
        Its generalised coordinates.
    root_bending_moment_N_m : float
        Its root bending moment (magnitude) [N m].
    source : str
        ``"trim"`` (the trimmed static equilibrium) or ``"weight"`` (a wing trimmed without
        lift: its own weight carried as lift at 1 g).
    """

    q: np.ndarray
    root_bending_moment_N_m: float
    source: str


#: A trimmed static root bending moment below this fraction of the weight's root moment is
#: no load (the linear benchmarks trimmed at alpha 0 without gravity: zero to round-off).
_UNLOADED = 1e-6


def wing_load(modal, q_static) -> WingLoad:
    """The wing's steady load: the trimmed static equilibrium ``q_static`` (a linear model's
    operating point) with its root bending moment ``|EI v''(0)|``; on a wing the chain trims
    without lift (Goland's and the HALE wing at alpha 0, no gravity: the moment is nil) its
    own weight carried as lift at 1 g, ``g int m y dy`` at the root, the deflection
    ``K_bb^-1 int m g psi dy`` (the bending functions alone, no twist).

    The unit of an LQG point's ``root_bending_moment_ratio`` and of the bending and
    root-bending-moment sensors' natural scales (:func:`sensor_scales`).

    Parameters
    ----------
    modal : ModalModel
        The case's (:func:`aeroservo.structure.build_modal_model`).
    q_static : array_like, shape (n_q,)

    Returns
    -------
    WingLoad

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.config import load_case
    >>> from aeroservo.structure.modal import build_modal_model
    >>> from aeroservo.workflows.lqg_points import wing_load
    >>> modal = build_modal_model(load_case("goland"))
    >>> load = wing_load(modal, np.zeros(modal.n_q))   # unloaded: 1 g of its weight
    >>> load.source, round(load.root_bending_moment_N_m)   # 35.71 kg/m x g x 6.096^2 / 2
    ('weight', 6507)
    """
    q = np.asarray(q_static, dtype=float)
    y, w = modal.quadrature_y_m, modal.quadrature_weight_m
    weight = modal.case.flight.gravity_m_s2 * modal.case.section_property("mass_per_length_kg_m", y)
    weight_moment = float(np.sum(w * weight * y))
    trimmed = abs(float(modal.bending_moment(q, np.array([0.0]))[..., 0]))
    if math.isfinite(trimmed) and trimmed > _UNLOADED * weight_moment:
        return WingLoad(q, trimmed, "trim")
    if not weight_moment > 0:
        raise CaseError(
            "lqg: a wing-relative load scale needs a loaded or a massive wing; give "
            "max_root_bending_moment_N_m and sensor_noise_rms"
        )
    nb = modal.n_bending
    force = (w * weight) @ modal.bending_shapes(y)
    q_weight = np.zeros(modal.n_q)
    q_weight[:nb] = np.linalg.solve(modal.stiffness_matrix[:nb, :nb], force)
    return WingLoad(q_weight, weight_moment, "weight")


def _first_bending_frequency_rad_s(modal) -> float:
    """The lowest in-vacuo mode holding more than half its modal mass in bending [rad/s]."""
    phi, mass, nb = modal.mode_vectors, modal.mass_matrix, modal.n_bending
    for k in range(phi.shape[1]):
        if float(phi[:nb, k] @ (mass @ phi[:, k])[:nb]) > 0.5:
            return float(modal.natural_frequencies_rad_s[k])
    raise CaseError("sensor_noise_ratio: the case has no bending mode (a bending sensor's scale)")


def sensor_scales(modal, modes, sensors, q_static, max_tip_twist_rad) -> list:
    """Each sensor's natural scale (the unit of ``sensor_noise_ratio``), in its own units.

    - bending (``bending_m``, ``bending_velocity_m_s``, ``bending_acceleration_m_s2``): the
      static deflection at the sensor station ``w_s`` under the wing's load
      (:func:`wing_load`) times ``omega_b^k`` (k = 0, 1, 2), ``omega_b`` the first bending
      mode's in-vacuo frequency: ``w_s omega_b^2`` is the acceleration at which that mode's
      inertia would carry the load (91.7 m/s^2 on the thesis wing);
    - twist (``twist_rad``, ``twist_rate_rad_s``, ``twist_acceleration_rad_s2``): the
      tip-twist Bryson limit ``theta_max`` times ``omega_f^k``, ``omega_f`` the flutter
      mode's in-vacuo frequency: the limit motion of the mode the loop is there for;
    - ``root_bending_moment_N_m``: the load's root bending moment (:func:`wing_load`).

    Parameters
    ----------
    modal : ModalModel
    modes : OpenLoopModes
        Its flutter mode and in-vacuo frequencies.
    sensors : sequence of str
    q_static : array_like, shape (n_q,)
        The trimmed static coordinates (the first LQG point's design model's; the load of
        :func:`wing_load`).
    max_tip_twist_rad : float
        The spec's tip-twist Bryson scale [rad].

    Returns
    -------
    list of float

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.config import load_case
    >>> from aeroservo.structure.modal import build_modal_model
    >>> from aeroservo.workflows.lqg_points import OpenLoopModes, sensor_scales
    >>> modal = build_modal_model(load_case("luton1991"))
    >>> w = np.asarray(modal.natural_frequencies_rad_s)
    >>> modes = OpenLoopModes(np.array([65.0]), np.array([0.004]), np.zeros((1, w.size)),
    ...                       np.zeros(1), w, 2, np.zeros(w.size))
    >>> [round(s, 4) for s in sensor_scales(modal, modes, ["twist_rad", "twist_rate_rad_s"],
    ...                                     np.zeros(modal.n_q), 0.01)]   # 0.01, 0.01 omega_2
    [0.01, 0.2025]
    """
    if not modes.flutter_mode:
        raise CaseError("sensor_noise_ratio: the open-loop models name no flutter mode")
    omega_f = float(modes.frequencies_rad_s[modes.flutter_mode - 1])
    return _natural_scales(
        modal,
        sensors,
        q_static,
        omega_f,
        max_tip_twist_rad,
        ("sensor_noise_ratio", "sensor_noise_rms"),
    )


def _natural_scales(modal, sensors, q_static, omega_twist_rad_s, max_tip_twist_rad, fields):
    """The sensors' natural scales (:func:`sensor_scales`) with the twist sensors' frequency
    ``omega_twist_rad_s``; ``fields``: the relative and the absolute key an error names."""
    load = wing_load(modal, q_static)
    scales = []
    twists = (signals.TWIST, signals.TWIST_RATE, signals.TWIST_ACCELERATION)
    bendings = (signals.BENDING, signals.BENDING_VELOCITY, signals.BENDING_ACCELERATION)
    for name in sensors:
        if name == signals.ROOT_BENDING_MOMENT:
            scales.append(load.root_bending_moment_N_m)
        elif name in twists:
            scales.append(max_tip_twist_rad * omega_twist_rad_s ** twists.index(name))
        elif name in bendings:
            y = np.array([SENSOR_STATION_FRAC * modal.semispan_m])
            w_s = abs(float(modal.deflection(load.q, y)[..., 0]))
            scales.append(w_s * _first_bending_frequency_rad_s(modal) ** bendings.index(name))
        else:
            raise CaseError(
                f"{fields[0]}: sensor {name!r} has no natural scale (bending, twist and "
                f"their rates and accelerations, root_bending_moment_N_m do): give {fields[1]}"
            )
    if not all(math.isfinite(s) and s > 0 for s in scales):
        raise CaseError(f"{fields[0]}: sensor scales {scales}: each must be > 0")
    return scales


def natural_gains(modal, sensors, q_static, flutter_rad_s, max_tip_twist_rad) -> list:
    """Each sensor's natural gain [aileron rad per sensor unit], the unit of a fixed
    structure's ``gain_bound_ratios``: the aileron's deflection limit (the case's
    ``aileron.max_deflection_deg``) over the sensor's natural scale, the scale of
    :func:`sensor_scales` with the twist sensors' at the open-loop flutter frequency
    ``omega_F`` (``theta_max omega_F^k``: the tip-twist limit oscillating as the flutter
    mode does, the motion the loop is there for).

    A gain of ``r`` times it commands ``r`` times the full deflection when the sensor sees
    its natural motion: the same unit on every wing, the aileron's limit and the tip-twist
    Bryson scale being the design plant's own scales. (The aileron's static authority on the
    sensed quantity was the other candidate: it passes through zero at the aileron reversal
    speed, where a gain scaled by its inverse would be unbounded.)

    Parameters
    ----------
    modal : ModalModel
        The case's modal model (its aileron limit, its bending functions).
    sensors : sequence of str
    q_static : array_like
        Generalised coordinates of the trimmed static state, the bending sensors' load.
    flutter_rad_s : float
        Open-loop flutter frequency [rad/s].
    max_tip_twist_rad : float
        Tip-twist Bryson scale of the spec [rad].

    Returns
    -------
    gains : list of float
        One per sensor, in aileron rad per sensor unit.

    Examples
    --------
    >>> import math
    >>> import aeroservo as asv
    >>> from aeroservo.workflows.lqg_points import natural_gains
    >>> wing = asv.build_modal_model(asv.load_case("luton1991"))
    >>> gains = natural_gains(wing, ["twist_rate_rad_s"], [0.0] * wing.n_q, 19.2, math.radians(1))
    >>> round(gains[0], 5)   # 15 deg over 1 deg x 19.2 rad/s: 0.78125 s
    0.78125
    """
    limit_rad = math.radians(modal.case.aileron.max_deflection_deg)
    fields = ("gain_bound_ratios", "gain_bounds")
    scales = _natural_scales(modal, sensors, q_static, flutter_rad_s, max_tip_twist_rad, fields)
    return [float(limit_rad / s) for s in scales]


_RELATIVE = (
    ("modal_energy_ratio", "modal_energy_J"),
    ("modal_noise_energy_ratio", "modal_noise_energy_J"),
    ("root_bending_moment_ratio", "max_root_bending_moment_N_m"),
)


def _is_relative(spec) -> bool:
    points = spec.lqg_points or []
    return spec.sensor_noise_ratio is not None or any(
        getattr(p, r) is not None for p in points for r, _ in _RELATIVE
    )


def resolve_wing_relative(case, spec: LQGSpec, speeds, models, flutter_m_s, modes):
    """The spec with its wing-relative amounts made absolute on this wing (the LQG points'
    ``*_ratio`` fields and ``sensor_noise_ratio``; absolute values stay as given).

    A point's modal energies are fractions of :func:`wing_energy_scale_J` at the point's
    tip-twist scale, its root-bending-moment Bryson scale a fraction of the root bending
    moment of :func:`wing_load` at its design model (the trimmed static one); the sensor
    noise fractions of :func:`sensor_scales` at the first point's design model (one noise
    for every band).

    Parameters
    ----------
    case : WingCase
    spec : LQGSpec
    speeds : array_like
        The design speeds [m/s].
    models : list of LinearModel
        At those speeds (``operating_point["q_static"]``).
    flutter_m_s : float
        Open-loop flutter speed [m/s].
    modes : OpenLoopModes or None
        Needed when a ratio is given.

    Returns
    -------
    spec : LQGSpec
        Absolute values only.
    notes : list of str

    Examples
    --------
    >>> from aeroservo.design.spec import load_spec
    >>> from aeroservo.workflows.lqg_points import resolve_wing_relative
    >>> spec = load_spec("lqg-accelerometers")
    >>> resolved, notes = resolve_wing_relative(  # doctest: +SKIP
    ...     case, spec, speeds, models, 81.2, modes)

    (On luton1991 and goland: tests/design/test_lqg_relative.py.)
    """
    if not _is_relative(spec):
        return spec, []
    if modes is None:
        raise CaseError("lqg: a wing-relative amount needs the open-loop models")
    from aeroservo.structure.modal import build_modal_model

    modal = build_modal_model(case)
    theta_rad = math.radians(spec.objective.max_tip_twist_deg)
    notes, update = [], {}
    points = spec.design_points()
    if spec.lqg_points:
        update["lqg_points"] = [
            _resolved_point(modal, spec, p, speeds, models, flutter_m_s, modes, notes)
            for p in spec.lqg_points
        ]
    if spec.sensor_noise_ratio is not None:
        i = _point_index(points[0], speeds, flutter_m_s)
        q = models[i].operating_point["q_static"]
        scales = sensor_scales(modal, modes, spec.sensors, q, theta_rad)
        noise = [r * s for r, s in zip(spec.sensor_noise_ratio, scales, strict=True)]
        update["sensor_noise_rms"], update["sensor_noise_ratio"] = noise, None
        rows = zip(spec.sensors, noise, spec.sensor_noise_ratio, scales, strict=True)
        notes.append(
            f"LQG sensor noise at {float(speeds[i]):.1f} m/s: "
            + ", ".join(f"{name} {n:.4g} ({r:g} x {s:.4g})" for name, n, r, s in rows)
        )
    return spec.model_copy(update=update), notes


def _resolved_point(modal, spec, point, speeds, models, flutter_m_s, modes, notes):
    if all(getattr(point, r) is None for r, _ in _RELATIVE):
        return point
    i = _point_index(point, speeds, flutter_m_s)
    twist_deg = _own(point, "max_tip_twist_deg", spec.objective.max_tip_twist_deg)
    said, update = [], {}
    for ratio_name, absolute in _RELATIVE:
        ratio = getattr(point, ratio_name)
        if ratio is None:
            continue
        if absolute == "max_root_bending_moment_N_m":
            load = wing_load(modal, models[i].operating_point["q_static"])
            scale = load.root_bending_moment_N_m
        else:
            scale = wing_energy_scale_J(modes, math.radians(twist_deg))
        update[absolute], update[ratio_name] = ratio * scale, None
        what = f", {load.source}" if absolute == "max_root_bending_moment_N_m" else ""
        said.append(f"{absolute} {ratio * scale:.4g} ({ratio:g} x {scale:.4g}{what})")
    notes.append(f"LQG at {float(speeds[i]):.1f} m/s, wing-relative: " + ", ".join(said))
    return point.model_copy(update=update)


def _modal_note(speed_m_s, energy, noise, choice) -> str:
    said = f"LQG at {speed_m_s:.1f} m/s: modal weights " + (
        ", ".join(f"mode {m} {e:.3g} J" for m, e in energy.items()) or "none"
    )
    said += "; modal noise " + (
        ", ".join(f"mode {m} {n:.3g} J" for m, n in noise.items()) or "none"
    )
    if choice is not None and choice.short_of:
        said += (
            " (open loop short of the requirement in the band: "
            + ", ".join(
                f"mode {m} zeta {z:.4f} < {need:g}" for m, (z, need) in choice.short_of.items()
            )
            + ")"
        )
    return said


def _point_law(case, spec, point, speed_m_s, model, plant_kwargs, notes, modes, band):
    """One point's LQG on its reduced plant. Returns ``(law, LQGResult, reduction,
    controller reduction or None)``."""
    kw = point_plant_kwargs(point, plant_kwargs, speed_m_s)
    kw.setdefault("speed_m_s", float(speed_m_s))
    energy, noise, choice = point_modal_terms(
        point,
        modes,
        band,
        spec.requirements,
        model.dt_s,
        kw["performance_max"][signals.TIP_TWIST],
    )
    if energy or noise:
        notes.append(_modal_note(speed_m_s, energy, noise, choice))
    kw["modal_weighting"] = modal_weighting(case, energy, noise)
    plant = design_plant(model.system, spec.sensors, **kw)
    red = reduce_plant(plant, hankel_tol=_own(point, "hankel_tol", spec.objective.hankel_tol))
    zeta = _own(point, "damping_ratio", spec.objective.damping_ratio)
    region = None
    if zeta > 0:
        sigma = _own(point, "decay_rate_1_s", spec.objective.decay_rate_1_s)
        region = damping_disk(red.plant.dt_s, sigma, zeta)
    lqg = lqg_design(
        red.plant,
        spec.sensor_noise_rms,
        control_weight=_own(point, "control_weight", spec.control_weight),
        input_noise_rms=_own(point, "input_noise_rms", spec.lqg_input_noise_rms),
        region=region,
    )
    compensator, cred = lqg.controller, None
    c_tol, c_order = (
        _own(point, "controller_hankel_tol", None),
        _own(point, "controller_order", None),
    )
    if c_tol is not None or c_order is not None:
        # the sensors weighed by their noise rms: the sizes the predictor itself weighs
        # them by (in their units the root bending moment's channel looks 1e3 x smaller)
        cred = reduce_controller(
            *compensator,
            red.plant.dt_s,
            hankel_tol=c_tol,
            order=c_order,
            input_scale=spec.sensor_noise_rms,
        )
        compensator = cred.controller
        notes.append(
            f"LQG at {speed_m_s:.1f} m/s: compensator {cred.full_order} -> {cred.order} "
            f"states (bound {cred.relative_error_bound:.2g} x Hankel norm)"
        )
    Ac, Bc, Cc, Dc = inverse_tustin(*compensator, red.plant.dt_s)
    notes.append(f"LQG at {speed_m_s:.1f} m/s: {Ac.shape[0]} compensator states")
    law = StateSpaceController(Ac, Bc, Cc, Dc, tuple(spec.sensors), dt_s=0.0)
    return law, lqg, red, cred


def _auto_in_law(case, spec, speeds, models, plant_kwargs, flutter_m_s, flutter_rad_s):
    """:func:`auto_design_points` for a spec that reaches :func:`lqg_law` unresolved, on
    design plants built from ``models`` (the design workflow resolves before, on its own)."""
    if not _needs_auto_points(spec):
        return spec, []
    sensor_plants = []
    for v, model in zip(speeds, models, strict=True):
        kw = {**plant_kwargs, "speed_m_s": float(v)}
        A, Bu, _, Cy, Dyu, *_ = design_plant(model.system, spec.sensors, **kw).matrices()
        sensor_plants.append((A, Bu, Cy, Dyu, float(model.dt_s)))
    limit_rad = plant_kwargs["max_deflection_rad"]
    return auto_design_points(
        case, spec, speeds, models, sensor_plants, flutter_m_s, flutter_rad_s, limit_rad
    )


def _needs_modes(points) -> bool:
    names = ("weighted_modes", "modal_energy_J", "noise_modes", "modal_noise_energy_J")
    return any(p is not None and any(p.is_auto(n) for n in names) for p in points)


def _bands(points, flutter_m_s) -> list:
    """Per point the speeds its compensator flies, ``[low, high)`` [m/s]."""
    edges = [None if p is None else p.band_edge(flutter_m_s) for p in points]
    lows = [0.0] + [e for e in edges[:-1] if e is not None]
    highs = [e for e in edges[:-1] if e is not None] + [math.inf]
    if len(lows) != len(points):  # a malformed list: lqg_law names the point
        return [(0.0, math.inf)] * len(points)
    return list(zip(lows, highs, strict=True))


def lqg_law(
    case,
    spec: LQGSpec,
    speeds,
    models,
    plant_kwargs: dict,
    flutter_m_s: float,
    *,
    flutter_frequency_rad_s: float | None = None,
    progress=None,
):
    """One LQG per design point on its own reduced plant, carried to continuous time
    (inverse Tustin); two or more points fly as :class:`~aeroservo.controllers.SpeedBands`.

    Parameters
    ----------
    case : WingCase
    spec : LQGSpec
    speeds : array_like, shape (n_speeds,)
        The design speeds [m/s]; each point is designed at the one nearest its own.
    models : list of LinearModel
        At those speeds.
    plant_kwargs : dict
        The spec's design-plant keywords.
    flutter_m_s : float
        Open-loop flutter speed [m/s] (the points' ratios).
    flutter_frequency_rad_s : float, optional
        Open-loop flutter frequency [rad/s]: names the flutter branch for the "auto" modal
        fields (default: the least damped pole at each speed).
    progress : ProgressCallback, optional
        ``progress("synthesis", done, n_points)``.

    Returns
    -------
    tuple
        ``(law, LQG result(s), reductions, controller reductions, notes)``: one result, or
        a list of one per point; per point its reduction and its controller reduction
        (None: the full compensator); notes on the compensators' orders.

    Examples
    --------
    >>> law, results, reds, creds, notes = lqg_law(  # doctest: +SKIP
    ...     case, spec, speeds, models, kw, 92.0)

    (Wing models: run by tests/design/test_workflow.py; the LQG on toy plants:
    tests/design/test_lqg.py.)
    """
    say = progress or (lambda stage, done, total: None)
    spec, auto_notes = _auto_in_law(
        case, spec, speeds, models, plant_kwargs, flutter_m_s, flutter_frequency_rad_s
    )
    points = spec.design_points()
    laws, results, reds, edges, creds = [], [], [], [], []
    modes = None
    if _needs_modes(points) or _is_relative(spec):
        from aeroservo.structure.modal import build_modal_model

        modal = build_modal_model(case)
        modes = open_loop_modes(modal, speeds, models, flutter_frequency_rad_s)
    spec, notes = resolve_wing_relative(case, spec, speeds, models, flutter_m_s, modes)
    notes = [*auto_notes, *notes]
    points = spec.design_points()
    say("synthesis", 0, len(points))
    for point, band in zip(points, _bands(points, flutter_m_s), strict=True):
        i = _point_index(point, speeds, flutter_m_s)
        law, lqg, red, cred = _point_law(
            case, spec, point, float(speeds[i]), models[i], plant_kwargs, notes, modes, band
        )
        laws.append(law)
        results.append(lqg)
        reds.append(red)
        creds.append(cred)
        if point is not None and point.band_edge(flutter_m_s) is not None:
            edges.append(point.band_edge(flutter_m_s))
        say("synthesis", len(laws), len(points))
    if len(laws) == 1:
        return laws[0], results[0], reds, creds, notes
    designed = [p.design_speed(flutter_m_s) for p in points]
    for k, edge in enumerate(edges):
        if not designed[k] < edge <= designed[k + 1]:
            raise CaseError(
                f"lqg_points[{k}]: band edge {edge:g} m/s must lie above its design speed "
                f"{designed[k]:g} m/s and at or below the next point's {designed[k + 1]:g} m/s"
            )
    return SpeedBands(tuple(laws), tuple(edges)), results, reds, creds, notes


def graph_distance(response_1, response_2):
    """Pointwise chordal distance of two single-input frequency responses, and the
    winding function of the nu-gap.

    The graph of a single-input response ``g`` (``p`` outputs) at one frequency is the line
    spanned by ``[g; 1]`` in ``C^(p+1)``; the distance is the sine of the angle between the
    two lines, ``sqrt(1 - |1 + g2^H g1|^2 / ((1 + |g1|^2)(1 + |g2|^2)))`` (for one output
    ``|g1 - g2| / sqrt((1 + |g1|^2)(1 + |g2|^2))``, Vinnicombe's chordal distance).

    Parameters
    ----------
    response_1, response_2 : array_like, shape (n_omega, p), complex

    Returns
    -------
    distance : ndarray, shape (n_omega,)
        In [0, 1].
    winding : ndarray, shape (n_omega,), complex
        ``1 + g2^H g1`` (``det(I + G2~ G1)`` for one input).

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.workflows.lqg_points import graph_distance
    >>> d, f = graph_distance([[np.tan(0.9)]], [[np.tan(0.2)]])   # two static gains
    >>> round(float(d[0]), 9), round(float(np.sin(0.7)), 9)   # sin of the angle between
    (0.644217687, 0.644217687)
    """
    g1 = np.atleast_2d(np.asarray(response_1, dtype=complex))
    g2 = np.atleast_2d(np.asarray(response_2, dtype=complex))
    inner = 1.0 + np.sum(np.conj(g2) * g1, axis=1)
    norms = (1.0 + np.sum(np.abs(g1) ** 2, axis=1)) * (1.0 + np.sum(np.abs(g2) ** 2, axis=1))
    return np.sqrt(np.clip(1.0 - np.abs(inner) ** 2 / norms, 0.0, 1.0)), inner


def nu_gap(response_1, response_2, unstable_1: int, unstable_2: int) -> float:
    """Vinnicombe's nu-gap of two single-input discrete systems from their responses on a
    frequency grid from 0 to the Nyquist frequency.

    ``delta_nu = max_omega`` :func:`graph_distance` when ``det(I + G2~ G1)`` does not vanish
    on the unit circle and ``wno det(I + G2~ G1) + eta(G1) - eta(G2) = 0`` (``eta``: poles
    outside the unit circle; ``wno``: Vinnicombe's winding number, the clockwise turns of
    ``1 + g2^H g1`` about 0 as ``omega`` goes once round the circle, twice the turns from 0 to
    Nyquist of a real system's conjugate-symmetric response); else 1.

    Parameters
    ----------
    response_1, response_2 : array_like, shape (n_omega, p), complex
        On an ascending grid starting at 0 and ending at the Nyquist frequency (or, for two
        sample times, the lower one: the grid is then taken to resolve both), fine enough
        that ``1 + g2^H g1`` turns less than ``pi`` between neighbours.
    unstable_1, unstable_2 : int
        The systems' poles outside the unit circle.

    Returns
    -------
    float
        In [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.workflows.lqg_points import nu_gap
    >>> g = np.full((3, 1), 2.0 + 0j)
    >>> nu_gap(g, g, 0, 0), nu_gap(g, g, 0, 1)   # equal; one unstable pole apart
    (0.0, 1.0)
    """
    distance, winding = graph_distance(response_1, response_2)
    if np.min(np.abs(winding)) < 1e-12:
        return 1.0
    turns = np.unwrap(np.angle(winding))
    wno = -round(float(turns[-1] - turns[0]) / math.pi)
    if wno + int(unstable_1) - int(unstable_2) != 0:
        return 1.0
    return float(np.max(distance))


def nu_gap_grid(pole_frequencies_rad_s, nyquist_rad_s: float, *, n_log: int = 1200):
    """The frequency grid the nu-gaps are taken on [rad/s]: 0, a logarithmic grid of
    ``n_log`` points from ``1e-4`` x Nyquist to Nyquist, and around each given pole
    frequency ``omega_p`` (with its damping ratio ``zeta_p``) the points
    ``omega_p (1 + k max(zeta_p, 1e-3))``, ``k`` in -3..3 by halves: a resonance's peak
    is sampled within its half-power width.

    Parameters
    ----------
    pole_frequencies_rad_s : iterable of (float, float)
        ``(natural frequency [rad/s], damping ratio)`` of the models' poles.
    nyquist_rad_s : float
    n_log : int, optional

    Returns
    -------
    ndarray
        Ascending, from 0 to ``nyquist_rad_s``.

    Examples
    --------
    >>> from aeroservo.workflows.lqg_points import nu_gap_grid
    >>> grid = nu_gap_grid([(20.0, 0.01)], 400.0, n_log=10)
    >>> float(grid[0]), float(grid[-1]), 20.0 in grid
    (0.0, 400.0, True)
    """
    nyquist = float(nyquist_rad_s)
    points = [np.zeros(1), np.geomspace(1e-4 * nyquist, nyquist, n_log)]
    k = np.arange(-3.0, 3.01, 0.5)
    for omega, zeta in pole_frequencies_rad_s:
        if math.isfinite(omega) and omega > 0:
            points.append(omega * (1.0 + k * max(abs(float(zeta)), 1e-3)))
    grid = np.unique(np.concatenate(points))
    return grid[(grid >= 0.0) & (grid <= nyquist)]


#: Largest nu-gaps closer than this are a tie in :func:`band_centre`: a compensator's
#: guaranteed margin over the band's farthest plant changes by less (the LQG's certified
#: margins, on the full-order loops, decide whether it holds; the nu-gap only picks the
#: model to design on).
NU_GAP_TIE = 0.01


def band_centre(nu_gaps, speeds_m_s, band_m_s) -> int:
    """The model that represents its band best: of the models whose speed lies in
    ``band_m_s = [low, high)``, the one whose largest nu-gap to the band's others is least.

    A compensator of generalised stability margin ``b`` designed on a plant stabilises every
    plant within nu-gap ``b`` of it (Vinnicombe), so the band's centre in the nu-gap is the
    design model that leaves the band's farthest plant the most margin. A tie (largest
    nu-gaps within :data:`NU_GAP_TIE` of the least; a band of one or two models, where each
    is as central; or a band whose lightly damped plants are all about 1 apart, as above
    flutter they can be) goes to the model nearest the band's dynamic-pressure centre
    ``sqrt((V_lo^2 + V_hi^2) / 2)``, ``V_lo`` its lowest model's speed, ``V_hi`` its upper
    edge (the last band: its highest model's speed): the aerodynamic stiffness and damping
    scale with the dynamic pressure.

    Parameters
    ----------
    nu_gaps : array_like, shape (n, n)
        Pairwise nu-gaps of the models (:func:`nu_gap`).
    speeds_m_s : array_like, shape (n,)
    band_m_s : (float, float)

    Returns
    -------
    int
        Index into ``speeds_m_s``.

    Raises
    ------
    CaseError
        No model in the band.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.workflows.lqg_points import band_centre
    >>> theta = np.array([0.1, 0.35, 0.6, 0.9])      # static gains tan(theta): the nu-gap
    >>> gaps = np.abs(np.sin(theta[:, None] - theta[None, :]))   # is |sin(dtheta)|
    >>> band_centre(gaps, [60.0, 70.0, 80.0, 90.0], (0.0, np.inf))
    2
    """
    speeds = np.asarray(speeds_m_s, dtype=float)
    low, high = band_m_s
    inside = np.flatnonzero((speeds >= low) & (speeds < high))
    if inside.size == 0:
        raise CaseError(
            f"lqg_points: no design speed in the band [{low:.1f}, {high:.1f}) m/s to choose an "
            "'auto' design speed from: widen speeds (min_flutter_ratio / max_flutter_ratio, "
            "count) or give the point's flutter_ratio"
        )
    gaps = np.asarray(nu_gaps, dtype=float)[np.ix_(inside, inside)]
    worst = np.max(gaps, axis=1)
    tied = inside[worst <= np.min(worst) + NU_GAP_TIE]
    v_lo = float(speeds[inside].min())
    v_hi = float(high) if math.isfinite(high) else float(speeds[inside].max())
    centre = math.sqrt(0.5 * (v_lo**2 + v_hi**2))
    return int(tied[np.argmin(np.abs(speeds[tied] - centre))])


def _needs_auto_points(spec) -> bool:
    points = spec.lqg_points or []
    return any(p.auto_speed or p.up_to_flutter_ratio == "auto" for p in points)


def _unstable_count(model, z=None) -> int:
    """Poles outside the unit circle of a wing model: its aeroelastic poles (``eigen``,
    upper half-plane or real; the wake, actuator and delay states decay by construction);
    ``z``: those poles when already computed."""
    z = np.asarray(model.eigen()[0] if z is None else z, dtype=complex)
    outside = np.abs(z) > 1.0
    return int(np.sum(np.where(np.abs(z.imag) > 1e-12, 2, 1)[outside]))


def _scaled_responses(sensor_plants, omega, input_scale, output_scales):
    """Each plant's command-to-sensors response on ``omega``, shape (n_omega, p), in units of
    the sensors' scales per ``input_scale`` of command."""
    from aeroservo.lti.frequency import plant_response

    out = []
    for A, B, C, D, dt_s in sensor_plants:
        g = plant_response(A, B, C, D, dt_s)(omega)[:, :, 0]
        out.append(g * (input_scale / np.asarray(output_scales, dtype=float)))
    return out


def _output_scales(modal, modes, spec, q_static):
    """The sensors' natural scales (:func:`sensor_scales`), else the stated sensor noise."""
    theta_rad = math.radians(spec.objective.max_tip_twist_deg)
    try:
        return sensor_scales(modal, modes, spec.sensors, q_static, theta_rad), "natural scales"
    except CaseError:
        if spec.sensor_noise_rms is None:
            raise
        return list(spec.sensor_noise_rms), "sensor noise rms"


def auto_design_points(
    case, spec, speeds, models, sensor_plants, flutter_m_s, flutter_rad_s, max_deflection_rad
):
    """The spec with its LQG points' ``"auto"`` speeds chosen from the open-loop models.

    - **Band edge** (``up_to_flutter_ratio = "auto"``): the open-loop flutter speed, where
      the flutter branch's damping crosses zero and the compensator's task changes: below
      it the open-loop wing is stable and the loop alleviates loads (the gust band's
      Dryden gust and moment weight), from it up the loop must hold the fluttering pair.
      (The other candidate, where the branch's damping crosses the flutter-branch
      requirement, lies below it: the gust band's law then would fly fewer speeds, while on
      luton1991 it meets the requirement up to the flutter speed itself: docs/design.md.)
    - **Design speed** (``flutter_ratio = "auto"``): of the spec's design speeds in the
      point's band, the one whose model is the band's centre in the nu-gap
      (:func:`band_centre`). The nu-gap is taken on the design plants' command-to-sensors
      channel (actuator and sensor delays included), the command in units of the aileron's
      deflection limit and each sensor in its natural scale (:func:`sensor_scales` at the
      lowest design speed's trim; the stated ``sensor_noise_rms`` for a sensor without one),
      so that the responses are of order one on any wing, on the grid of
      :func:`nu_gap_grid` up to the lowest Nyquist frequency of the band's models.

    Parameters
    ----------
    case : WingCase
    spec : LQGSpec
    speeds : array_like, shape (n_speeds,)
        The design speeds [m/s].
    models : list of LinearModel
        The open-loop models there (``eigen``, ``operating_point``).
    sensor_plants : list of tuple
        ``(A, B, C, D, dt_s)`` of each design plant's command-to-sensors channel.
    flutter_m_s : float
        The open-loop flutter speed [m/s].
    flutter_rad_s : float or None
        The open-loop flutter frequency [rad/s] (names the flutter mode, as in
        :func:`open_loop_modes`).
    max_deflection_rad : float
        The aileron's deflection limit [rad] (the command's scale).

    Returns
    -------
    spec : LQGSpec
        Every ``"auto"`` speed replaced by its value (``speed_m_s``, ``up_to_m_s``).
    notes : list of str
        What each resolved to, and from which nu-gaps.

    Examples
    --------
    >>> spec, notes = auto_design_points(  # doctest: +SKIP
    ...     case, spec, speeds, models, sensor_plants, 81.2, 19.2, math.radians(15.0))

    (On a synthetic family of known nu-gaps and on the luton1991 models:
    tests/workflows/test_lqg_points_auto.py.)
    """
    if not _needs_auto_points(spec):
        return spec, []
    v_f = float(flutter_m_s)
    speeds = np.asarray(speeds, dtype=float)
    points = list(spec.lqg_points)
    edges = [p.band_edge(v_f) for p in points]
    notes, update = [], [{} for _ in points]
    for k, p in enumerate(points):
        if p.up_to_flutter_ratio == "auto":
            update[k].update(up_to_m_s=edges[k], up_to_flutter_ratio=None)
            notes.append(
                f"LQG band edge {k} 'auto': {edges[k]:.1f} m/s, the open-loop flutter speed "
                "(below it load alleviation, from it up flutter suppression)"
            )
    lows = [0.0, *edges[:-1]]
    highs = [*edges[:-1], math.inf]
    auto = [k for k, p in enumerate(points) if p.auto_speed]
    if auto:
        need = sorted(
            {
                int(i)
                for k in auto
                for i in np.flatnonzero((speeds >= lows[k]) & (speeds < highs[k]))
            }
        )
        gaps, scaled_by = _nu_gaps(
            case, spec, speeds, models, sensor_plants, need, flutter_rad_s, max_deflection_rad
        )
        for k in auto:
            i = band_centre(gaps, speeds, (lows[k], highs[k]))
            update[k].update(speed_m_s=float(speeds[i]), flutter_ratio=None)
            inside = [j for j in need if lows[k] <= speeds[j] < highs[k]]
            said = ", ".join(f"{speeds[j]:.1f} m/s {np.max(gaps[j, inside]):.3f}" for j in inside)
            notes.append(
                f"LQG design point {k} 'auto': {speeds[i]:.1f} m/s ({speeds[i] / v_f:.3f} x "
                f"V_f), the nu-gap centre of its band [{lows[k]:.1f}, {highs[k]:.1f}) m/s "
                f"(largest nu-gap to the band's models, sensors in {scaled_by}: {said})"
            )
    resolved = [p.model_copy(update=u) if u else p for p, u in zip(points, update, strict=True)]
    return spec.model_copy(update={"lqg_points": resolved}), notes


def _nu_gaps(case, spec, speeds, models, sensor_plants, need, flutter_rad_s, limit_rad):
    """The pairwise nu-gaps of the models ``need`` (indices; 1 elsewhere) and what the
    sensors were scaled by (:func:`auto_design_points`)."""
    from aeroservo.structure.modal import build_modal_model

    modal = build_modal_model(case)
    modes = open_loop_modes(modal, speeds, models, flutter_rad_s)
    first = int(np.argmin(speeds))
    scales, scaled_by = _output_scales(
        modal, modes, spec, models[first].operating_point["q_static"]
    )
    poles, unstable = [], {}
    for i in need:
        z = np.asarray(models[i].eigen()[0], dtype=complex)
        s = np.log(z) / models[i].dt_s
        poles.extend(zip(np.abs(s), damping_ratio(s), strict=True))
        unstable[i] = _unstable_count(models[i], z)
    nyquist = min(math.pi / sensor_plants[i][4] for i in need) if need else math.pi
    omega = nu_gap_grid(poles, nyquist)
    chosen = [sensor_plants[i] for i in need]
    responses = dict(zip(need, _scaled_responses(chosen, omega, limit_rad, scales), strict=True))
    gaps = np.ones((speeds.size, speeds.size))
    for i in need:
        for j in need:
            pair = (responses[i], responses[j], unstable[i], unstable[j])
            gaps[i, j] = 0.0 if i == j else nu_gap(*pair)
    return gaps, scaled_by


def resolve_auto_points(case, spec, plants, open_loop):
    """:func:`auto_design_points` on the design workflow's stages (a no-op unless an LQG
    spec has an ``"auto"`` speed).

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    plants : DesignPlants
        The models and full-order design plants at the design speeds.
    open_loop : OpenLoopFlutter

    Returns
    -------
    (DesignSpec, list of str)
        The spec, its ``"auto"`` speeds resolved (the spec itself when it has none), and
        the notes of :func:`auto_design_points`.

    Examples
    --------
    >>> from aeroservo.design.spec import load_spec
    >>> from aeroservo.workflows.lqg_points import resolve_auto_points
    >>> spec = load_spec("velocity-multipoint")
    >>> resolve_auto_points(None, spec, None, None) == (spec, [])   # nothing to resolve
    True
    """
    if not isinstance(spec, LQGSpec) or not _needs_auto_points(spec):
        return spec, []
    sensor_plants = []
    for plant in plants.plants:
        A, Bu, _, Cy, Dyu, *_ = plant.matrices()
        sensor_plants.append((A, Bu, Cy, Dyu, plant.dt_s))
    return auto_design_points(
        case,
        spec,
        plants.speeds_m_s,
        plants.models,
        sensor_plants,
        open_loop.speed_m_s,
        open_loop.frequency_rad_s,
        plants.options.max_deflection_rad,
    )
