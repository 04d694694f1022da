r"""What one aileron can do against a slow gust: the quasi-static authority.

In a gust much slower than the wing's modes (the von Kármán field's energy lies below
``V / L``; at 0.8 x the flutter speed and ``L = 100 m`` that is ~0.7 rad/s against a first
bending mode near 10 rad/s), the wing follows its static aeroelastic response. With the
static gains of a wing model (``G(1)`` of the discrete model: ``C (I - A)^{-1} B + D``),
a steady gust ``w`` and a steady aileron deflection ``delta`` give

.. math::

    M = a_M \delta + g_M w, \qquad \theta = a_\theta \delta + g_\theta w

(``M`` the root bending moment, ``theta`` the tip twist). Cutting ``M`` by a fraction ``r``
needs ``delta = -r (g_M / a_M) w`` and leaves the twist ``(g_theta - r c) w`` with
``c = g_M a_theta / a_M``. The twist does not rise for ``0 <= r <= 2 g_theta / c`` when
``g_theta / c > 0``, and rises for every ``r > 0`` otherwise -- a limit of the surface, not of
the controller: no law, however designed, alleviates the slow part of the root bending
moment without the twist this formula gives. The design report states it beside the gust
requirements (docs/design.md, "Gust alleviation").

What the aileron can do to one mode: the modal authority. For a discrete design plant
``x+ = A x + B_u u``, ``y = C_y x + D_yu u`` and a static gain row ``u = K y``, an open-loop
eigenvalue ``z`` (right and left eigenvectors ``v``, ``w``) moves to first order by

.. math::

    \delta z = \sum_j K_j \frac{(w^H B_u)(C_{y,j} v)}{w^H v}, \qquad
    \delta s = \delta z / (z\,\Delta t)

so ``r_j = ds/dK_j`` [1/s per unit gain] is the authority of the aileron through sensor ``j``
on that mode: its magnitude how far a unit gain moves the pole, its phase which way (180 deg:
a positive gain moves it straight to the left, more damping; +-90 deg: only its frequency
moves, the sensor sees the mode in the wrong phase). Within ``|K_j| <= b_j`` the pole moves
left by at most ``sum_j b_j |Re r_j|`` to first order: when a damping requirement needs more
than that, no gain of the box meets it (:func:`explain_shortfalls` says so per requirement).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "ModalAuthority",
    "QuasiStaticAuthority",
    "design_verdict",
    "explain_shortfalls",
    "modal_authority",
    "quasi_static_authority",
]


@dataclasses.dataclass(frozen=True)
class QuasiStaticAuthority:
    """Static gains of the root bending moment and the tip twist (SI).

    Attributes
    ----------
    speed_m_s : float
    rbm_per_rad, rbm_per_gust : float
        Root bending moment per aileron deflection [N m/rad] and per gust [N m/(m/s)].
    twist_per_rad, twist_per_gust : float
        Tip twist per aileron deflection [rad/rad] and per gust [rad/(m/s)].
    """

    speed_m_s: float
    rbm_per_rad: float
    rbm_per_gust: float
    twist_per_rad: float
    twist_per_gust: float

    def aileron_per_gust(self, reduction: float) -> float:
        """Steady deflection per unit gust that cuts the root bending moment by
        ``reduction`` (0.2: 20 %) [rad/(m/s)].

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> round(auth.aileron_per_gust(0.2), 6)   # 0.2 x 800 / 40000
        0.004
        """
        return -reduction * self.rbm_per_gust / self.rbm_per_rad

    def twist_ratio(self, reduction: float) -> float:
        """Steady tip twist with that deflection / without it (1: no rise).

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> round(auth.twist_ratio(0.2), 3)   # (0.002 + 0.05 x 0.004) / 0.002
        1.1
        """
        twist = self.twist_per_gust + self.twist_per_rad * self.aileron_per_gust(reduction)
        return abs(twist) / abs(self.twist_per_gust)

    @property
    def max_reduction_without_twist_rise(self) -> float:
        """The largest root-bending-moment cut that leaves the steady twist no larger
        (0: every cut raises it).

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> auth.max_reduction_without_twist_rise   # both twist with the same sign: none
        0.0
        """
        c = self.rbm_per_gust * self.twist_per_rad / self.rbm_per_rad
        ratio = self.twist_per_gust / c if c != 0.0 else math.inf
        return min(1.0, 2.0 * ratio) if ratio > 0 else 0.0

    def to_json(self, reduction: float = 0.2) -> dict:
        """The gains and what a ``reduction`` cut costs, JSON-compatible.

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> round(auth.to_json()["twist_ratio"], 3)
        1.1
        """
        return {
            **dataclasses.asdict(self),
            "reduction": reduction,
            "aileron_per_gust_rad_per_m_s": self.aileron_per_gust(reduction),
            "twist_ratio": self.twist_ratio(reduction),
            "max_reduction_without_twist_rise": self.max_reduction_without_twist_rise,
        }


def quasi_static_authority(system, speed_m_s: float = math.nan) -> QuasiStaticAuthority:
    """The static gains of a discrete wing model (see the module notes).

    Parameters
    ----------
    system : control.StateSpace
        Discrete wing model with inputs ``aileron_deflection_rad`` and ``gust_velocity_m_s``
        and outputs ``root_bending_moment_N_m`` and ``tip_twist_rad`` (a ``LinearModel``'s
        ``system``).
    speed_m_s : float
        Its speed, recorded [m/s].

    Returns
    -------
    QuasiStaticAuthority

    Examples
    --------
    A static toy model (no states): a 1 m/s gust adds 800 N m and 0.002 rad, a radian of
    aileron takes off 40000 N m and adds 0.05 rad. A 20 % cut needs 0.004 rad per m/s
    and raises the twist by 10 %.

    >>> import control as ct
    >>> from aeroservo.design.authority import quasi_static_authority
    >>> wing = ct.ss([], [], [], [[-40000.0, 800.0], [0.05, 0.002]], 0.005,
    ...              inputs=["aileron_deflection_rad", "gust_velocity_m_s"],
    ...              outputs=["root_bending_moment_N_m", "tip_twist_rad"])
    >>> auth = quasi_static_authority(wing, 80.0)
    >>> round(auth.aileron_per_gust(0.2), 6), round(auth.twist_ratio(0.2), 3)
    (0.004, 1.1)
    """
    inputs, outputs = list(system.input_labels), list(system.output_labels)
    for name, names, what in (
        (signals.AILERON_DEFLECTION, inputs, "input"),
        (signals.GUST_VELOCITY, inputs, "input"),
        (signals.ROOT_BENDING_MOMENT, outputs, "output"),
        (signals.TIP_TWIST, outputs, "output"),
    ):
        if name not in names:
            raise CaseError(f"quasi-static authority: the model has no {what} {name!r}")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (system.A, system.B, system.C, system.D))
    n = A.shape[0]
    try:
        x = np.linalg.solve(np.eye(n) - A, B)
    except np.linalg.LinAlgError:
        raise CaseError(
            "quasi-static authority: I - A is singular (static divergence at this speed)"
        ) from None
    G = C @ x + D
    ia, ig = inputs.index(signals.AILERON_DEFLECTION), inputs.index(signals.GUST_VELOCITY)
    im, it = outputs.index(signals.ROOT_BENDING_MOMENT), outputs.index(signals.TIP_TWIST)
    return QuasiStaticAuthority(
        speed_m_s=float(speed_m_s),
        rbm_per_rad=float(G[im, ia]),
        rbm_per_gust=float(G[im, ig]),
        twist_per_rad=float(G[it, ia]),
        twist_per_gust=float(G[it, ig]),
    )


@dataclasses.dataclass(frozen=True)
class ModalAuthority:
    """First-order authority of the aileron on one open-loop mode of a design plant (SI).

    Attributes
    ----------
    speed_m_s : float
    pole_s : complex
        The open-loop pole ``ln z / dt`` [1/s].
    sensors : tuple of str
    sensitivity_1_s : ndarray, complex, shape (n_sensors,)
        ``ds / dK_j`` per sensor [1/s per (rad of aileron per sensor unit)] (module notes).
    """

    speed_m_s: float
    pole_s: complex
    sensors: tuple
    sensitivity_1_s: np.ndarray

    @property
    def phase_deg(self) -> np.ndarray:
        """Direction of each sensor's pole shift per positive gain [deg] (180: leftwards).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> ModalAuthority(80.0, -1 + 20j, ("twist_rate_rad_s",), np.array([-1.5 + 0j])).phase_deg
        array([180.])
        """
        return np.degrees(np.angle(self.sensitivity_1_s)) % 360.0

    def max_left_shift_1_s(self, gain_bounds) -> float:
        """The largest first-order leftward shift of the pole within ``|K_j| <= b_j`` [1/s].

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> auth = ModalAuthority(80.0, -1 + 20j, ("a", "b"), np.array([-1.5 + 0j, 2j]))
        >>> round(auth.max_left_shift_1_s([0.2, 0.5]), 9)   # the second only turns the pole
        0.3
        """
        bounds = np.asarray(gain_bounds, dtype=float)
        return float(np.sum(bounds * np.abs(self.sensitivity_1_s.real)))

    def needed_left_shift_1_s(self, damping_ratio: float) -> float:
        """How far left the pole must move (at its frequency) to reach ``damping_ratio``
        [1/s] (0 or less: it already has it).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> auth = ModalAuthority(80.0, 1 + 20j, ("a",), np.array([-1.5 + 0j]))
        >>> round(auth.needed_left_shift_1_s(0.05), 4)   # to Re s = -0.05 x 20 / sqrt(1 - 0.05^2)
        2.0013
        """
        w = abs(self.pole_s.imag)
        target = -damping_ratio * w / math.sqrt(1.0 - damping_ratio**2)
        return float(self.pole_s.real - target)

    def describe(self, gain_bounds=None, damping_ratio: float | None = None) -> str:
        """One line: the mode, each sensor's authority and phase, and (with bounds and a
        damping ratio) whether the gain box can reach it to first order.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> auth = ModalAuthority(80.0, 1 + 20j, ("twist_rate_rad_s",), np.array([-1.5 + 0j]))
        >>> print(auth.describe([0.5], 0.05))  # doctest: +NORMALIZE_WHITESPACE
        mode 20 rad/s (zeta -0.0499) at 80 m/s: aileron authority |ds/dK| 1.5 1/s at 180 deg
        via twist_rate_rad_s; zeta 0.05 needs 2 1/s leftwards, the gain bounds give at most
        0.75 1/s (first order: beyond the aileron's reach inside the gain bounds)
        """
        zeta = -self.pole_s.real / max(abs(self.pole_s), 1e-300)
        parts = ", ".join(
            f"{abs(r):.3g} 1/s at {ph:.0f} deg via {name}"
            for r, ph, name in zip(self.sensitivity_1_s, self.phase_deg, self.sensors, strict=True)
        )
        line = (
            f"mode {abs(self.pole_s.imag):.3g} rad/s (zeta {zeta:.3g}) at {self.speed_m_s:g} m/s: "
            f"aileron authority |ds/dK| {parts}"
        )
        if gain_bounds is not None and damping_ratio is not None:
            need = self.needed_left_shift_1_s(damping_ratio)
            have = self.max_left_shift_1_s(gain_bounds)
            verdict = (
                "within the aileron's reach: the synthesis fell short, not the surface"
                if have >= need
                else "beyond the aileron's reach inside the gain bounds"
            )
            line += (
                f"; zeta {damping_ratio:g} needs {need:.3g} 1/s leftwards, the gain bounds give "
                f"at most {have:.3g} 1/s (first order: {verdict})"
            )
        return line


def modal_authority(plant, pole_s: complex) -> ModalAuthority:
    """The aileron's first-order authority on the open-loop mode of ``plant`` nearest
    ``pole_s`` (see the module notes).

    Parameters
    ----------
    plant : DesignPlant
        A design plant (:func:`aeroservo.design.plant.design_plant`): the aileron command
        in, the sensors out.
    pole_s : complex
        Where to look [1/s]: the open-loop pole nearest it is taken.

    Returns
    -------
    ModalAuthority

    Examples
    --------
    The toy wing's torsion mode: ``theta'' + 1.2 theta' + 400 theta = -3 delta`` with
    ``delta = K theta'`` has ``Re s = -(1.2 + 3 K) / 2``, so ``ds/dK = -1.5`` 1/s per s; the
    plant's actuator and one-step delay turn it by a few degrees.

    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.authority import modal_authority
    >>> auth = modal_authority(torsion_mode_plant(), -0.6 + 20j)
    >>> round(float(abs(auth.sensitivity_1_s[0])), 1), bool(150 < auth.phase_deg[0] < 210)
    (1.5, True)
    """
    A, Bu, _, Cy, _, _, _, _, _ = plant.matrices()
    z, W, V = scipy.linalg.eig(A, left=True, right=True)
    with np.errstate(divide="ignore", invalid="ignore"):  # delay states: z = 0, s = -inf
        s = np.log(z.astype(complex)) / plant.dt_s
    s = np.where(np.isfinite(s), s, -np.inf)
    k = int(np.argmin(np.abs(s - complex(pole_s))))
    v, w = V[:, k], W[:, k]
    dz = (w.conj() @ Bu[:, 0]) * (Cy @ v) / (w.conj() @ v)
    return ModalAuthority(
        speed_m_s=float(plant.speed_m_s),
        pole_s=complex(s[k]),
        sensors=tuple(plant.sensors),
        sensitivity_1_s=np.asarray(dz / (z[k] * plant.dt_s), dtype=complex),
    )


#: Which certificate is worst for a requirement (the smallest value, the spectral radius the
#: largest), by the row's name.
_WORST_BY = (
    ("flutter_branch", lambda c: c.flutter_branch_damping_ratio),
    ("min_damping", lambda c: c.min_damping_ratio),
    ("all design speeds stable", lambda c: -c.spectral_radius),
    ("gain_margin", lambda c: c.gain_margin_db),
    ("phase_margin", lambda c: abs(c.phase_margin_deg)),
)


def _finite(poles) -> np.ndarray:
    poles = np.asarray(poles, dtype=complex)
    return poles[np.isfinite(poles) & (np.abs(poles) > 0)]


def _worst_pole(name: str, certificates):
    """``(certificate, pole s)`` where the requirement ``name`` is worst, or None: the
    flutter branch's pole, the fastest-growing pole for stability, else the least damped
    aeroelastic pole (margins: the mode the loop crosses near is the lightly damped one)."""
    key = next((k for prefix, k in _WORST_BY if name.startswith(prefix)), None)
    if key is None:
        return None
    c = min(certificates, key=key)
    if name.startswith("all design speeds stable"):
        z = np.asarray(c.eigenvalues_z, dtype=complex)
        z = z[np.argmax(np.abs(z))]
        return c, complex(np.log(z) / c.dt_s)
    poles = _finite(c.aeroelastic_s)
    if not poles.size:
        return None
    if name.startswith("flutter_branch") and math.isfinite(c.flutter_branch_frequency_rad_s):
        k = int(np.argmin(np.abs(np.abs(poles) - c.flutter_branch_frequency_rad_s)))
        return c, complex(poles[k])
    return c, complex(poles[int(np.argmin(-poles.real / np.abs(poles)))])


def _slowest_mode(row, certificates, plants) -> str:
    """``"; <authority line>"`` of the slowest closed-loop pole at the row's
    ``worst_speed_m_s`` (a synthesis that found no feasible start), else ``""``."""
    speed = row.get("worst_speed_m_s")
    at = [k for k, c in enumerate(certificates) if speed is not None and c.speed_m_s == speed]
    if not at:
        return ""
    cert = certificates[at[0]]
    z = np.asarray(cert.eigenvalues_z, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(z[np.abs(z) > 0]) / cert.dt_s
    pole = complex(s[np.argmax(s.real)])
    auth = modal_authority(plants[at[0]], pole)
    return f"; slowest pole there {pole:.3g} 1/s, " + auth.describe()


def explain_shortfalls(requirements, certificates, plants, gain_bounds=None) -> list[str]:
    """Why each failed requirement failed, as far as the aileron can say: one line per
    failed row (``requirements`` as the design gives them), naming the requirement, the
    worst speed and the aileron's modal authority and phase on the worst mode there
    (:func:`modal_authority` on the full-order design plant of that speed).

    Parameters
    ----------
    requirements : list of dict
        ``name``, ``required``, ``measured``, ``passed`` (and optionally ``reason``).
    certificates : list of Certificate
        One per design speed, the same order as ``plants``.
    plants : list of DesignPlant
        The full-order design plants.
    gain_bounds : sequence of float, optional
        A static law's box (SI): the line then says whether it can reach the damping.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.authority import explain_shortfalls
    >>> cert = SimpleNamespace(speed_m_s=80.0, min_damping_ratio=0.01,
    ...                        aeroelastic_s=np.array([-0.2 + 20j, -0.2 - 20j]))
    >>> row = {"name": "min_damping_ratio", "required": 0.05, "measured": 0.01, "passed": False}
    >>> explain_shortfalls([row], [cert], [torsion_mode_plant()], [0.2])[0][:60]
    'min_damping_ratio: required 0.05, measured 0.01 (worst at 80'
    """
    lines = []
    for row in requirements:
        if row["passed"]:
            continue
        measured = row["measured"]
        shown = f"{measured:.6g}" if isinstance(measured, (int, float)) else str(measured)
        head = f"{row['name']}: required {row['required']:g}, measured {shown}"
        if row.get("reason"):
            lines.append(f"{head}: {row['reason']}" + _slowest_mode(row, certificates, plants))
            continue
        worst = _worst_pole(row["name"], certificates) if certificates else None
        if worst is None:
            lines.append(head)
            continue
        cert, pole = worst
        plant = plants[[c is cert for c in certificates].index(True)]
        # the damping rows: how far the mode must move; the other rows: authority and phase
        zeta = row["required"] if "damping" in row["name"] else None
        auth = modal_authority(plant, pole)
        lines.append(
            f"{head} (worst at {cert.speed_m_s:g} m/s, closed-loop pole {pole:.3g} 1/s); "
            + auth.describe(gain_bounds, zeta)
        )
    return lines


def design_verdict(requirements, reasons=()) -> str:
    """``PASS``, or ``FAIL`` with every failed requirement and why (one line each).

    Examples
    --------
    >>> from aeroservo.design.authority import design_verdict
    >>> design_verdict([{"name": "gain_margin_db", "passed": True}])
    'PASS'
    >>> rows = [{"name": "gain_margin_db", "passed": False}]
    >>> print(design_verdict(rows, ["gain_margin_db: why"]))
    FAIL (gain_margin_db)
      gain_margin_db: why
    """
    failed = [r["name"] for r in requirements if not r["passed"]]
    if not failed:
        return "PASS"
    return "\n".join([f"FAIL ({', '.join(failed)})", *(f"  {line}" for line in reasons)])
