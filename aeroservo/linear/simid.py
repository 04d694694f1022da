r"""System identification from the nonlinear simulator's own responses (ERA).

The coupled march (:func:`aeroservo.coupled.simulate`) is started from the static equilibrium
and excited by

- **released initial conditions**: a tip twist through the first torsion mode and a tip
  deflection through the first bending mode, the wing then left free;
- **an aileron pulse**: the deflection ``beta`` is one sample of amplitude ``a`` at step
  ``k_0`` and zero otherwise (a prescribed input given to the march's controller hook, see
  :class:`PrescribedAileron`).

Each excitation is run twice, with ``+a`` and ``-a``, and the half difference
``(y(+a) - y(-a)) / 2`` is kept: the equilibrium (and any slow drift of it) and every
even-order nonlinear term cancel, so what remains is the linear response plus terms of order
``a^3``.

After the march's start (Taylor formulas for the first three steps, thesis eq. 4.32), every
step is the same linear map of the Hamming history and the wake: the data are samples of one
discrete system ``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_k``, sample time the
march's ``dt``. The pulse response gives its Markov parameters ``Y_0 = D``,
``Y_k = C A^{k-1} B``; a release from the state ``x_s`` reached at step ``s`` gives
``y_{s+k} = C A^k x_s``, i.e. a further "input column" ``b = x_s``. All columns are stacked
into one block Hankel matrix and realised by ERA (:func:`aeroservo.lti.identification.era`),
after scaling every output and every column to unit RMS (so that a root bending moment in
N m and a tip twist in rad weigh alike); the scales are put back into ``B``, ``C``, ``D``.

Order
-----
The order is the number of Hankel singular values above ``sv_tol`` times the largest
(default ``1e-3``). On the thesis wing the singular values fall by three decades over about
ten states and then flatten into a floor at ``2-4e-5`` (the cubic remainder of the
differencing, wake-geometry effects and round-off); the threshold sits a factor 25-50 above
that floor, and the dominant eigenvalues do not change (to 1e-4 in damping ratio) for orders
between 8 and 30. The gap rule of :func:`~aeroservo.lti.identification.choose_order`
picks 3 here (the flutter pair and the overdamped bending root), which biases the flutter
mode's damping by about 1e-3; it is available as ``order_method="gap"``.

Dominant modes
--------------
With ``A = V \Lambda V^{-1}``, the share of mode ``i`` in the (scaled) Markov sequence over the
record of ``N`` samples is ``p_i = ||C v_i|| \, ||w_i^T B|| \sum_{k<N} |\lambda_i|^k``
(``w_i^T`` the rows of ``V^{-1}``); modes with ``p_i`` at least ``dominant_fraction`` of the
largest are the dominant ones.

References
----------
.. [1] J.-N. Juang, R. S. Pappa, "An eigensystem realization algorithm for modal parameter
   identification and model reduction", J. Guidance 8(5), 620-627, 1985.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import control as ct
import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError
from aeroservo.lti.identification import ORDER_METHODS, choose_order, era
from aeroservo.lti.tracking import damping_ratio, discrete_to_continuous

__all__ = [
    "DEFAULT_OUTPUTS",
    "EXCITATIONS",
    "IdentifiedMode",
    "PrescribedAileron",
    "SimIdResult",
    "SimIdSettings",
    "identify_from_responses",
    "identify_from_simulator",
    "identified_modes",
]

#: Outputs identified by default: name in the march dataset -> (output label, unit factor).
#: ``tip_bending_pct`` is turned back into metres with the semi-span.
DEFAULT_OUTPUTS = (
    "tip_bending_m",
    "tip_twist_rad",
    "bending_velocity_m_s",
    "twist_rate_rad_s",
    "CL",
    "root_bending_moment_N_m",
)

#: Excitations: name -> kind ("release" starts from a disturbed state, "pulse" is an input).
EXCITATIONS = {"tip_twist": "release", "tip_bending": "release", "aileron_pulse": "pulse"}

#: Steps produced by the march's start (Taylor formulas, thesis eq. 4.32) before Hamming's
#: recursion takes over: the data are samples of one linear map only from this step on.
_START_STEPS = 4


@dataclasses.dataclass(frozen=True)
class PrescribedAileron:
    """A prescribed aileron command ``beta(t)`` for the march's controller hook.

    The march calls ``command_rad(readings)`` at every right-hand-side evaluation; this one
    ignores the sensors and returns ``values_rad[k]`` at ``t = k dt`` (zero outside the
    sequence). It has the attributes the march writes into its dataset's ``control``
    attribute (``g1_rad_per_m_s = g2_s = 0``: no feedback).

    Parameters
    ----------
    dt_s : float
        Sample time of the sequence, the march's step [s].
    values_rad : tuple of float
        Command at steps 0, 1, 2, ... [rad] (trailing edge down positive).
    """

    dt_s: float
    values_rad: tuple
    g1_rad_per_m_s: float = 0.0
    g2_s: float = 0.0
    on_time_s: float = 0.0
    #: With several surfaces: the commanded surface's index and the number of surfaces
    #: (the command is then a vector, zero on the others).
    surface_index: int = 0
    n_surfaces: int = 1

    @classmethod
    def pulse(
        cls, dt_s: float, step: int, amplitude_rad: float, surface_index: int = 0, n_surfaces=1
    ) -> PrescribedAileron:
        """One sample of ``amplitude_rad`` at ``step``, zero elsewhere (on one surface)."""
        values = [0.0] * (int(step) + 1)
        values[int(step)] = float(amplitude_rad)
        return cls(float(dt_s), tuple(values), surface_index=surface_index, n_surfaces=n_surfaces)

    def command_rad(self, readings):
        """Command [rad] at ``readings.t_s`` (the step nearest to it); a vector for several."""
        k = int(round(readings.t_s / self.dt_s))
        value = self.values_rad[k] if 0 <= k < len(self.values_rad) else 0.0
        if self.n_surfaces <= 1:
            return value
        out = np.zeros(self.n_surfaces)
        out[self.surface_index] = value
        return out


def _surface_pulse(name: str) -> bool:
    """Whether an excitation name is a surface's pulse (``<surface>_pulse``)."""
    stem = str(name)[: -len("_pulse")]
    return str(name).endswith("_pulse") and stem[:1].isalpha() and stem.replace("_", "").isalnum()


