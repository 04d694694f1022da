"""Summary of a time march: the dominant mode of the tip twist and the peak responses."""

from __future__ import annotations

import dataclasses

import numpy as np

from aeroservo.results.modal_fit import ModeFit, dominant_mode

__all__ = ["MIN_FIT_SAMPLES", "MarchSummary", "march_summary"]

#: Fewest samples of a record that is fitted (fewer cannot hold one damped mode and noise).
MIN_FIT_SAMPLES = 16


@dataclasses.dataclass(frozen=True)
class MarchSummary:
    """What a march did, in numbers."""

    #: Dominant mode of the tip twist (None when the record is too short or the fit failed).
    fit: ModeFit | None
    #: Largest ``|tip bending|`` [% of the semi-span].
    max_tip_bending_pct: float
    #: Largest ``|tip twist|`` [deg].
    max_tip_twist_deg: float
    #: Largest ``|aileron deflection|`` [deg].
    max_aileron_deg: float
    #: Largest ``|aileron rate|`` [deg/s] (None when the run did not record it).
    max_aileron_rate_deg_s: float | None
    #: Steps marched (:attr:`MarchResult.steps <aeroservo.coupled.march.MarchResult>`).
    steps: int
    #: Whether the march ran all its steps.
    completed: bool
    #: ``"completed"``, or why the march stopped early (the error's message).
    stop_reason: str

    @property
    def growth_rate_1_s(self) -> float | None:
        """Growth rate of the dominant mode [1/s] (> 0 growing); None without a fit."""
        return None if self.fit is None else self.fit.growth_rate_1_s

    @property
    def frequency_rad_s(self) -> float | None:
        """Frequency of the dominant mode [rad/s]; None without a fit."""
        return None if self.fit is None else self.fit.frequency_rad_s

    @property
    def damping_ratio(self) -> float | None:
        """Damping ratio of the dominant mode [-]; None without a fit."""
        return None if self.fit is None else self.fit.damping_ratio


def march_summary(result, *, fit_window: float = 0.5, strict: bool = False) -> MarchSummary:
    """Fit the dominant mode of the tip twist of a march and take the peaks.

    Parameters
    ----------
    result : MarchResult
        From :func:`aeroservo.coupled.simulate` (its ``dataset``, ``steps``, ``completed``,
        ``stop_reason``).
    fit_window : float
        Fraction of the record, at its end, that is fitted (:func:`dominant_mode`).
    strict : bool
        Let a fit failure raise; default: a failed fit gives ``fit = None`` (a fit must not
        lose the run).

    Returns
    -------
    MarchSummary
    """
    ds = result.dataset
    t = ds["time"].values
    twist = ds["tip_twist_rad"].values
    fit = None
    if strict:
        fit = dominant_mode(t, twist, fit_window=fit_window)
    elif t.size >= MIN_FIT_SAMPLES:
        try:
            fit = dominant_mode(t, twist, fit_window=fit_window)
        except Exception:  # noqa: BLE001 - a fit failure must not lose the run
            fit = None
    return MarchSummary(
        fit=fit,
        max_tip_bending_pct=float(np.max(np.abs(ds["tip_bending_pct"].values))),
        max_tip_twist_deg=float(np.degrees(np.max(np.abs(twist)))),
        max_aileron_deg=float(np.degrees(np.max(np.abs(ds["aileron_deflection_rad"].values)))),
        max_aileron_rate_deg_s=(
            float(np.degrees(np.max(np.abs(ds["actuator_rate_rad_s"].values))))
            if "actuator_rate_rad_s" in ds
            else None
        ),
        steps=int(result.steps),
        completed=bool(result.completed),
        stop_reason=str(result.stop_reason),
    )
