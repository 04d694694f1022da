"""Vertical gust fields frozen in the air and convected with the freestream.

Frame: body axes (x aft, z up) in which the wing is at rest and the air moves toward +x at
``speed_m_s``. Every field is a profile ``w0`` of the distance ``s`` that the gust front has
travelled past a point:

.. math::

    s(x, t) = V (t - t_0) - x, \\qquad
    w_g(x, t) = w_0(s)\\ \\text{for}\\ s \\ge 0,\\ 0\\ \\text{before},

so the front reaches ``x = 0`` (the root leading edge) at ``t_0 = start_s`` and the field is a
function of ``x - V t`` only (Taylor's frozen-turbulence hypothesis). ``w_g`` is positive up
(+z) [m/s]; it adds ``w_g`` to the air velocity normal to a horizontal surface, i.e. an upward
gust raises the local angle of attack.

All fields share the interface of :class:`GustField`: ``vertical_velocity_m_s(x_m, t_s)``
(vectorised over ``x_m``) and ``describe()`` (metadata for results files). Random fields are
pure functions of their seed: two objects built with the same parameters return identical
values, whatever order they are queried in.

References
----------
.. [1] J. A. Luton, MS thesis, Virginia Tech, 1991, §5.5 (random gusts varied every step).
.. [2] EASA CS-25.341(a), "Discrete gust design criteria" (1-cos profile, gradient H).
.. [3] MIL-HDBK-1797 (1997) / MIL-F-8785C (1980), Dryden and von Kármán vertical spectra.
.. [4] M. Shinozuka, C.-M. Jan, "Digital simulation of random processes and its
   applications", J. Sound Vib. 25(1), 111-128, 1972 (spectral synthesis, random phases).
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import math
from typing import Any, ClassVar

import numpy as np

from aeroservo.config.checks import finite_number
from aeroservo.errors import CaseError

__all__ = [
    "GUSTS",
    "gust_for_run",
    "DrydenTurbulence",
    "GustField",
    "OneMinusCosine",
    "RandomGust",
    "SharpEdgedGust",
    "VonKarmanTurbulence",
    "design_gust_velocity_m_s",
    "isa_altitude_m",
    "make_gust",
]

#: Constant of the von Kármán spectra (MIL-HDBK-1797): 1.339 = sqrt(pi) Gamma(5/6)/Gamma(1/3).
VON_KARMAN_A = 1.339

#: Values of a random gust are drawn in blocks of this many steps, each block from its own
#: SeedSequence child, so any value is a pure function of (seed, index).
_RANDOM_BLOCK = 4096

#: Relative slack when a position falls on a cell boundary of the random gust, so that at
#: t = start + n dt the leading edge sees value n despite round-off in (t - start) / dt.
_CELL_EDGE_SLACK = 1e-9


def _check_finite(kind: str, field: str, value, *, positive=False, nonnegative=False) -> float:
    return finite_number(value, f"{kind}.{field}", positive=positive, nonnegative=nonnegative)


def _check_seed(kind: str, seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise CaseError(f"{kind}.seed={seed!r} is not allowed; must be an integer >= 0")
    return int(seed)


class GustField(abc.ABC):
    """A vertical gust frozen in the air, convected at ``speed_m_s`` toward +x.

    Subclasses define the profile ``w0(s)`` of the distance ``s`` [m] travelled by the front.
    """

    kind: ClassVar[str]
    speed_m_s: float
    start_s: float

    def distance_behind_front_m(self, x_m, t_s: float) -> np.ndarray:
        """Distance ``s = V (t - start_s) - x`` the gust front has travelled past ``x``.

        Parameters
        ----------
        x_m : array_like, shape (n,)
            Streamwise positions in body axes [m].
        t_s : float
            Time [s].

        Returns
        -------
        ndarray, shape (n,)
            ``s`` [m]; negative where the front has not arrived yet.
        """
        x = np.asarray(x_m, dtype=float)
        return self.speed_m_s * (float(t_s) - self.start_s) - x

    def vertical_velocity_m_s(self, x_m, t_s: float) -> np.ndarray:
        """Vertical gust velocity at streamwise positions ``x_m`` and time ``t_s``.

        Parameters
        ----------
        x_m : array_like, shape (n,)
            Streamwise positions in body axes (x aft, from the root leading edge) [m].
        t_s : float
            Time [s].

        Returns
        -------
        ndarray, shape (n,)
            ``w_g(x, t)``, positive up (+z); zero ahead of the gust front [m/s].
        """
        s = self.distance_behind_front_m(x_m, t_s)
        w = np.zeros_like(s)
        arrived = s >= 0.0
        if np.any(arrived):
            w[arrived] = self.profile_m_s(s[arrived])
        return w

    @abc.abstractmethod
    def profile_m_s(self, s_m: np.ndarray) -> np.ndarray:
        """Gust profile ``w0(s)`` for ``s >= 0`` [m/s]; ``s_m`` shape (n,) [m]."""

    def describe(self) -> dict[str, Any]:
        """Parameters as a flat dict of numbers and strings (results metadata).

        Unset optional parameters are left out and booleans become 0/1, so the dict can be
        stored as netCDF attributes as it is; ``make_gust(**describe())`` rebuilds the field.
        """
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if not f.init or value is None:
                continue
            out[f.name] = int(value) if isinstance(value, bool) else value
        return out


@dataclasses.dataclass(frozen=True)
class SharpEdgedGust(GustField):
    """Step gust: ``w0(s) = amplitude`` behind the front (Küssner's problem).

    Parameters
    ----------
    amplitude_m_s : float
        Gust velocity behind the front, positive up [m/s].
    speed_m_s : float
        Freestream speed (> 0) [m/s].
    start_s : float
        Time at which the front reaches ``x = 0`` [s].
    """

    kind: ClassVar[str] = "sharp_edged"
    amplitude_m_s: float
    speed_m_s: float
    start_s: float = 0.0

    def __post_init__(self):
        _check_finite(self.kind, "amplitude_m_s", self.amplitude_m_s)
        _check_finite(self.kind, "speed_m_s", self.speed_m_s, positive=True)
        _check_finite(self.kind, "start_s", self.start_s)

    def profile_m_s(self, s_m):
        return np.full(np.shape(s_m), float(self.amplitude_m_s))


@dataclasses.dataclass(frozen=True)
class OneMinusCosine(GustField):
    """Discrete "1-cos" gust of CS-25.341(a).

    .. math:: w_0(s) = \\frac{U_{ds}}{2}\\left(1 - \\cos\\frac{\\pi s}{H}\\right),
              \\quad 0 \\le s \\le 2H,

    and zero elsewhere: the peak ``U_ds`` is reached at ``s = H``.

    Parameters
    ----------
    gradient_length_m : float
        Gust gradient distance ``H`` (> 0), half the gust length [m].
    amplitude_m_s : float
        Design gust velocity ``U_ds`` (peak), positive up [m/s].
    speed_m_s : float
        Freestream speed (> 0) [m/s].
    start_s : float
        Time at which the gust starts at ``x = 0`` [s].
    """

    kind: ClassVar[str] = "one_minus_cosine"
    gradient_length_m: float
    amplitude_m_s: float
    speed_m_s: float
    start_s: float = 0.0

    def __post_init__(self):
        _check_finite(self.kind, "gradient_length_m", self.gradient_length_m, positive=True)
        _check_finite(self.kind, "amplitude_m_s", self.amplitude_m_s)
        _check_finite(self.kind, "speed_m_s", self.speed_m_s, positive=True)
        _check_finite(self.kind, "start_s", self.start_s)

    def profile_m_s(self, s_m):
        s = np.asarray(s_m, dtype=float)
        h = float(self.gradient_length_m)
        w = 0.5 * self.amplitude_m_s * (1.0 - np.cos(np.pi * s / h))
        return np.where(s <= 2.0 * h, w, 0.0)


@functools.lru_cache(maxsize=64)
def _unit_uniform_block(seed: int, block: int) -> np.ndarray:
    """Block ``block`` of uniform [0, 1) values of stream ``seed``; read-only."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(block,)))
    values = rng.random(_RANDOM_BLOCK)
    values.flags.writeable = False
    return values


@dataclasses.dataclass(frozen=True)
class RandomGust(GustField):
    """Random gust of the thesis §5.5: a new uniform value in ``[-max, max]`` every step.

    A new value enters at the leading edge (``x = 0``) each time step ``dt_s`` and is carried
    downstream with the air, so the field is piecewise constant in ``s`` on cells of length
    ``V dt``: value ``n`` (``n = 0, 1, ...``) fills ``n V dt <= s < (n + 1) V dt``.

    Parameters
    ----------
    max_velocity_m_s : float
        Bound of the uniform distribution (>= 0) [m/s].
    speed_m_s : float
        Freestream speed (> 0) [m/s].
    dt_s : float
        Time step at which a new value enters (> 0) [s].
    seed : int
        Seed of the value stream (>= 0); value ``n`` depends only on ``(seed, n)``.
    start_s : float
        Time at which value 0 enters at ``x = 0`` [s].
    convected : bool
        ``True`` (default): values convect with the air as described. ``False``: the whole
        wing sees value ``floor((t - start) / dt)`` at once, a perturbation of the freestream's
        vertical component uniform in space, as the thesis's wording can also be read.
    """

    kind: ClassVar[str] = "random"
    max_velocity_m_s: float
    speed_m_s: float
    dt_s: float
    seed: int
    start_s: float = 0.0
    convected: bool = True

    def __post_init__(self):
        _check_finite(self.kind, "max_velocity_m_s", self.max_velocity_m_s, nonnegative=True)
        _check_finite(self.kind, "speed_m_s", self.speed_m_s, positive=True)
        _check_finite(self.kind, "dt_s", self.dt_s, positive=True)
        _check_seed(self.kind, self.seed)
        _check_finite(self.kind, "start_s", self.start_s)
        if self.convected not in (True, False):  # 0/1 accepted: describe() writes ints
            raise CaseError(f"random.convected={self.convected!r} is not allowed; must be a bool")
        object.__setattr__(self, "convected", bool(self.convected))

    def distance_behind_front_m(self, x_m, t_s):
        if self.convected:
            return super().distance_behind_front_m(x_m, t_s)
        x = np.asarray(x_m, dtype=float)
        return np.full_like(x, self.speed_m_s * (float(t_s) - self.start_s))

    def values_m_s(self, indices) -> np.ndarray:
        """Values number ``indices`` (>= 0) of the stream, shape as ``indices`` [m/s]."""
        idx = np.asarray(indices, dtype=np.int64)
        if np.any(idx < 0):
            raise CaseError(f"random gust value index {idx.min()} is not allowed; must be >= 0")
        flat = idx.ravel()
        out = np.empty(flat.shape)
        blocks = flat // _RANDOM_BLOCK
        for block in np.unique(blocks):  # a few blocks per call, not a loop over panels
            here = blocks == block
            unit = _unit_uniform_block(int(self.seed), int(block))
            out[here] = unit[flat[here] % _RANDOM_BLOCK]
        return ((2.0 * out - 1.0) * self.max_velocity_m_s).reshape(idx.shape)

    def profile_m_s(self, s_m):
        cell = np.asarray(s_m, dtype=float) / (self.speed_m_s * self.dt_s)
        index = np.floor(cell + _CELL_EDGE_SLACK).astype(np.int64)
        return self.values_m_s(np.maximum(index, 0))


@dataclasses.dataclass(frozen=True)
class _SpectralTurbulence(GustField):
    """Frozen 1-D vertical turbulence synthesised from a one-sided spatial spectrum.

    On a periodic grid of ``n_points`` over the record length ``L_r``, ``w0`` is the sum of
    cosines of wavenumbers ``Omega_j = 2 pi j / L_r`` (``j = 1 .. n/2 - 1``) with amplitudes
    ``sqrt(2 Phi(Omega_j) dOmega)`` and independent uniform random phases (seeded), evaluated
    by an inverse real FFT and interpolated linearly in between. The record repeats after
    ``L_r``: choose ``length_m`` (or ``duration_s``) at least as long as the distance flown.
    The sample variance of the record is ``sum_j Phi(Omega_j) dOmega``, i.e. ``sigma^2``
    minus the spectrum outside ``[dOmega, pi / dx]``.
    """

    sigma_m_s: float
    length_scale_m: float
    speed_m_s: float
    seed: int
    duration_s: float | None = None
    length_m: float | None = None
    n_points: int = 2**14
    start_s: float = 0.0
    _record: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self):
        kind = self.kind
        _check_finite(kind, "sigma_m_s", self.sigma_m_s, nonnegative=True)
        _check_finite(kind, "length_scale_m", self.length_scale_m, positive=True)
        _check_finite(kind, "speed_m_s", self.speed_m_s, positive=True)
        _check_seed(kind, self.seed)
        _check_finite(kind, "start_s", self.start_s)
        if (self.duration_s is None) == (self.length_m is None):
            raise CaseError(
                f"{kind}: duration_s={self.duration_s!r}, length_m={self.length_m!r} is not "
                "allowed; give exactly one of them"
            )
        if self.duration_s is not None:
            _check_finite(kind, "duration_s", self.duration_s, positive=True)
        else:
            _check_finite(kind, "length_m", self.length_m, positive=True)
        n = self.n_points
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 8 or n % 2:
            raise CaseError(f"{kind}.n_points={n!r} is not allowed; must be an even integer >= 8")
        n = int(n)
        record_length = self.record_length_m
        d_omega = 2.0 * np.pi / record_length
        j = np.arange(n // 2 + 1)
        omega = j * d_omega
        amplitude = np.zeros(n // 2 + 1)
        # Mean (j = 0) and Nyquist (j = n/2) terms carry no power: zero mean, real record.
        inner = slice(1, n // 2)
        amplitude[inner] = np.sqrt(2.0 * self.spectrum(omega[inner]) * d_omega)
        rng = np.random.default_rng(np.random.SeedSequence(int(self.seed)))
        phase = rng.uniform(0.0, 2.0 * np.pi, n // 2 + 1)
        # irfft(X)[m] = (1/n) [X_0 + 2 sum Re(X_j e^{2 pi i j m / n})], so X_j = n/2 a_j e^{i th}
        # gives sum_j a_j cos(Omega_j s_m + th_j).
        coeffs = 0.5 * n * amplitude * np.exp(1j * phase)
        record = np.fft.irfft(coeffs, n=n)
        record.flags.writeable = False
        object.__setattr__(self, "_record", record)

    @property
    def record_length_m(self) -> float:
        """Length of the periodic record ``L_r`` [m]."""
        if self.length_m is not None:
            return float(self.length_m)
        return float(self.speed_m_s) * float(self.duration_s)

    @property
    def grid_spacing_m(self) -> float:
        """Spacing ``dx = L_r / n_points`` of the synthesis grid [m]."""
        return self.record_length_m / int(self.n_points)

    def record(self) -> tuple[np.ndarray, np.ndarray]:
        """The synthesised record on its grid.

        Returns
        -------
        s_m : ndarray, shape (n_points,)
            Grid positions ``0, dx, ...`` behind the front [m].
        w_m_s : ndarray, shape (n_points,)
            ``w0`` at the grid positions (read-only), positive up [m/s].
        """
        return np.arange(int(self.n_points)) * self.grid_spacing_m, self._record

    @abc.abstractmethod
    def spectrum(self, omega_rad_m):
        """One-sided spatial spectrum ``Phi_w(Omega)`` [(m/s)^2 / (rad/m)];
        ``omega_rad_m`` shape (n,) [rad/m]; ``int_0^inf Phi dOmega = sigma^2``."""

    def profile_m_s(self, s_m):
        n = int(self.n_points)
        position = np.asarray(s_m, dtype=float) / self.grid_spacing_m
        left = np.floor(position)
        frac = position - left
        i0 = left.astype(np.int64) % n
        i1 = (i0 + 1) % n
        return (1.0 - frac) * self._record[i0] + frac * self._record[i1]


@dataclasses.dataclass(frozen=True)
class DrydenTurbulence(_SpectralTurbulence):
    """Frozen vertical turbulence with the Dryden spectrum (MIL-HDBK-1797 / MIL-F-8785C).

    .. math:: \\Phi_w(\\Omega) = \\frac{\\sigma^2 L}{\\pi}
              \\frac{1 + 3 (L\\Omega)^2}{(1 + (L\\Omega)^2)^2}

    Parameters
    ----------
    sigma_m_s : float
        RMS vertical gust velocity ``sigma_w`` (>= 0) [m/s].
    length_scale_m : float
        Turbulence scale length ``L_w`` (> 0) [m].
    speed_m_s : float
        Freestream speed (> 0) [m/s].
    seed : int
        Seed of the random phases (>= 0).
    duration_s, length_m : float, optional
        Record length as a flight time (``V duration_s``) or a distance; exactly one [s]/[m].
    n_points : int
        Even number of synthesis grid points (default 16384).
    start_s : float
        Time at which the turbulence front reaches ``x = 0`` [s].
    """

    kind: ClassVar[str] = "dryden"

    def spectrum(self, omega_rad_m):
        lo = self.length_scale_m * np.asarray(omega_rad_m, dtype=float)
        scale = self.sigma_m_s**2 * self.length_scale_m / np.pi
        return scale * (1.0 + 3.0 * lo**2) / (1.0 + lo**2) ** 2


@dataclasses.dataclass(frozen=True)
class VonKarmanTurbulence(_SpectralTurbulence):
    """Frozen vertical turbulence with the von Kármán spectrum (MIL-HDBK-1797).

    .. math:: \\Phi_w(\\Omega) = \\frac{\\sigma^2 L}{\\pi}
              \\frac{1 + \\tfrac83 (1.339 L\\Omega)^2}{(1 + (1.339 L\\Omega)^2)^{11/6}}

    Parameters are those of :class:`DrydenTurbulence`.
    """

    kind: ClassVar[str] = "von_karman"

    def spectrum(self, omega_rad_m):
        alo = VON_KARMAN_A * self.length_scale_m * np.asarray(omega_rad_m, dtype=float)
        scale = self.sigma_m_s**2 * self.length_scale_m / np.pi
        return scale * (1.0 + (8.0 / 3.0) * alo**2) / (1.0 + alo**2) ** (11.0 / 6.0)


#: Registry of gust kinds accepted by :func:`make_gust` (and the case files).
GUSTS: dict[str, type[GustField]] = {
    cls.kind: cls
    for cls in (RandomGust, OneMinusCosine, SharpEdgedGust, DrydenTurbulence, VonKarmanTurbulence)
}


def make_gust(kind: str, **params) -> GustField:
    """Build a gust field by kind name.

    Parameters
    ----------
    kind : str
        One of ``GUSTS``: ``"random"``, ``"one_minus_cosine"``, ``"sharp_edged"``,
        ``"dryden"``, ``"von_karman"``.
    **params
        The keyword parameters of that class.

    Returns
    -------
    GustField

    Raises
    ------
    CaseError
        Unknown kind, unknown or missing parameter, or a parameter out of range.
    """
    try:
        cls = GUSTS[kind]
    except (KeyError, TypeError):
        raise CaseError(f"gust kind={kind!r} is not allowed; choose from {sorted(GUSTS)}") from None
    fields = [f for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
    names = [f.name for f in fields]
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise CaseError(f"{kind} gust parameter {unknown[0]!r} is not allowed; choose from {names}")
    missing = [
        f.name
        for f in fields
        if f.name not in params
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise CaseError(f"{kind} gust parameter {missing[0]!r} is missing; required: {missing}")
    return cls(**params)


def gust_for_run(
    kind: str,
    *,
    speed_m_s: float,
    dt_s: float,
    amplitude_m_s: float = 2.5,
    length_m: float = 10.0,
    seed: int = 0,
    start_s: float = 0.0,
    duration_s: float = 1.0,
) -> GustField:
    """A gust of ``kind`` for one time march, from the few numbers every kind is described by.

    Parameters
    ----------
    kind : str
        One of :data:`GUSTS`.
    speed_m_s : float
        Freestream speed that convects the frozen field [m/s].
    dt_s : float
        Time step of the march (a random gust draws one value per step) [s].
    amplitude_m_s : float
        ``random``: the largest ``|w|``; ``one_minus_cosine``, ``sharp_edged``: the peak;
        ``dryden``, ``von_karman``: the standard deviation sigma [m/s].
    length_m : float
        ``one_minus_cosine``: the gradient length H; turbulence: the scale L [m] (unused by
        the other kinds).
    seed : int
        Seed of the random gust and of turbulence (>= 0).
    start_s : float
        Time at which the gust reaches the root leading edge [s].
    duration_s : float
        Length of the run [s]; turbulence is synthesised over it plus one second.

    Returns
    -------
    GustField

    Examples
    --------
    >>> gust = gust_for_run("one_minus_cosine", speed_m_s=100.0, dt_s=0.0025,
    ...                     amplitude_m_s=2.0, length_m=10.0)
    >>> type(gust).__name__
    'OneMinusCosine'
    """
    common = dict(speed_m_s=speed_m_s, start_s=start_s)
    if kind == "random":
        params = dict(max_velocity_m_s=amplitude_m_s, dt_s=dt_s, seed=seed)
    elif kind == "one_minus_cosine":
        params = dict(gradient_length_m=length_m, amplitude_m_s=amplitude_m_s)
    elif kind == "sharp_edged":
        params = dict(amplitude_m_s=amplitude_m_s)
    else:
        params = dict(
            sigma_m_s=amplitude_m_s,
            length_scale_m=length_m,
            seed=seed,
            duration_s=duration_s + 1.0,
        )
    return make_gust(kind, **common, **params)


# --------------------------------------------------------------- CS 25.341(a) design gust
#: Sea-level ISA density [kg/m^3]; EAS = TAS sqrt(rho / rho_0).
RHO_SEA_LEVEL = 1.225
#: CS 25.341(a)(5)(i): reference gust velocity [m/s EAS] at altitude [m], linear between.
U_REF_TABLE = ((0.0, 17.07), (4572.0, 13.41), (18288.0, 6.36))


def isa_altitude_m(air_density_kg_m3: float) -> float:
    """ISA geopotential altitude [m] of an air density (0 for densities at or above sea level).

    Troposphere ``rho = 1.225 (1 - 2.25577e-5 h)^4.25588`` to 11 km, then the isothermal
    stratosphere ``rho = 0.36392 exp(-(h - 11000) / 6341.62)``.

    Examples
    --------
    The ISA table's densities at 5000 m and 15000 m geometric altitude (0.73643 and
    0.19476 kg/m^3) are at 4996 m and 14965 m geopotential:

    >>> [round(isa_altitude_m(rho)) for rho in (1.225, 0.73643, 0.19476)]
    [0, 4996, 14965]
    """
    rho = float(air_density_kg_m3)
    if not (math.isfinite(rho) and rho > 0):
        raise CaseError(f"air_density_kg_m3 = {air_density_kg_m3!r}: must be a finite number > 0")
    if rho >= RHO_SEA_LEVEL:
        return 0.0
    rho_11km = 0.363918
    if rho >= rho_11km:
        return (1.0 - (rho / RHO_SEA_LEVEL) ** (1.0 / 4.25588)) / 2.25577e-5
    return 11000.0 - 6341.62 * math.log(rho / rho_11km)


def design_gust_velocity_m_s(
    gradient_m: float, air_density_kg_m3: float = RHO_SEA_LEVEL, flight_profile_factor: float = 1.0
) -> float:
    """CS 25.341(a)(5) design gust velocity ``U_ds`` [m/s true airspeed] of a gradient ``H``.

    Parameters
    ----------
    gradient_m : float
        Gust gradient distance ``H``, 9 to 107 m (CS 25.341(a)(3)).
    air_density_kg_m3 : float
        Air density; gives the ISA altitude of ``U_ref`` and the EAS-to-TAS conversion.
    flight_profile_factor : float
        ``F_g`` in (0, 1] (CS 25.341(a)(6), aircraft-specific; 1: the conservative bound).

    Examples
    --------
    At sea level the 107 m gust is ``U_ref`` itself; the 9 m gust is ``(9/107)^(1/6)`` of it:

    >>> round(design_gust_velocity_m_s(107.0), 2), round(design_gust_velocity_m_s(9.0), 2)
    (17.07, 11.3)
    >>> design_gust_velocity_m_s(5.0)
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: gradient_m = 5.0: CS 25.341(a) gradients are 9 to 107 m
    """
    h = float(gradient_m)
    if not (math.isfinite(h) and 9.0 - 1e-9 <= h <= 107.0 + 1e-9):
        raise CaseError(f"gradient_m = {gradient_m!r}: CS 25.341(a) gradients are 9 to 107 m")
    fg = float(flight_profile_factor)
    if not (math.isfinite(fg) and 0.0 < fg <= 1.0):
        raise CaseError(f"flight_profile_factor = {flight_profile_factor!r}: must be in (0, 1]")
    altitude = isa_altitude_m(air_density_kg_m3)
    heights, values = zip(*U_REF_TABLE, strict=True)
    u_ref_eas = float(np.interp(altitude, heights, values))
    u_eas = u_ref_eas * fg * (h / 107.0) ** (1.0 / 6.0)
    return u_eas * math.sqrt(RHO_SEA_LEVEL / float(air_density_kg_m3))
