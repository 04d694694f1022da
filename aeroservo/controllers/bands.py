"""A law scheduled by speed bands: one compensator per band of airspeed.

Flutter suppression above the open-loop flutter speed and gust-load alleviation below it
ask different things of one aileron (docs/design.md, "Scheduled LQG"), so a serious system
switches its compensator with the measured airspeed. :class:`SpeedBands` holds ``n`` laws
and ``n - 1`` band edges [m/s]; the law flown at a speed ``V`` is the one of the band
``edges[i-1] <= V < edges[i]`` (a speed on an edge flies the upper band). The speed of a
march, a linear model or a flutter-sweep point is constant, so each is flown by one law; a
march whose speed varies in time (:mod:`aeroservo.coupled.speed_ramp`, ``aeroservo verify
--speed-ramp``) re-binds the law at each step's speed and so flies the switches and their
transients (the incoming band's compensator starts from zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from aeroservo import signals
from aeroservo.controllers.base import Controller
from aeroservo.errors import CaseError

__all__ = ["SpeedBands"]


@dataclass(frozen=True)
class SpeedBands(Controller):
    """One law per band of speed (see the module notes).

    Parameters
    ----------
    laws : sequence of Controller
        ``n >= 1`` laws, lowest band first, all reading the same sensors; none of them a
        ``SpeedBands`` itself.
    edges_m_s : sequence of float
        ``n - 1`` band edges [m/s], finite, > 0, strictly increasing.
    on_time_s : float
        Time the loop closes [s] (applied to the law flown).
    """

    laws: tuple
    edges_m_s: tuple
    on_time_s: float = 0.0

    kind = "speed_bands"

    def __post_init__(self):
        laws = tuple(self.laws)
        if not laws:
            raise CaseError("speed_bands.laws is empty: give at least one law")
        for i, law in enumerate(laws):
            if not isinstance(law, Controller) or isinstance(law, SpeedBands):
                raise CaseError(
                    f"speed_bands.laws[{i}] is a {type(law).__name__}: must be a controller "
                    "other than speed_bands"
                )
        sensors = laws[0].sensors
        for i, law in enumerate(laws[1:], start=1):
            if tuple(law.sensors) != tuple(sensors):
                raise CaseError(
                    f"speed_bands.laws[{i}] reads {list(law.sensors)}; every band must read "
                    f"{list(sensors)}"
                )
        try:
            edges = tuple(float(e) for e in self.edges_m_s)
        except (TypeError, ValueError):
            raise CaseError(
                f"speed_bands.edges_m_s = {self.edges_m_s!r}: must be numbers [m/s]"
            ) from None
        if len(edges) != len(laws) - 1:
            raise CaseError(
                f"speed_bands.edges_m_s has {len(edges)} edges; {len(laws)} laws need "
                f"{len(laws) - 1}"
            )
        if any(not (math.isfinite(e) and e > 0) for e in edges) or any(
            b <= a for a, b in zip(edges, edges[1:], strict=False)
        ):
            raise CaseError(
                f"speed_bands.edges_m_s = {list(edges)}: must be finite speeds > 0 [m/s], "
                "strictly increasing"
            )
        on = float(self.on_time_s)
        if not math.isfinite(on):
            raise CaseError(f"on_time_s = {self.on_time_s!r}: must be finite [s]")
        object.__setattr__(self, "laws", laws)
        object.__setattr__(self, "edges_m_s", edges)
        object.__setattr__(self, "on_time_s", on)

    @property
    def sensors(self) -> tuple[str, ...]:
        return tuple(self.laws[0].sensors)

    def band_index(self, speed_m_s: float) -> int:
        """Index of the band flown at ``speed_m_s`` [m/s] (an edge belongs to the upper band)."""
        speed = float(speed_m_s)
        if not (math.isfinite(speed) and speed > 0):
            raise CaseError(f"speed_m_s = {speed_m_s!r}: must be a finite speed > 0 [m/s]")
        return int(np.searchsorted(np.asarray(self.edges_m_s), speed, side="right"))

    def law_at(self, speed_m_s: float) -> Controller:
        """The band's law at ``speed_m_s`` [m/s], with this controller's ``on_time_s``."""
        law = self.laws[self.band_index(speed_m_s)]
        if getattr(law, "on_time_s", 0.0) != self.on_time_s:
            law = replace(law, on_time_s=self.on_time_s)
        return law

    def for_march(self, *, speed_m_s: float, dt_s: float) -> Controller:
        return self.law_at(speed_m_s).for_march(speed_m_s=speed_m_s, dt_s=dt_s)

    def realisation(self):
        raise CaseError(
            "a speed-banded controller is flown at one speed: call "
            "for_march(speed_m_s=..., dt_s=...) first"
        )

    def to_dict(self) -> dict:
        bands = []
        for i, law in enumerate(self.laws):
            entry = law.to_dict()
            entry.pop("output", None)
            entry.pop("sensors", None)
            entry.pop("on_time_s", None)
            up = self.edges_m_s[i] if i < len(self.edges_m_s) else None
            bands.append({"up_to_m_s": up, "controller": entry})
        return {
            "kind": self.kind,
            "sensors": list(self.sensors),
            "output": signals.AILERON_COMMAND,
            "bands": bands,
            "on_time_s": self.on_time_s,
        }

    def describe(self) -> dict:
        out = self.to_dict()
        out.pop("output")
        return out
