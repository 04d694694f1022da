r"""Declared parametric uncertainty of a wing and its loop, and reproducible samples of it.

An :class:`UncertaintyDeclaration` names, for each uncertain parameter, a distribution
(:class:`Distribution`: uniform on a range, or normal with a mean and sigma) and one seed for
the whole draw. The parameters (:data:`PARAMETERS`):

- structural: ``bending_stiffness_factor`` (EI x), ``torsion_stiffness_factor`` (GJ x),
  ``mass_factor`` (mass *and* inertia per length x: the section scaled as a whole),
  ``inertia_factor`` (inertia per length x, on top), ``cg_offset_shift_m`` (added to the CG
  offset aft of the elastic axis [m]), ``air_density_factor`` (rho x);
- the loop: ``actuator_lag_s`` (a first-order actuator's time constant [s], 0 ideal),
  ``actuator_delay_steps`` and ``sensor_delay_steps`` (whole steps of the march added to the
  loop, uniform over the integers of the range), ``sensor_noise_factor`` (x the sensor noise
  RMS: recorded with each sample for the nonlinear check; a linear certificate does not
  depend on noise).

The documented default set (issue 20): stiffnesses +-10 %, mass +-5 %, actuator lag 0-20 ms,
sensor delay 0-1 step (:meth:`UncertaintyDeclaration.default`).

Sampling is a Latin hypercube by default (``scipy.stats.qmc.LatinHypercube`` with the seed:
each parameter's range cut into ``n`` equal-probability strata, one sample in each), or plain
pseudo-random draws (``sampling = "random"``, ``numpy.random.default_rng(seed)``); either way
the same seed gives the same samples. A normal distribution is sampled by its inverse CDF; its
box for the worst-case search is the mean +- 3 sigma.

TOML form (``load_uncertainty``)::

    seed = 20
    sampling = "latin-hypercube"
    [parameters]
    bending_stiffness_factor = { distribution = "uniform", low = 0.9, high = 1.1 }
    mass_factor = { distribution = "normal", mean = 1.0, sigma = 0.02 }
    sensor_delay_steps = { distribution = "uniform", low = 0, high = 1 }
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np

from aeroservo.config import case_from_dict, case_to_dict
from aeroservo.errors import CaseError

__all__ = [
    "INTEGER_PARAMETERS",
    "PARAMETERS",
    "STRUCTURAL_PARAMETERS",
    "Distribution",
    "UncertaintyDeclaration",
    "UncertaintyError",
    "load_uncertainty",
    "perturbed_case",
]

#: Every parameter a declaration may name, with its meaning and unit.
PARAMETERS = {
    "bending_stiffness_factor": "EI x factor [-]",
    "torsion_stiffness_factor": "GJ x factor [-]",
    "mass_factor": "mass and inertia per length x factor [-]",
    "inertia_factor": "inertia per length x factor [-]",
    "cg_offset_shift_m": "CG offset aft of the elastic axis + shift [m]",
    "air_density_factor": "air density x factor [-]",
    "actuator_lag_s": "first-order actuator time constant [s]",
    "actuator_delay_steps": "extra command delay [steps]",
    "sensor_delay_steps": "extra sensor delay [steps]",
    "sensor_noise_factor": "sensor noise RMS x factor [-]",
}
#: Parameters that change only the wing's structure or the air density: a sample varying
#: only these reuses the nominal model's aerodynamics (:mod:`aeroservo.linear.perturbed`).
STRUCTURAL_PARAMETERS = frozenset(
    {
        "bending_stiffness_factor",
        "torsion_stiffness_factor",
        "mass_factor",
        "inertia_factor",
        "cg_offset_shift_m",
        "air_density_factor",
    }
)
#: Parameters that take whole numbers (uniform over the integers of the range).
INTEGER_PARAMETERS = frozenset({"actuator_delay_steps", "sensor_delay_steps"})
_FACTORS = frozenset(k for k in PARAMETERS if k.endswith("_factor"))
_NON_NEGATIVE = frozenset({"actuator_lag_s"}) | INTEGER_PARAMETERS
SAMPLINGS = ("latin-hypercube", "random")


class UncertaintyError(CaseError):
    """An uncertainty declaration that is not valid (one line: field, value, allowed)."""


def _number(field: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UncertaintyError(f"{field} = {value!r}: must be a finite number")
    return float(value)


@dataclasses.dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``uniform`` on ``[low, high]`` or ``normal(mean, sigma)``.

    Examples
    --------
    >>> from aeroservo.verify.uncertainty import Distribution
    >>> Distribution("uniform", low=0.9, high=1.1).value(0.5)
    1.0
    >>> Distribution("normal", mean=1.0, sigma=0.1).box()
    (0.7, 1.3)
    """

    kind: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    sigma: float = math.nan

    def __post_init__(self):
        if self.kind == "uniform":
            if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
                raise UncertaintyError(
                    f"uniform low = {self.low!r}, high = {self.high!r}: need finite low <= high"
                )
        elif self.kind == "normal":
            if not (math.isfinite(self.mean) and math.isfinite(self.sigma) and self.sigma > 0):
                raise UncertaintyError(
                    f"normal mean = {self.mean!r}, sigma = {self.sigma!r}: need finite mean, "
                    "sigma > 0"
                )
        else:
            raise UncertaintyError(
                f"distribution = {self.kind!r}: choose from ['normal', 'uniform']"
            )

    @classmethod
    def from_dict(cls, field: str, data) -> Distribution:
        """From ``{distribution = "uniform", low, high}`` or ``{distribution = "normal",
        mean, sigma}`` (``field`` names the parameter in errors)."""
        if not isinstance(data, dict):
            raise UncertaintyError(
                f"parameters.{field} = {data!r}: must be a table with distribution = "
                "'uniform' (low, high) or 'normal' (mean, sigma)"
            )
        kind = data.get("distribution")
        keys = {"uniform": ("low", "high"), "normal": ("mean", "sigma")}.get(kind)
        if keys is None:
            raise UncertaintyError(
                f"parameters.{field}.distribution = {kind!r}: choose from ['normal', 'uniform']"
            )
        extra = sorted(set(data) - {"distribution", *keys})
        if extra or any(k not in data for k in keys):
            raise UncertaintyError(
                f"parameters.{field}: a {kind} distribution takes exactly {list(keys)} "
                f"(got {sorted(set(data) - {'distribution'})})"
            )
        values = {k: _number(f"parameters.{field}.{k}", data[k]) for k in keys}
        try:
            return cls(kind, **values)
        except UncertaintyError as exc:
            raise UncertaintyError(f"parameters.{field}: {exc}") from None

    def to_dict(self) -> dict:
        """The TOML table of this distribution."""
        if self.kind == "uniform":
            return {"distribution": "uniform", "low": self.low, "high": self.high}
        return {"distribution": "normal", "mean": self.mean, "sigma": self.sigma}

    def box(self) -> tuple[float, float]:
        """The range the worst-case search explores: ``[low, high]``, or mean +- 3 sigma."""
        if self.kind == "uniform":
            return (self.low, self.high)
        return (round(self.mean - 3 * self.sigma, 12), round(self.mean + 3 * self.sigma, 12))

    def value(self, u: float, *, integer: bool = False) -> float:
        """The value at probability ``u`` in [0, 1) (inverse CDF; integers: equal strata)."""
        if integer:
            lo, hi = self.box()
            lo_i, hi_i = math.ceil(lo - 1e-9), math.floor(hi + 1e-9)
            return float(min(lo_i + math.floor(u * (hi_i - lo_i + 1)), hi_i))
        if self.kind == "uniform":
            return float(self.low + u * (self.high - self.low))
        from scipy.stats import norm

        return float(self.mean + self.sigma * norm.ppf(min(max(u, 1e-12), 1 - 1e-12)))