def _pulse_on(planform, name: str, dt_s: float, settings, sign: float) -> PrescribedAileron:
    """The prescribed pulse of excitation ``<surface>_pulse`` on the planform's surfaces."""
    surface = name[: -len("_pulse")]
    names = list(planform.surface_names)
    amplitude = sign * settings.aileron_pulse_rad
    if len(names) <= 1 and name == "aileron_pulse":
        return PrescribedAileron.pulse(dt_s, settings.pulse_step, amplitude)
    if surface not in names:
        raise CaseError(
            f"excitations: {name!r} names no surface of the case; allowed: "
            f"{[f'{n}_pulse' for n in names]}"
        )
    if len(names) == 1:
        return PrescribedAileron.pulse(dt_s, settings.pulse_step, amplitude)
    return PrescribedAileron.pulse(
        dt_s, settings.pulse_step, amplitude, names.index(surface), len(names)
    )


@dataclasses.dataclass(frozen=True)
class SimIdSettings:
    """How to excite the simulator and realise the model.

    Attributes
    ----------
    duration_s : float
        Length of every run after the release [s]; it must hold several periods of the
        slowest mode of interest (2 s: about six periods of the first torsion mode).
    excitations : tuple of str
        Any of :data:`EXCITATIONS`, or ``<surface>_pulse`` for a surface of a case with
        several (``aileron_pulse`` is the surface named ``aileron``); each pulse is an input
        ``<surface>_deflection_rad`` (``aileron_deflection_rad`` for the one surface).
    tip_twist_rad : float
        Tip twist of the twist release [rad] (first torsion mode).
    tip_bending_m : float
        Tip deflection of the bending release [m] (first bending mode).
    aileron_pulse_rad : float
        Amplitude of the aileron pulse [rad]; the ideal actuator's rate limit allows at most
        ``max_rate * dt`` in one step.
    pulse_step : int
        Step of the pulse, at least 4 (after the march's start).
    outputs : tuple of str
        Output channels (see :data:`DEFAULT_OUTPUTS`; any per-step variable of the march
        dataset, ``tip_bending_m`` derived from ``tip_bending_pct``).
    order : int or None
        Model order; chosen from the Hankel singular values when None.
    order_method : {"threshold", "gap", "energy"}
        ``"threshold"``: number of singular values above ``sv_tol`` times the largest; the
        others as :func:`aeroservo.lti.identification.choose_order`.
    sv_tol : float
        Threshold of the ``"threshold"`` rule (see the module notes for the value).
    max_order : int
        Largest order any rule may choose.
    dominant_fraction : float
        Least participation, relative to the largest, of a dominant mode.
    symmetric : bool
        Run every excitation with ``+a`` and ``-a`` and keep the half difference (True), or
        subtract one unexcited run (False: fewer runs, quadratic terms kept).
    """

    duration_s: float = 2.0
    excitations: tuple = ("tip_twist", "tip_bending", "aileron_pulse")
    tip_twist_rad: float = math.radians(0.2)
    tip_bending_m: float = 0.05
    aileron_pulse_rad: float = math.radians(0.2)
    pulse_step: int = 5
    outputs: tuple = DEFAULT_OUTPUTS
    order: int | None = None
    order_method: str = "threshold"
    sv_tol: float = 1e-3
    max_order: int = 40
    dominant_fraction: float = 0.05
    symmetric: bool = True

    def __post_init__(self):
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise CaseError(f"duration_s = {self.duration_s!r}: must be a finite number > 0 s")
        if not self.excitations:
            raise CaseError(f"excitations = (): choose one or more of {sorted(EXCITATIONS)}")
        for name in self.excitations:
            if name not in EXCITATIONS and not _surface_pulse(name):
                raise CaseError(
                    f"excitations: {name!r} is not known; choose from {sorted(EXCITATIONS)}"
                )
        for name in ("tip_twist_rad", "tip_bending_m", "aileron_pulse_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise CaseError(f"{name} = {value!r}: must be a finite number > 0")
        if not (isinstance(self.pulse_step, int) and self.pulse_step >= _START_STEPS):
            raise CaseError(
                f"pulse_step = {self.pulse_step!r}: must be an integer >= {_START_STEPS} "
                "(after the march's Taylor start)"
            )
        if not self.outputs:
            raise CaseError("outputs = (): give at least one output channel")
        if self.order is not None and not (isinstance(self.order, int) and self.order >= 1):
            raise CaseError(f"order = {self.order!r}: must be an integer >= 1 or None")
        if self.order_method not in ORDER_METHODS:
            raise CaseError(
                f"order_method = {self.order_method!r}: choose from {list(ORDER_METHODS)}"
            )
        if not (0 < self.sv_tol < 1):
            raise CaseError(f"sv_tol = {self.sv_tol!r}: must be in (0, 1)")
        if not (isinstance(self.max_order, int) and self.max_order >= 1):
            raise CaseError(f"max_order = {self.max_order!r}: must be an integer >= 1")
        if not (0 < self.dominant_fraction <= 1):
            raise CaseError(f"dominant_fraction = {self.dominant_fraction!r}: must be in (0, 1]")

    def amplitude(self, excitation: str) -> float:
        """Amplitude of an excitation in its own unit (rad or m)."""
        return {
            "tip_twist": self.tip_twist_rad,
            "tip_bending": self.tip_bending_m,
            "aileron_pulse": self.aileron_pulse_rad,
        }.get(excitation, self.aileron_pulse_rad)  # every surface's pulse


@dataclasses.dataclass(frozen=True)
class IdentifiedMode:
    """One eigenvalue (or conjugate pair, the member with ``Im s >= 0``) of an identified model.

    Attributes
    ----------
    frequency_rad_s : float
        Natural frequency ``|s|`` [rad/s].
    damping_ratio : float
        ``-Re(s) / |s|`` (positive: decaying) [-].
    eigenvalue_s : complex
        ``s = ln(z) / dt`` [1/s].
    eigenvalue_z : complex
        Discrete eigenvalue [-].
    participation : float
        Share in the identified responses relative to the largest one (see module notes) [-].
    """

    frequency_rad_s: float
    damping_ratio: float
    eigenvalue_s: complex
    eigenvalue_z: complex
    participation: float

    @property
    def oscillatory(self) -> bool:
        """Whether the mode is a complex pair (not a real root)."""
        return abs(self.eigenvalue_z.imag) > 1e-12 * max(1.0, abs(self.eigenvalue_z))

    def as_dict(self) -> dict:
        """Plain values for JSON."""
        return {
            "frequency_rad_s": self.frequency_rad_s,
            "damping_ratio": self.damping_ratio,
            "eigenvalue_real_1_s": self.eigenvalue_s.real,
            "eigenvalue_imag_rad_s": self.eigenvalue_s.imag,
            "participation": self.participation,
        }


@dataclasses.dataclass(frozen=True)
class SimIdResult:
    """A model identified from simulator responses.

    Attributes
    ----------
    system : control.StateSpace
        Identified discrete model, ``dt`` = the march's step. Outputs as ``outputs``; one
        input per excitation: ``aileron_deflection_rad`` (a true input, with
        ``D``), a release column ``release_<name>`` has as ``B`` the identified state of the
        release, per unit amplitude (per rad of tip twist, per m of tip deflection), ``D = 0``.
    singular_values : ndarray, shape (n_sv,)
        Hankel singular values (scaled data), decreasing.
    order : int
        Chosen order.
    modes : list of IdentifiedMode
        All modes, sorted by frequency.
    dominant_modes : list of IdentifiedMode
        Modes with participation >= ``dominant_fraction``, sorted by frequency.
    responses : ndarray, shape (n_samples, n_outputs, n_excitations)
        The linear responses used (half differences, per unit amplitude), from the release or
        the pulse step on.
    dt_s : float
        Sample time [s].
    outputs : tuple of str
    excitations : tuple of str
    speed_m_s, alpha_rad : float
        Operating point.
    n_runs : int
        Marches run.
    wall_s : float
        Wall time of the marches and the realisation [s].
    """

    system: ct.StateSpace
    singular_values: np.ndarray
    order: int
    modes: list
    dominant_modes: list
    responses: np.ndarray
    dt_s: float
    outputs: tuple
    excitations: tuple
    speed_m_s: float = math.nan
    alpha_rad: float = math.nan
    n_runs: int = 0
    wall_s: float = math.nan

    def mode_near(self, frequency_rad_s: float, oscillatory: bool = True) -> IdentifiedMode:
        """The dominant mode (oscillatory by default) nearest in frequency to a value."""
        pool = [m for m in self.dominant_modes if m.oscillatory or not oscillatory]
        if not pool:
            raise CaseError("no dominant mode of that kind was identified")
        return min(pool, key=lambda m: abs(m.frequency_rad_s - frequency_rad_s))


def identified_modes(sys: ct.StateSpace, n_samples: int) -> list[IdentifiedMode]:
    """Modes of a discrete model with their participation over ``n_samples`` samples.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete model (numeric ``dt``).
    n_samples : int
        Length of the record the participation is summed over.

    Returns
    -------
    list of IdentifiedMode
        One entry per real eigenvalue and per conjugate pair, sorted by frequency.
    """
    if not (isinstance(sys, ct.StateSpace) and ct.isdtime(sys, strict=True)) or sys.dt is True:
        raise CaseError("sys must be a discrete control.StateSpace with a numeric dt")
    dt = float(sys.dt)
    A, B, C = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C))
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    radius = np.abs(lam)
    with np.errstate(divide="ignore", invalid="ignore"):
        series = np.where(
            np.isclose(radius, 1.0), float(n_samples), (1 - radius**n_samples) / (1 - radius)
        )
    weight = np.linalg.norm(C @ V, axis=0) * np.linalg.norm(W @ B, axis=1) * series
    weight = weight / np.max(weight)
    s = discrete_to_continuous(lam, dt)
    negative_real = (np.abs(lam.imag) <= 1e-12 * np.maximum(1.0, radius)) & (lam.real < 0)
    s = np.where(negative_real, s.real + 1j * math.pi / dt, s)
    keep = (s.imag >= 0) | negative_real
    freq = np.abs(s)
    zeta = damping_ratio(s)
    modes = [
        IdentifiedMode(
            float(freq[i]), float(zeta[i]), complex(s[i]), complex(lam[i]), float(weight[i])
        )
        for i in np.flatnonzero(keep)
    ]
    return sorted(modes, key=lambda m: m.frequency_rad_s)


