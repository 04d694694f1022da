r"""A linear model of a structurally perturbed wing from a nominal model's aerodynamics.

A Monte Carlo sample that changes only the structure (EI, GJ, mass, inertia, CG offset,
structural damping) or the air density needs no new linearisation: the aerodynamic part of
the model — the bound and wake influence, the wake shift, the loads' derivatives with respect
to the circulations and to the wing's generalised coordinates (:class:`StepMaps`) — depends on
the lattice, the mode shapes, the operating point's geometry, the speed and the step, and the
mode shapes are the closed-form cantilever functions of the span (thesis A.20, A.36), the
same for every stiffness and mass (for a non-uniform or perturbed wing they are its
Rayleigh-Ritz basis). So a sample costs a structural re-assembly: the perturbed wing's mass,
stiffness and damping matrices, its sensor and root-moment inertia rows, and the exact step of
the structure with the quadratic load hold (:func:`aeroservo.linear.assembly.assemble`).

The air density scales every load (Kutta-Joukowski and the unsteady term are linear in
``rho``), so a density change multiplies the load maps (``CP``, ``DP``) by
``rho / rho_nominal``; the circulation maps do not change.

What is approximated: the aerodynamic derivatives are those at the **nominal** static
equilibrium ``q_s`` (and the nominal trim angle). A perturbed wing trimmed to the same lift
deflects and twists a little differently, which moves the lattice's geometry (normals and
positions) by that difference; the full re-linearisation of the perturbed case includes it.
The difference is second order in the geometry (the loads' derivatives change with the
deflection, not at first order with the stiffness), and ``tests/verify/test_uncertainty.py``
measures it against the full re-linearisation of the perturbed case. The time step is the
nominal model's (a stiffer wing whose highest mode would move the automatic step is held at
the nominal step: the model is the exact discretisation at that step).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from aeroservo.config import case_to_dict, case_to_toml, with_overrides
from aeroservo.errors import CaseError
from aeroservo.linear.assembly import StepMaps, assemble, output_equation
from aeroservo.linear.linearize import LinearModel

__all__ = ["AeroPart", "aero_part", "reassemble", "structural_difference"]

#: Case fields a structural re-assembly may change (everything else must equal the nominal).
STRUCTURAL_FIELDS = ("sections", "structure.damping_ratio", "flight.air_density_kg_m3", "name")


@dataclasses.dataclass(frozen=True, eq=False)
class AeroPart:
    """The aerodynamic part of a linear model (what a structural change leaves as it is).

    Attributes
    ----------
    step_maps : StepMaps
        ``G_k`` and the load functional from the state and inputs at the nominal point.
    operating_point : dict
        The nominal model's operating point (speed, trim angle, ``q_static``, layout sizes).
    labels : tuple
        ``(inputs, outputs, states, name)``.
    dt_s : float
        The step [s].
    case : WingCase
        The nominal case.
    layout : StateLayout
        Where each group of states sits.
    """

    step_maps: StepMaps
    operating_point: dict
    labels: tuple
    dt_s: float
    case: object
    layout: object

    @property
    def speed_m_s(self) -> float:
        """Speed of the model [m/s]."""
        return float(self.operating_point["speed_m_s"])


def aero_part(model: LinearModel) -> AeroPart:
    """The aerodynamic part of a freshly linearised model (its ``reference`` keeps it).

    Parameters
    ----------
    model : LinearModel
        From :func:`aeroservo.linear.linearize` in this process (a model read from a file
        has no reference).

    Returns
    -------
    AeroPart
    """
    ref = model.reference
    if ref is None or getattr(ref, "step_maps", None) is None:
        raise CaseError(
            "model.reference = None: the aerodynamic part needs a model linearised in this "
            "process (LinearModel.load keeps no reference)"
        )
    return AeroPart(
        step_maps=ref.step_maps,
        operating_point=dict(model.operating_point),
        labels=ref.labels,
        dt_s=float(model.dt_s),
        case=ref.system.case,
        layout=model.layout,
    )


def _flatten(data: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and name != "sections":
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def structural_difference(nominal, perturbed) -> list[str]:
    """Case fields in which ``perturbed`` differs from ``nominal`` outside
    :data:`STRUCTURAL_FIELDS` (empty: a structural re-assembly is exact in its aerodynamics).

    Parameters
    ----------
    nominal, perturbed : WingCase

    Returns
    -------
    list of str
        Dotted field names.
    """
    a, b = _flatten(case_to_dict(nominal)), _flatten(case_to_dict(perturbed))
    keys = sorted(set(a) | set(b))
    return [k for k in keys if k not in STRUCTURAL_FIELDS and a.get(k) != b.get(k)]


def _system(part: AeroPart, case):
    from aeroservo.coupled.system import AeroelasticSystem

    op = part.operating_point
    system = AeroelasticSystem(case, speed_m_s=part.speed_m_s, alpha_rad=float(op["alpha_rad"]))
    if system.dt_s != part.dt_s:
        pinned = with_overrides(case, [f"discretisation.time_step_s={part.dt_s!r}"])
        system = AeroelasticSystem(
            pinned, speed_m_s=part.speed_m_s, alpha_rad=float(op["alpha_rad"])
        )
    return system


def reassemble(part: AeroPart, case) -> LinearModel:
    """The linear model of ``case`` (a structural perturbation of the nominal) at the
    nominal point, from the nominal aerodynamics (see the module notes).

    Parameters
    ----------
    part : AeroPart
        :func:`aero_part` of the nominal model.
    case : WingCase
        The perturbed wing: it may differ from the nominal only in
        :data:`STRUCTURAL_FIELDS` (sections, structural damping, air density).

    Returns
    -------
    LinearModel
        Same states, inputs and outputs as the nominal; ``operating_point`` with the
        perturbed wing's natural frequencies and case, ``structural_reuse = True``;
        ``reference = None``.

    Raises
    ------
    CaseError
        The case differs in a field the aerodynamics depend on.
    """
    changed = structural_difference(part.case, case)
    if changed:
        raise CaseError(
            f"case fields {changed} differ from the nominal: a structural re-assembly may "
            f"change only {list(STRUCTURAL_FIELDS)}; linearise the case instead"
        )
    system = _system(part, case)
    op = part.operating_point
    rho_ratio = case.flight.air_density_kg_m3 / part.case.flight.air_density_kg_m3
    m = part.step_maps
    maps = StepMaps(CG=m.CG, DG=m.DG, CP=rho_ratio * m.CP, DP=rho_ratio * m.DP)
    n_q = int(op["n_q"])
    q_s = np.asarray(op["q_static"], dtype=float)
    if q_s.size != n_q:
        raise CaseError(f"operating_point.q_static has {q_s.size} entries; expected {n_q}")
    layout = part.layout
    Cz, Dz = output_equation(system, q_s, maps, layout)
    mats = assemble(system, q_s, maps, Cz, Dz, layout)
    new_op = dict(op)
    new_op.update(
        natural_frequencies_rad_s=[float(v) for v in system.model.natural_frequencies_rad_s],
        input_shift_B1=mats.input_shift_B1.tolist(),
        case_toml=case_to_toml(case),
        structural_reuse=True,
    )
    return LinearModel(None, new_op, matrices=mats, dt_s=part.dt_s, labels=part.labels)