def _check_parameter(name: str, dist: Distribution) -> None:
    if name not in PARAMETERS:
        raise UncertaintyError(f"parameters.{name}: unknown; choose from {sorted(PARAMETERS)}")
    lo, hi = dist.box()
    if name in _FACTORS and lo <= 0.0:
        raise UncertaintyError(
            f"parameters.{name}: range reaches {lo:g}; a factor must stay > 0 (for a normal, "
            "mean - 3 sigma > 0)"
        )
    if name in _NON_NEGATIVE and lo < 0.0:
        raise UncertaintyError(f"parameters.{name}: range reaches {lo:g}; must stay >= 0")
    if name in INTEGER_PARAMETERS and (
        dist.kind != "uniform" or lo != round(lo) or hi != round(hi)
    ):
        raise UncertaintyError(
            f"parameters.{name} = {dist.to_dict()}: a step count must be uniform with whole "
            "low and high"
        )


@dataclasses.dataclass(frozen=True)
class UncertaintyDeclaration:
    """What is uncertain, how, and the seed of the draw (see the module notes).

    Attributes
    ----------
    parameters : dict
        ``{name: Distribution}``, names from :data:`PARAMETERS`.
    seed : int
    sampling : {"latin-hypercube", "random"}

    Examples
    --------
    >>> from aeroservo.verify.uncertainty import UncertaintyDeclaration
    >>> decl = UncertaintyDeclaration.default()
    >>> sorted(decl.parameters)  # doctest: +NORMALIZE_WHITESPACE
    ['actuator_lag_s', 'bending_stiffness_factor', 'mass_factor', 'sensor_delay_steps',
     'torsion_stiffness_factor']
    >>> [round(s["mass_factor"], 4) for s in decl.sample(3)] == [
    ...     round(s["mass_factor"], 4) for s in decl.sample(3)]
    True
    """

    parameters: dict
    seed: int = 0
    sampling: str = "latin-hypercube"

    def __post_init__(self):
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise UncertaintyError(f"seed = {self.seed!r}: must be an integer >= 0")
        if self.sampling not in SAMPLINGS:
            raise UncertaintyError(f"sampling = {self.sampling!r}: choose from {list(SAMPLINGS)}")
        if not isinstance(self.parameters, dict) or not self.parameters:
            raise UncertaintyError("parameters = {}: declare at least one uncertain parameter")
        for name, dist in self.parameters.items():
            if not isinstance(dist, Distribution):
                raise UncertaintyError(f"parameters.{name} = {dist!r}: must be a Distribution")
            _check_parameter(name, dist)

    @classmethod
    def default(cls, seed: int = 0) -> UncertaintyDeclaration:
        """The documented default set: EI, GJ +-10 %, mass +-5 %, actuator lag 0-20 ms,
        sensor delay 0-1 step (issue 20's Monte Carlo)."""
        u = Distribution
        return cls(
            {
                "bending_stiffness_factor": u("uniform", low=0.9, high=1.1),
                "torsion_stiffness_factor": u("uniform", low=0.9, high=1.1),
                "mass_factor": u("uniform", low=0.95, high=1.05),
                "actuator_lag_s": u("uniform", low=0.0, high=0.020),
                "sensor_delay_steps": u("uniform", low=0.0, high=1.0),
            },
            seed=seed,
        )

    @classmethod
    def from_dict(cls, data) -> UncertaintyDeclaration:
        """From the TOML form's data (see the module notes)."""
        if not isinstance(data, dict):
            raise UncertaintyError(f"uncertainty = {data!r}: must be a table")
        extra = sorted(set(data) - {"seed", "sampling", "parameters"})
        if extra:
            raise UncertaintyError(
                f"uncertainty keys {extra}: unknown; allowed ['parameters', 'sampling', 'seed']"
            )
        params = data.get("parameters")
        if not isinstance(params, dict):
            raise UncertaintyError(f"parameters = {params!r}: must be a table of distributions")
        dists = {name: Distribution.from_dict(name, v) for name, v in params.items()}
        return cls(dists, seed=data.get("seed", 0), sampling=data.get("sampling", SAMPLINGS[0]))

    def to_dict(self) -> dict:
        """The TOML form's data (round-trips through :meth:`from_dict`)."""
        return {
            "seed": self.seed,
            "sampling": self.sampling,
            "parameters": {k: self.parameters[k].to_dict() for k in sorted(self.parameters)},
        }

    @property
    def names(self) -> list[str]:
        """The declared parameters, sorted (the column order of the draw)."""
        return sorted(self.parameters)

    @property
    def structural_only(self) -> bool:
        """Only structural parameters and the air density are uncertain."""
        return set(self.parameters) <= STRUCTURAL_PARAMETERS

    def values(self, u) -> dict:
        """Parameter values at the probabilities ``u`` (shape (n_parameters,), [0, 1))."""
        return {
            name: self.parameters[name].value(float(ui), integer=name in INTEGER_PARAMETERS)
            for name, ui in zip(self.names, np.asarray(u, dtype=float), strict=True)
        }

    def unit_samples(self, n: int) -> np.ndarray:
        """The draw's probabilities, shape (n, n_parameters), reproducible from the seed."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise UncertaintyError(f"samples = {n!r}: must be an integer >= 1")
        d = len(self.names)
        if self.sampling == "random":
            return np.random.default_rng(self.seed).random((n, d))
        from scipy.stats import qmc

        return qmc.LatinHypercube(d=d, seed=self.seed).random(n)

    def sample(self, n: int) -> list[dict]:
        """``n`` samples, each ``{parameter: value}`` (see the module notes)."""
        return [self.values(u) for u in self.unit_samples(n)]


def load_uncertainty(path) -> UncertaintyDeclaration:
    """Read an uncertainty declaration from a TOML file (see the module notes).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    UncertaintyDeclaration

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from aeroservo.verify.uncertainty import load_uncertainty
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "u.toml"
    >>> _ = path.write_text('seed = 3\\n[parameters]\\n'
    ...     'mass_factor = { distribution = "uniform", low = 0.95, high = 1.05 }\\n')
    >>> load_uncertainty(path).parameters["mass_factor"].high
    1.05
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise UncertaintyError(f"uncertainty file {str(p)!r}: not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise UncertaintyError(f"uncertainty file {str(p)!r}: not valid TOML ({exc})") from None
    return UncertaintyDeclaration.from_dict(data)


def _scaled(value, factor: float, shift: float = 0.0):
    if isinstance(value, dict):
        return {**value, "value": [factor * v + shift for v in value["value"]]}
    return factor * value + shift


def perturbed_case(case, parameters: dict):
    """The wing with a sample's structural parameters and air density applied.

    Parameters
    ----------
    case : WingCase
    parameters : dict
        A sample (:meth:`UncertaintyDeclaration.sample`); loop parameters are ignored here.

    Returns
    -------
    WingCase
        Validated (an inertia below ``m d^2`` after a CG shift is refused with its one-line
        error).

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify.uncertainty import perturbed_case
    >>> wing = perturbed_case(load_case("luton1991"), {"bending_stiffness_factor": 1.1})
    >>> round(wing.sections.bending_stiffness_N_m2)
    405460
    """
    p = {k: float(v) for k, v in parameters.items()}
    data = case_to_dict(case)
    sec = data["sections"]
    mass = p.get("mass_factor", 1.0)
    for key, factor in (
        ("bending_stiffness_N_m2", p.get("bending_stiffness_factor", 1.0)),
        ("torsion_stiffness_N_m2", p.get("torsion_stiffness_factor", 1.0)),
        ("mass_per_length_kg_m", mass),
        ("inertia_per_length_kg_m", mass * p.get("inertia_factor", 1.0)),
    ):
        if factor != 1.0:
            sec[key] = _scaled(sec[key], factor)
    if p.get("cg_offset_shift_m", 0.0) != 0.0:
        sec["cg_offset_m"] = _scaled(sec["cg_offset_m"], 1.0, p["cg_offset_shift_m"])
    if p.get("air_density_factor", 1.0) != 1.0:
        data["flight"]["air_density_kg_m3"] *= p["air_density_factor"]
    return case_from_dict(data, f"case {case.name} (perturbed)")