def _order(sv: np.ndarray, settings: SimIdSettings, limit: int) -> int:
    limit = max(1, min(limit, settings.max_order, sv.size - 1))
    if settings.order is not None:
        if settings.order > sv.size:
            raise CaseError(f"order = {settings.order}: at most {sv.size} for this data")
        return settings.order
    return choose_order(sv, settings.order_method, max_order=limit, sv_tol=settings.sv_tol)


def identify_from_responses(
    responses,
    dt_s: float,
    *,
    pulse_columns=(),
    feedthrough=None,
    settings: SimIdSettings | None = None,
    output_labels=None,
    input_labels=None,
) -> SimIdResult:
    """ERA on stacked free and pulse responses (the realisation step, on arrays).

    Parameters
    ----------
    responses : array_like, shape (n_samples, n_outputs, n_columns)
        Column ``j``: a free response ``C A^k b_j`` (``k = 0, 1, ...``), or for a pulse
        column the pulse response from the step after the pulse, ``C A^k B_j``.
    dt_s : float
        Sample time [s].
    pulse_columns : sequence of int
        Columns that are pulse responses of a true input.
    feedthrough : array_like, shape (n_outputs, n_columns), optional
        ``D`` (the response at the pulse step for pulse columns, zero for free ones).
    settings : SimIdSettings, optional
        Order rule and dominant-mode threshold.
    output_labels, input_labels : sequence of str, optional

    Returns
    -------
    SimIdResult
        Model, singular values, order and modes (operating point fields left NaN).
    """
    settings = settings or SimIdSettings()
    Y = np.asarray(responses, dtype=float)
    if Y.ndim != 3 or Y.shape[0] < 4:
        raise CaseError(
            f"responses has shape {Y.shape}; (n_samples >= 4, n_outputs, n_columns) is required"
        )
    if not np.all(np.isfinite(Y)):
        raise CaseError("responses contain non-finite values (a run diverged?)")
    n, p, m = Y.shape
    D = np.zeros((p, m)) if feedthrough is None else np.asarray(feedthrough, dtype=float)
    if D.shape != (p, m):
        raise CaseError(f"feedthrough has shape {D.shape}; ({p}, {m}) is required")
    out_scale = np.sqrt(np.mean(Y**2, axis=(0, 2)))
    out_scale[out_scale == 0] = 1.0
    Ys = Y / out_scale[None, :, None]
    col_scale = np.sqrt(np.mean(Ys**2, axis=(0, 1)))
    col_scale[col_scale == 0] = 1.0
    Ys = Ys / col_scale[None, None, :]
    markov = np.concatenate([np.zeros((1, p, m)), Ys])
    # Order 1 only to obtain the singular values of the Hankel matrix ERA builds.
    sv = era(markov, 1, dt_s).singular_values
    order = _order(sv, settings, sv.size - 1)
    realised = era(markov, order, dt_s)
    A = np.asarray(realised.system.A)
    B = np.asarray(realised.system.B) * col_scale[None, :]
    C = np.asarray(realised.system.C) * out_scale[:, None]
    labels_out = list(output_labels) if output_labels is not None else [f"y[{i}]" for i in range(p)]
    labels_in = list(input_labels) if input_labels is not None else [f"u[{j}]" for j in range(m)]
    system = ct.ss(
        A,
        B,
        C,
        D,
        dt_s,
        inputs=labels_in,
        outputs=labels_out,
        states=[f"x_id[{i}]" for i in range(order)],
        name="simid",
    )
    modes = identified_modes(
        ct.ss(A, B / col_scale[None, :], C / out_scale[:, None], np.zeros((p, m)), dt_s), n
    )
    dominant = [mode for mode in modes if mode.participation >= settings.dominant_fraction]
    return SimIdResult(
        system=system,
        singular_values=sv,
        order=order,
        modes=modes,
        dominant_modes=dominant,
        responses=Y,
        dt_s=float(dt_s),
        outputs=tuple(labels_out),
        excitations=tuple(labels_in),
    )


