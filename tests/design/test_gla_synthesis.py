"""The gust-load terms inside the multi-point synthesis (``synthesize(..., gust_loads=)``).

The reference is the problem's own definition, evaluated independently with NumPy/SciPy
(``gust_load_terms`` on numbers, ``evaluate_objective``): the synthesis with the gust terms
must end at a law that meets the gust constraints where the plain synthesis's law misses
them, and its combined objective (H2 plus the gust objective) must be no worse there than
at the plain law's parameters whenever those are feasible for it.
"""

from __future__ import annotations

import numpy as np
from conftest import gust_plant

from aeroservo.design.gla import gust_load_terms
from aeroservo.design.output_feedback import (
    ControllerStructure,
    evaluate_objective,
    synthesize,
)
from aeroservo.design.spec import GustLoadSpec


def _met(terms) -> bool:
    return bool(np.all(np.asarray(terms.g, dtype=float).ravel() <= terms.upper + 1e-6))


def _combined(plants, structure, theta, spec) -> float:
    theta = np.asarray(theta, dtype=float)
    h2 = evaluate_objective(plants, structure, theta, 0.1)
    return h2 + float(gust_load_terms(plants, structure, theta, spec).objective)


def test_synthesis_with_gust_terms_optimises_them_and_meets_their_limits(toy):
    plants = [gust_plant(toy, v) for v in (50.0, 70.0)]
    structure = ControllerStructure(plants[0].sensors, (0.05, 0.05))
    # the gust term weighted so that it matters beside the H2 term (about 50 here), at a
    # strong intensity; no RBM target and a loose twist limit, then the aileron's RMS at the
    # design intensity held to 0.3 of its limit (a row that binds, checked below)
    free = GustLoadSpec(
        rms_rbm_reduction=0.0,
        tip_twist_rms_rise=10.0,
        turbulence_intensity_m_s=5.0,
        rms_rbm_weight=1000.0,
    )
    limited = free.model_copy(update={"surface_limit_fraction": 0.3})
    plain = synthesize(plants, structure, decay_rate_1_s=0.1, n_starts=2, seed=3)
    assert all("gust_objective" not in r for r in plain.starts if "ipopt_status" in r)
    runs = {
        name: synthesize(
            plants, structure, decay_rate_1_s=0.1, n_starts=2, seed=3, gust_loads=(spec, plants)
        )
        for name, spec in (("free", free), ("limited", limited))
    }
    # optimality against an independent competitor: the plain law's parameters are feasible
    # for the free problem, so its combined objective is no lower than the returned one's
    # (1e-9: IPOPT's tolerance 1e-8 on a scaled problem, far below the 3.2 gap measured)
    at_plain = _combined(plants, structure, plain.theta, free)
    at_free = _combined(plants, structure, runs["free"].theta, free)
    assert at_free <= at_plain * (1.0 + 1e-9)
    gust_plain = gust_load_terms(plants, structure, np.asarray(plain.theta), free).objective
    gust_free = gust_load_terms(plants, structure, np.asarray(runs["free"].theta), free)
    assert float(gust_free.objective) < float(gust_plain)  # the RBM term moved the answer
    # the reported objective is H2 plus the gust objective at the returned parameters
    assert abs(runs["free"].objective - at_free) <= 1e-9 * at_free
    # the surface row binds: the free optimum breaks the limited spec, the limited one meets it
    assert not _met(gust_load_terms(plants, structure, np.asarray(runs["free"].theta), limited))
    at_limited = gust_load_terms(plants, structure, np.asarray(runs["limited"].theta), limited)
    assert _met(at_limited)
    chosen = [r for r in runs["limited"].starts if r.get("theta") == list(runs["limited"].theta)]
    assert chosen and all(r["gust_constraints_met"] for r in chosen)


def test_gust_band_is_the_speeds_below_the_ratio_and_an_empty_band_is_refused(toy):
    import types

    import pytest

    from aeroservo.errors import CaseError
    from aeroservo.workflows.stages import _gust_band

    plants = [gust_plant(toy, v) for v in (50.0, 70.0, 110.0)]
    reductions = types.SimpleNamespace(reductions=[types.SimpleNamespace(plant=p) for p in plants])
    open_loop = types.SimpleNamespace(speed_m_s=90.0)
    spec = types.SimpleNamespace(gust_loads=GustLoadSpec(up_to_flutter_ratio=1.0))
    gspec, band = _gust_band(spec, reductions, open_loop)
    assert [p.speed_m_s for p in band] == [50.0, 70.0]  # 110 m/s is above 1.0 x 90 m/s
    assert _gust_band(types.SimpleNamespace(gust_loads=None), reductions, open_loop) is None
    low = types.SimpleNamespace(gust_loads=GustLoadSpec(up_to_flutter_ratio=0.5))
    with pytest.raises(CaseError, match="gust_loads.up_to_flutter_ratio = 0.5"):
        _gust_band(low, reductions, open_loop)  # 45 m/s: below every design speed
