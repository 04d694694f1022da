r"""Discrete-time linear models of the coupled wing about a static equilibrium.

One sample is one UVLM step ``dt`` (the march's step). The model is linearised about the
static aeroelastic equilibrium ``q_s`` at a speed and angle of attack (or trimmed to a lift)
with the wake **geometry frozen** at its developed equilibrium shape: the wing is held at
``q_s`` and the free wake convected until the truncated wake is full (as the march's
``start="static"``), then the wake points are frozen.

States (deviations from the operating point)
    ``q`` (n_q, generalised coordinates [m, rad]) and ``qdot``; the wake ring circulations
    ``wake_r{r}_e{e}`` (n_rows x n_edge, youngest row first [m^2/s]); the bound ring
    circulations of the previous step ``bound_j{j}_i{i}`` (for dG/dt [m^2/s]), and with
    ``aero.circulation_rate = "bdf2"`` those of the step before ``bound2_j{j}_i{i}``
    (G_(k-2), for the second-order dG/dt); the aileron deflection of the previous step
    ``beta_prev_rad`` (absent without an aileron).
Inputs
    ``aileron_deflection_rad`` (trailing edge down; absent for a wing without an aileron),
    ``gust_velocity_m_s`` (uniform vertical gust); names from :mod:`aeroservo.signals`. The
    aileron rate is the backward difference ``(beta_k - beta_{k-1}) / dt``, exactly as the
    march forms it with an ideal actuator.
Outputs
    ``bending_velocity_m_s``, ``twist_rate_rad_s``, ``bending_acceleration_m_s2``,
    ``twist_acceleration_rad_s2`` (at 0.95 L, the march's sensor channels),
    ``tip_bending_m``, ``tip_twist_rad``, ``root_bending_moment_N_m``, ``CL``.

Construction (see docs/linear-models.md)
    At a step the bound circulation ``G`` solves the no-penetration system
    ``A(q) G = -(V + w + V_wake(q) Gamma_w - V_surf(q, qdot, beta, betadot)) . n(q)``, and
    the loads follow from ``G``, ``G_prev`` (and ``G_(k-2)`` under ``bdf2``) and
    ``Gamma_w``. With frozen wake geometry the circulation columns are formed exactly:
    ``dG/dGamma_w = -A^{-1} N_w`` from the normal influence matrix of the wake rings; the
    loads' derivatives with respect to the bound and wake circulations by one adjoint
    Biot-Savart pass for all outputs. The structural and aileron columns are central
    differences of the full UVLM solve (the geometric nonlinearity: normals and positions
    move with q); the rate and gust columns are exact (they change only the onset velocity).
    The stages are the functions of :mod:`aeroservo.linear.stages` and
    :mod:`aeroservo.linear.assembly`; the state matrix is kept sparse
    (:mod:`aeroservo.linear.state_matrix`), the dense ``control.StateSpace`` built on
    request (:attr:`LinearModel.system`).
    The wake update ``Gamma_w <- [G(owner); shift(Gamma_w)]`` is exact.

    The structure over one step is the exact solution of
    ``M qddot + D qdot + K_t q = Q(t)`` with the aerodynamic load split into its
    instantaneous part (linear in ``q, qdot`` through the solve at the same step, as in every
    Hamming evaluation) and the part from the step's aerodynamic state and inputs, which the
    march's multistep formulas interpolate between whole steps: here it is held by a
    first-order hold between steps k and k+1 (the aerodynamic state at k+1 is known at k;
    the input at k+1 is removed by the usual FOH state shift ``x~ = x - B1 u``, so the
    ``q``/``qdot`` states equal the coordinates only where the inputs are zero).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
from pathlib import Path

import control as ct
import numpy as np
import scipy.sparse

from aeroservo import signals
from aeroservo.aero.wake_far_field import kernel_summary
from aeroservo.errors import CaseError
from aeroservo.linear import stages
from aeroservo.linear.assembly import assemble, output_equation, step_maps
from aeroservo.linear.state_matrix import StateLayout, state_weights, structural_modes

__all__ = [
    "FD_TIP_STEP",
    "INPUT_NAMES",
    "NEAR_WAKE_CHORDS",
    "OUTPUT_NAMES",
    "LinearisationPoint",
    "deflection_input",
    "LinearModel",
    "linearize",
    "near_wake_rows_for",
]

INPUT_NAMES = (signals.AILERON_DEFLECTION, signals.GUST_VELOCITY)
OUTPUT_NAMES = (
    "bending_velocity_m_s",
    "twist_rate_rad_s",
    "bending_acceleration_m_s2",
    "twist_acceleration_rad_s2",
    "tip_bending_m",
    "tip_twist_rad",
    "root_bending_moment_N_m",
    "CL",
)

#: Central-difference step of the geometric (structural and aileron) columns, as a tip
#: motion: 1e-4 of the semi-span in bending, 1e-4 rad in twist and aileron. The lattice is
#: smooth in the geometry: truncation ~ step^2 relative (1e-8) and round-off ~ eps/step
#: (1e-12 relative); tests check two step sizes agree (docs/linear-models.md).
FD_TIP_STEP = 1.0e-4
#: Youngest wake rows whose positions follow the trailing edge's displacement at the step
#: they were shed (the rest of the wake geometry is frozen). With the whole geometry frozen
#: the shed rows stay where the equilibrium put them while the edge moves, which misses a
#: load proportional to the steady circulation times the edge displacement; measured against
#: the march (docs/linear-models.md): the rows of the first two root chords of wake remove
#: most of it (coarse mesh, 90 m/s: normalised RMS error 3 % -> 1 %).
NEAR_WAKE_CHORDS = 2.0


@contextlib.contextmanager
def _blas_single_thread():
    """Run OpenBLAS single-threaded inside the block (restored afterwards).

    The eigen-solver and the assembly make thousands of small BLAS calls; on a loaded
    2-core machine OpenBLAS's spinning worker threads made them 100-200x slower (measured:
    84 s instead of 0.4 s for the modes at 100 m/s). threadpoolctl is not a dependency, so
    the OpenBLAS copies loaded by numpy and scipy are found in /proc/self/maps and set through
    their C API; anything unexpected makes this a no-op.
    """
    saved = []
    try:
        import ctypes

        paths = set()
        with open("/proc/self/maps") as maps:
            for line in maps:
                part = line.split()
                if len(part) >= 6 and "openblas" in part[-1] and ".so" in part[-1]:
                    paths.add(part[-1])
        for path in sorted(paths):
            lib = ctypes.CDLL(path)
            for suffix in ("64_", "_64_", "", "_"):
                get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
                put = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    break
            else:
                get = getattr(lib, "openblas_get_num_threads", None)
                put = getattr(lib, "openblas_set_num_threads", None)
            if get is None or put is None:
                continue
            n = int(get())
            put(1)
            saved.append((put, n))
    except Exception:  # noqa: BLE001 - best effort; never fail the computation for this
        pass
    try:
        yield
    finally:
        for put, n in saved:
            try:
                put(n)
            except Exception:  # noqa: BLE001
                pass


class _UniformGust:
    """A uniform vertical gust whose velocity the linearisation sets [m/s]."""

    def __init__(self):
        self.w_m_s = 0.0

    def vertical_velocity_m_s(self, x_m, t_s):
        return np.full(np.shape(x_m), self.w_m_s, dtype=float)


class _NoProfile:
    """Stage profiler that does nothing (see ``benchmarks/linearize_scaling.py``)."""

    @contextlib.contextmanager
    def stage(self, name: str):
        yield


@dataclasses.dataclass(frozen=True)
class LinearisationPoint:
    """The point a model was linearised about, for checks against direct UVLM solves.

    Not saved with the model (:meth:`LinearModel.load` gives ``reference = None``).

    Attributes
    ----------
    system : AeroelasticSystem
        The system at the operating point (its gust is the linearisation's uniform gust).
    wake : WakeState
        The frozen developed wake with the reference circulations.
    kinematics : SurfaceKinematics
        The wing held at ``q_static``.
    solution : AeroSolution
        ``system.uvlm.solve(wake, kinematics, 0.0)``.
    gust : object
        The uniform gust the geometric columns set (zero here).
    influence : WakeInfluence
        Stage 3's record (frozen wake geometry, ``dG_dwake``).
    load_columns : LoadColumns
        Stage 4's record (the loads' circulation columns).
    step_maps : StepMaps or None
        The algebraic maps of one step (the aerodynamic part of the model, which
        :mod:`aeroservo.linear.perturbed` reuses for a structural change).
    labels : tuple or None
        ``(inputs, outputs, states, name)`` of the model.
    """

    system: object
    wake: object
    kinematics: object
    solution: object
    gust: object
    influence: object
    load_columns: object
    step_maps: object = None
    labels: tuple | None = None


class LinearModel:
    """A discrete-time linear model of the coupled wing (see the module notes).

    The state matrix is kept sparse (:attr:`state_matrix`); the dense
    ``control.StateSpace`` (:attr:`system`) is built on first use.

    Attributes
    ----------
    system : control.StateSpace
        ``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_k``, ``dt = dt_s``, named signals
        (built on first access: at fine lattices a dense A takes hundreds of MB).
    state_matrix : scipy.sparse.csr_array, shape (n_states, n_states)
        A, sparse.
    dt_s : float
        Sample time (one UVLM step) [s].
    layout : StateLayout
        Where each group of states sits.
    operating_point : dict
        ``speed_m_s``, ``alpha_rad``, ``q_static`` (list), ``CL``, ``lift_N``,
        ``tip_bending_m``, ``tip_twist_rad``, ``n_q``, ``labels``, ``n_wake_rows``,
        ``n_edge``, ``n_bound``, ``n_bound2``, ``aileron``, ``natural_frequencies_rad_s``,
        ``case_toml``.
    reference : LinearisationPoint or None
        The linearisation point (None for a model read from a file).
    """

    def __init__(self, system: ct.StateSpace | None, operating_point: dict, **parts):
        self.operating_point = dict(operating_point)
        op = self.operating_point
        self.layout = StateLayout(
            int(op["n_q"]),
            int(op["n_wake_rows"]),
            int(op["n_edge"]),
            int(op["n_bound"]),
            int(op.get("near_wake_rows", 0)),
            int(op.get("n_surfaces", 1 if op.get("aileron", True) else 0)),
            int(op.get("n_bound2", 0)),
        )
        self.reference = parts.get("reference")
        self._system = system
        if system is not None:
            self.dt_s = float(system.dt)
            self.state_matrix = scipy.sparse.csr_array(np.asarray(system.A))
            self._labels = None
        else:
            mats = parts["matrices"]
            self.dt_s = float(parts["dt_s"])
            self.state_matrix = mats.A
            self._matrices = mats
            self._labels = parts["labels"]

    @property
    def system(self) -> ct.StateSpace:
        """The dense ``control.StateSpace`` (built once, on first use)."""
        if self._system is None:
            m = self._matrices
            inputs, outputs, states, name = self._labels
            self._system = ct.ss(
                self.state_matrix.toarray(),
                m.B,
                m.C,
                m.D,
                self.dt_s,
                inputs=inputs,
                outputs=outputs,
                states=states,
                name=name,
            )
        return self._system

    @property
    def input_labels(self) -> list[str]:
        """Input names (``aileron_deflection_rad`` only where the wing has an aileron)."""
        return list(self._labels[0]) if self._system is None else list(self._system.input_labels)

    @property
    def n_states(self) -> int:
        return int(self.state_matrix.shape[0])

    @property
    def surface_names(self) -> list[str]:
        """The control surfaces, one deflection input each (``["aileron"]`` for the thesis)."""
        op = self.operating_point
        return list(op.get("surface_names", ["aileron"] if op.get("aileron", True) else []))

    def for_surface(self, surface: str) -> LinearModel:
        """The model with one surface's deflection as its only control input (the others held).

        The single-input design stages (synthesis, LQG, certificate) read the input
        ``aileron_deflection_rad``: the selected surface's column takes that name, the other
        surfaces' columns are dropped (their deflections held at zero); states, outputs and
        the gust are unchanged.

        Parameters
        ----------
        surface : str
            A name of :attr:`surface_names`.

        Returns
        -------
        LinearModel
        """
        names = self.surface_names
        if surface not in names:
            raise CaseError(f"control_surface = {surface!r} is not a surface; allowed: {names}")
        sys = self.system
        inputs = list(sys.input_labels)
        keep = [inputs.index(deflection_input(surface)), inputs.index(signals.GUST_VELOCITY)]
        single = ct.ss(
            sys.A,
            np.asarray(sys.B)[:, keep],
            sys.C,
            np.asarray(sys.D)[:, keep],
            sys.dt,
            inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
            outputs=list(sys.output_labels),
            states=list(sys.state_labels),
            name=sys.name,
        )
        out = copy.copy(self)
        out._system = single
        out.operating_point = {**self.operating_point, "control_surface": surface}
        return out

    @property
    def n_q(self) -> int:
        return self.layout.n_q

    def structural_slice(self) -> slice:
        """States ``q`` and ``qdot``."""
        return slice(0, self.layout.n_y)

    # ------------------------------------------------------------------ modes
    def state_weights(self) -> np.ndarray:
        """State weights making structural and circulation parts comparable, (n_states,)."""
        return state_weights(self.layout, self.operating_point)

    def eigen(self, n_modes: int | None = None):
        """The aeroelastic eigenvalues ``z`` and eigenvectors of the (structural) branches.

        The n_q modes of largest structural participation are found by shift-invert Arnoldi
        iterations about the in-vacuo frequencies on the sparse state matrix (the full
        spectrum also holds ~n_wake fast wake poles of no interest here;
        :mod:`aeroservo.linear.state_matrix`).

        Returns
        -------
        z : ndarray, shape (n_modes,), complex
            Discrete eigenvalues (upper half-plane or real), sorted by frequency.
        vectors : ndarray, shape (n_states, n_modes), complex
            Unit eigenvectors (true, unscaled states).
        participation : ndarray, shape (n_modes,)
            Structural share of the scaled eigenvector [0, 1].
        """
        omegas = self.operating_point["natural_frequencies_rad_s"]
        with _blas_single_thread():
            return structural_modes(
                self.state_matrix, self.layout, self.dt_s, omegas, self.state_weights(), n_modes
            )

    def aeroelastic_modes(self, n_modes: int | None = None) -> list[dict]:
        """Dominant aeroelastic modes, sorted by frequency.

        Returns
        -------
        list of dict
            ``frequency_rad_s`` (|s|), ``damping_ratio`` (-Re s/|s|), ``eigenvalue_z``
            (complex), ``eigenvalue_s`` (complex, ``ln z / dt`` [1/s]),
            ``growth_rate_1_s``, ``participation``.
        """
        z, _, part = self.eigen(n_modes)
        out = []
        for zi, pi in zip(z, part, strict=True):
            s = np.log(complex(zi)) / self.dt_s
            mag = abs(s)
            out.append(
                {
                    "frequency_rad_s": float(mag),
                    "damping_ratio": float(-s.real / mag) if mag > 0 else 1.0,
                    "eigenvalue_z": complex(zi),
                    "eigenvalue_s": complex(s),
                    "growth_rate_1_s": float(s.real),
                    "participation": float(pi),
                }
            )
        return out

    # ------------------------------------------------------------------ I/O
    def save(self, path) -> Path:
        """Write the model (``.npz``) with the operating point and case in its metadata."""
        from aeroservo.lti.statespace_io import save_statespace

        return save_statespace(path, self.system, {"linear_model": self.operating_point})

    @classmethod
    def load(cls, path) -> LinearModel:
        """Read a model written by :meth:`save`."""
        from aeroservo.lti.statespace_io import load_statespace

        loaded = load_statespace(path)
        op = loaded.metadata.get("linear_model")
        if op is None:
            raise CaseError(f"path = {str(path)!r}: not a model written by LinearModel.save")
        return cls(loaded.system, op)


# ---------------------------------------------------------------------- linearize
def _check_speed(speed_m_s):
    if (
        isinstance(speed_m_s, bool)
        or not isinstance(speed_m_s, (int, float, np.number))
        or not (math.isfinite(speed_m_s) and speed_m_s > 0)
    ):
        raise CaseError(f"speed_m_s = {speed_m_s!r}: must be a finite number > 0 [m/s]")


def near_wake_rows_for(system) -> int:
    """Default number of near-wake rows: those of :data:`NEAR_WAKE_CHORDS` root chords.

    The near wake is sized in travel, not in rows, so a short time step (the automatic step
    of a stiff wing, limited by Hamming's stability on its highest mode) gives more, shorter
    rows over the same length of wake instead of a model that refuses its own default. The
    rows are capped at the developed wake's length in :func:`linearize` (a wake shorter than
    the near wake follows the edge over its whole length).

    Parameters
    ----------
    system : AeroelasticSystem
        The system at the operating point (its speed and time step).

    Returns
    -------
    int
        ``ceil(NEAR_WAKE_CHORDS * c_root / (V dt))``, >= 1.
    """
    travel = system.speed_m_s * system.dt_s
    rows = math.ceil(NEAR_WAKE_CHORDS * system.planform.root_chord_m / travel - 1e-9)
    return max(int(rows), 1)


def linearize(
    case,
    *,
    speed_m_s: float,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    curvature: str | None = None,
    fd_tip_step: float = FD_TIP_STEP,
    near_wake_rows: int | None = None,
    static_solution=None,
    profiler=None,
) -> LinearModel:
    """Linear discrete-time model about the static equilibrium (see the module notes).

    Parameters
    ----------
    case : WingCase or str
        Case (or preset name / TOML path).
    speed_m_s : float
        Freestream speed [m/s].
    alpha_rad : float, optional
        Root angle of attack [rad]; the starting guess of the trim when ``trim_lift_N`` is
        given (default 2 deg).
    trim_lift_N : float, optional
        Trim alpha so that the static equilibrium carries this lift of the modelled wing [N].
    curvature : {"linear", "nonlinear"}, optional
        Overrides the case's structural curvature model.
    fd_tip_step : float
        Central-difference step of the geometric columns as a tip motion (fraction of the
        semi-span in bending, rad in twist and aileron) [-].
    near_wake_rows : int, optional
        Number of the youngest wake rows whose position follows the trailing-edge motion at
        their shedding (first order, prescribed convection); 0 freezes the whole wake
        geometry. Default: the rows of :data:`NEAR_WAKE_CHORDS` root chords of travel
        (:func:`near_wake_rows_for`; at most the developed wake's rows).
    static_solution : StaticSolution, optional
        Reuse an equilibrium already solved at this speed and angle (skips the static solve).
    profiler : object, optional
        With a method ``stage(name)`` returning a context manager, entered around each stage
        (``benchmarks/linearize_scaling.py`` times them).

    Returns
    -------
    LinearModel
        Without an aileron (``aileron.enabled = false``) the model has the gust as its only
        input and no ``beta_prev_rad`` state.
    """
    from aeroservo.config import load_case
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.coupled.trim import trim_alpha

    if isinstance(case, (str, Path)):
        case = load_case(str(case))
    _check_speed(speed_m_s)
    if not (isinstance(fd_tip_step, float) and 0 < fd_tip_step < 0.1):
        raise CaseError(f"fd_tip_step = {fd_tip_step!r}: must be a float in (0, 0.1)")
    prof = profiler if profiler is not None else _NoProfile()
    gust = _UniformGust()

    def make(alpha):
        return AeroelasticSystem(
            case,
            speed_m_s=float(speed_m_s),
            alpha_rad=float(alpha),
            gust=gust,
            curvature=curvature,
        )

    # OpenBLAS single-threaded from the static solve on: its Newton iterations factor many
    # small influence matrices, which threaded OpenBLAS made 5x slower (CPU time) on the
    # benchmark's 16 x 32 lattice, idle machine or not
    with prof.stage("static_equilibrium"), _blas_single_thread():
        if trim_lift_N is not None:
            if not (isinstance(trim_lift_N, (int, float)) and math.isfinite(trim_lift_N)):
                raise CaseError(f"trim_lift_N = {trim_lift_N!r}: must be a finite number [N]")
            a0 = math.radians(2.0) if alpha_rad is None else float(alpha_rad)
            alpha_rad, static = trim_alpha(make, float(trim_lift_N), alpha0_rad=a0)
            system = make(alpha_rad)
        else:
            if alpha_rad is None:
                raise CaseError("alpha_rad is required unless trim_lift_N is given [rad]")
            if not (isinstance(alpha_rad, (int, float)) and math.isfinite(alpha_rad)):
                raise CaseError(f"alpha_rad = {alpha_rad!r}: must be a finite number [rad]")
            system = make(alpha_rad)
            static = static_solution if static_solution is not None else solve_static(system)
    if system.uvlm.options.load_model != "filament":
        raise CaseError(
            f"load_model = {system.uvlm.options.load_model!r}: linearize supports 'filament'"
        )
    if near_wake_rows is None:
        near_wake_rows = near_wake_rows_for(system)
    elif isinstance(near_wake_rows, bool) or not (
        isinstance(near_wake_rows, int) and near_wake_rows >= 0
    ):
        raise CaseError(
            f"near_wake_rows = {near_wake_rows!r}: must be an integer >= 0 (default: the rows "
            f"of {NEAR_WAKE_CHORDS:g} root chords of travel, {near_wake_rows_for(system)} here)"
        )
    q_s = np.asarray(static.q, dtype=float)
    with _blas_single_thread():
        return _build(system, q_s, static, gust, fd_tip_step, near_wake_rows, prof)


def _build(system, q_s, static, gust, fd_tip_step, n_hist, prof) -> LinearModel:
    """Run stages 2-8 (:mod:`aeroservo.linear.stages`, :mod:`aeroservo.linear.assembly`)."""
    from aeroservo.config import case_to_toml

    with prof.stage("developed_wake"):
        developed = stages.developed_wake(system, q_s)
    with prof.stage("wake_influence"):
        infl = stages.wake_influence(system, developed, q_s)
    with prof.stage("circulation_columns"):
        loads = stages.load_columns(system, infl, q_s)
    n_hist = min(n_hist, infl.wake.n_rows)
    pf = system.planform
    layout = StateLayout(
        system.n_q,
        infl.wake.n_rows,
        system.uvlm.separation_edges.owner.size,
        pf.n_span * pf.n_chord,
        n_hist,
        pf.n_surfaces,
        pf.n_span * pf.n_chord if system.uvlm.options.circulation_rate == "bdf2" else 0,
    )
    with prof.stage("geometric_columns"):
        geo = stages.geometric_columns(system, infl, loads, q_s, gust, fd_tip_step)
        near = stages.near_wake_columns(system, infl, loads, q_s, n_hist, fd_tip_step)
    with prof.stage("output_equation"):
        maps = step_maps(layout, geo, near, loads, infl.dG_dwake, system.dt_s)
        Cz, Dz = output_equation(system, q_s, maps, layout)
    with prof.stage("assembly"):
        mats = assemble(system, q_s, maps, Cz, Dz, layout)
        labels = _labels(system, layout)
    V = system.speed_m_s
    nb = system.n_bending
    tip = system.tip
    op = {
        "speed_m_s": float(V),
        "alpha_rad": float(system.alpha_rad),
        "q_static": [float(v) for v in q_s],
        "CL": float(static.CL),
        "lift_N": float(static.lift_N),
        "tip_bending_m": float(static.tip_bending_m),
        "tip_twist_rad": float(static.tip_twist_rad),
        "CL_unsteady_reference": float(infl.solution.CL),
        "n_q": int(system.n_q),
        "n_bending": int(nb),
        "labels": list(system.model.labels),
        "n_wake_rows": int(layout.n_rows),
        "n_edge": int(layout.n_edge),
        "n_bound": int(layout.n_bound),
        "n_bound2": int(layout.n_bound2),
        "near_wake_rows": int(n_hist),
        "aileron": bool(layout.n_beta),
        "n_surfaces": int(layout.n_beta),
        "surface_names": list(pf.surface_names),
        "dt_s": float(system.dt_s),
        "root_chord_m": float(pf.root_chord_m),
        "tip_shapes": [float(v) for v in np.concatenate([tip.bending[0], tip.torsion[0]])],
        "natural_frequencies_rad_s": [float(v) for v in system.model.natural_frequencies_rad_s],
        "fd_tip_step": float(fd_tip_step),
        "input_shift_B1": mats.input_shift_B1.tolist(),
        "case_toml": case_to_toml(system.case),
    }
    # the kernel of the developed wake (the case's setting, resolved for this wake's size)
    op.update(kernel_summary(system.uvlm.far_field))
    reference = LinearisationPoint(
        system=system,
        wake=infl.wake,
        kinematics=infl.kinematics,
        solution=infl.solution,
        gust=gust,
        influence=infl,
        load_columns=loads,
        step_maps=maps,
        labels=labels,
    )
    return LinearModel(
        None, op, matrices=mats, dt_s=system.dt_s, labels=labels, reference=reference
    )


def deflection_input(surface: str) -> str:
    """The linear model's input name of a control surface's deflection.

    Examples
    --------
    >>> deflection_input("aileron")  # the one-surface name, signals.AILERON_DEFLECTION
    'aileron_deflection_rad'
    >>> deflection_input("flap")
    'flap_deflection_rad'
    """
    return f"{surface}_deflection_rad"


def _labels(system, layout: StateLayout):
    """(inputs, outputs, states, name) of the model."""
    pf = system.planform
    labels = list(system.model.labels)
    states = [f"q_{lab}" for lab in labels] + [f"qdot_{lab}" for lab in labels]
    states += [f"wake_r{r}_e{e}" for r in range(layout.n_rows) for e in range(layout.n_edge)]
    states += [f"bound_j{j}_i{i}" for j in range(pf.n_span) for i in range(pf.n_chord)]
    if layout.n_bound2:
        states += [f"bound2_j{j}_i{i}" for j in range(pf.n_span) for i in range(pf.n_chord)]
    names = pf.surface_names
    if len(names) == 1:
        states += ["beta_prev_rad"]
    else:
        states += [f"beta_prev_{name}_rad" for name in names]
    states += [f"load_prev_{lab}" for lab in labels]
    states += [f"q_hist{r + 1}_{lab}" for r in range(layout.n_hist) for lab in labels]
    inputs = [deflection_input(name) for name in names] + [signals.GUST_VELOCITY]
    name = f"aeroservo_linear_{system.speed_m_s:g}m_s".replace(".", "p")
    return inputs, list(OUTPUT_NAMES), states, name