def _channels(dataset, outputs, semispan_m: float) -> np.ndarray:
    columns = []
    for name in outputs:
        if name == "tip_bending_m":
            columns.append(dataset["tip_bending_pct"].values * semispan_m / 100.0)
        elif name in dataset.data_vars and dataset[name].dims == ("time",):
            columns.append(dataset[name].values)
        else:
            allowed = ["tip_bending_m"] + sorted(
                v for v in dataset.data_vars if dataset[v].dims == ("time",)
            )
            raise CaseError(f"output {name!r} is not a march channel; choose from {allowed}")
    return np.column_stack(columns)


def identify_from_simulator(
    case,
    *,
    speed_m_s: float,
    alpha_rad: float,
    settings: SimIdSettings | None = None,
    curvature: str | None = None,
    progress: Callable[[int, int, int, int], None] | None = None,
) -> SimIdResult:
    """Identify a discrete linear model about the static equilibrium from the nonlinear march.

    Parameters
    ----------
    case, speed_m_s, alpha_rad, curvature
        The flight condition marched, as for :class:`~aeroservo.coupled.AeroelasticSystem`.
    settings : SimIdSettings, optional
        Excitations, their sizes and the record length (default: ``SimIdSettings()``).
    progress : callable, optional
        ``progress(run, n_runs, step, n_steps)`` during the marches.

    Returns
    -------
    SimIdResult
        The identified model (``dt`` = the march's step) with its dominant modes.

    Raises
    ------
    CaseError
        Bad settings, or a run that stopped early (the excitation is too large or the wing
        diverges at this condition).

    Examples
    --------
    >>> import math, aeroservo as asv
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> result = asv.identify_from_simulator(
    ...     case, speed_m_s=100.0, alpha_rad=math.radians(1.2))  # doctest: +SKIP
    >>> result.system.nstates  # doctest: +SKIP
    """
    from aeroservo.coupled import AeroelasticSystem, Disturbance, MarchSettings, simulate

    settings = settings or SimIdSettings()
    t_start = time.perf_counter()
    system = AeroelasticSystem(case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, curvature=curvature)
    dt = system.dt_s
    n_steps = max(int(round(settings.duration_s / dt)), 4 * _START_STEPS) + settings.pulse_step
    signs = (1.0, -1.0) if settings.symmetric else (1.0,)
    plan = [(name, sign) for name in settings.excitations for sign in signs]
    if not settings.symmetric:
        plan.append((None, 0.0))
    n_runs = len(plan)
    runs = {}
    for index, (name, sign) in enumerate(plan):
        disturbance, controller = Disturbance(), None
        if name == "tip_twist":
            disturbance = Disturbance(tip_twist_rad=sign * settings.tip_twist_rad)
        elif name == "tip_bending":
            disturbance = Disturbance(tip_bending_m=sign * settings.tip_bending_m)
        elif name is not None and _surface_pulse(name):
            controller = _pulse_on(system.planform, name, dt, settings, sign)
        march = MarchSettings(
            n_steps=n_steps,
            disturbance=disturbance,
            controller=controller,
            max_tip_twist_rad=math.radians(30.0),
        )
        report = None
        if progress is not None:

            def report(k, total, _i=index):
                progress(_i, n_runs, k, total)

        result = simulate(system, march, progress=report)
        if not result.completed:
            raise CaseError(
                f"identification run {name or 'reference'} ({sign:+g} x amplitude) stopped "
                f"early: {result.stop_reason}; lower the amplitude or the duration"
            )
        runs[(name, sign)] = _channels(result.dataset, settings.outputs, case.geometry.semispan_m)
    # Samples n_steps + 1; a pulse column starts after the pulse step, a release column at
    # the end of the march's start: keep the same length for all.
    n_samples = n_steps - settings.pulse_step
    columns, feedthrough, labels = [], [], []
    for name in settings.excitations:
        amplitude = settings.amplitude(name)
        if settings.symmetric:
            linear = 0.5 * (runs[(name, 1.0)] - runs[(name, -1.0)]) / amplitude
        else:
            linear = (runs[(name, 1.0)] - runs[(None, 0.0)]) / amplitude
        if _surface_pulse(name):
            k0 = settings.pulse_step
            feedthrough.append(linear[k0])
            columns.append(linear[k0 + 1 : k0 + 1 + n_samples])
            several = system.planform.n_surfaces > 1
            surface = name[: -len("_pulse")]
            labels.append(f"{surface}_deflection_rad" if several else signals.AILERON_DEFLECTION)
        else:
            feedthrough.append(np.zeros(linear.shape[1]))
            columns.append(linear[_START_STEPS : _START_STEPS + n_samples])
            labels.append(f"release_{name}")
    responses = np.stack(columns, axis=2)
    identified = identify_from_responses(
        responses,
        dt,
        feedthrough=np.column_stack(feedthrough),
        settings=settings,
        output_labels=settings.outputs,
        input_labels=labels,
    )
    return dataclasses.replace(
        identified,
        speed_m_s=float(speed_m_s),
        alpha_rad=float(alpha_rad),
        n_runs=n_runs,
        wall_s=time.perf_counter() - t_start,
    )
