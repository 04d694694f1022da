"""The certificate's aeroelastic modes chosen among the outer spectrum equal those chosen
among every eigenvalue, on every benchmark wing (issue 24 item 2).

For a UVLM closed loop the certificate finds only the eigenvalues outside a circle ``r``
(Arnoldi, the count confirmed by the argument principle) and applies the wing chain's
structural selector (``structural_mode_mask``: the ``n_q`` largest structural shares, and
every share of at least ``MIN_STRUCTURAL_SHARE``) to them. Its every-mode minimum damping is
proven by :func:`aeroservo.design.certificate.inner_damping_bound` (else the dense solve);
the selection itself is a ranking over the candidates, so a structural mode inside ``r``
could change it: this test is the check the module notes cite. On each wing (coarse
lattice: 8 x 4 panels, a wake of 4 chords, 3 bending + 2 torsion modes, the settings of
tests/design/test_presets_on_wings.py), below and above its open-loop flutter speed, open
loop and with a two-gain law, the certificate's chosen modes, minimum damping and flutter
branch are compared with numpy's dense eigen-decomposition of the same closed loop under the
same selector. Tolerances: eigenvalues 1e-9 relative (ARPACK and LAPACK both converge to
round-off on these separated eigenvalues, ~1e-12 seen); damping ratios 1e-9 relative or
1e-10 absolute, since ``zeta = -ln|z| / |ln z|`` carries the eigenvalue's absolute error
divided by ``omega dt`` (~0.1-0.3 here): ~1e-11 on a zeta of 0.004 (Goland, seen 6.5e-12).
A different selection differs at order one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
from aeroservo.config import load_case
from aeroservo.controllers import StaticOutputFeedback, close_loop
from aeroservo.design import load_spec
from aeroservo.design.certificate import inner_damping_bound
from aeroservo.lti.tracking import damping_ratio
from aeroservo.workflows.stages import (
    MIN_STRUCTURAL_SHARE,
    OpenLoopFlutter,
    certify_law,
    design_plants,
    design_speeds,
)
from tests.design.test_presets_on_wings import COARSE as WING_COARSE

pytestmark = pytest.mark.slow

#: The lattice and modes of tests/design/test_presets_on_wings.py with 3 bending modes.
COARSE = (*WING_COARSE, "structure.n_bending_modes=3")
#: Per wing: the open-loop flutter point on COARSE [m/s], [rad/s] (goland and patil-hale as
#: measured in tests/design/test_presets_on_wings.py; luton1991 the default mesh's, README:
#: it labels the flutter branch only) and two speeds [m/s], below and above flutter (the
#: HALE wing's upper one below its divergence, 39.6 m/s).
WINGS = {
    "luton1991": (81.2, 19.2, [65.0, 97.0]),
    "goland": (166.3, 69.2, [133.0, 200.0]),
    "patil-hale": (33.2, 22.4, [20.0, 37.0]),
}


def _plants(wing: str):
    case = load_case(wing, list(COARSE))
    flutter_m_s, frequency_rad_s, speeds_m_s = WINGS[wing]
    spec = load_spec("velocity-multipoint")
    speeds = spec.speeds.model_copy(
        update={
            "speeds_m_s": speeds_m_s,
            "open_loop_flutter_m_s": flutter_m_s,
            "open_loop_flutter_frequency_rad_s": frequency_rad_s,
        }
    )
    update = {"speeds": speeds, "sensors": ["bending_velocity_m_s", "twist_rate_rad_s"]}
    if wing != "luton1991":  # no gravity: the undeformed wing at alpha 0 is the trim
        update["trim"] = spec.trim.model_copy(update={"lift_N": None, "alpha_deg": 0.0})
    spec = spec.model_copy(update=update)
    open_loop = OpenLoopFlutter(flutter_m_s, frequency_rad_s)
    return case, design_plants(case, spec, design_speeds(spec, open_loop), open_loop)


def _law(gains):
    return StaticOutputFeedback(
        sensors=("bending_velocity_m_s", "twist_rate_rad_s"), gains=np.array([gains])
    )


@pytest.mark.parametrize("wing", sorted(WINGS))
def test_outer_selection_equals_the_dense_selection(wing):
    case, plants = _plants(wing)
    actuator = plants.options.actuator()
    arnoldi = 0
    for law in (_law([0.0, 0.0]), _law([0.01, 0.1])):
        certs = certify_law(case, law, plants).certificates
        items = zip(plants.models, plants.plants, plants.flutter_references, certs, strict=True)
        for model, full, (idx, ref), cert in items:
            loop = close_loop(model.system, law, speed_m_s=full.speed_m_s, actuator=actuator)
            z, V = np.linalg.eig(np.asarray(loop.A))
            circ = math.pi * model.operating_point["speed_m_s"] * case.geometry.root_chord_m
            labels = list(model.system.state_labels)
            mask = structural_mode_mask(
                z, V[: full.n_wing_states], labels, model.n_q, circ, min_share=MIN_STRUCTURAL_SHARE
            )
            radius = cert.eigenvalue_circle_radius
            outer = mask & (np.abs(z) > radius)
            inner = mask & ~outer
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.log(z.astype(complex)) / full.dt_s
            zeta = damping_ratio(s)
            # the modes chosen among every eigenvalue that lie outside the circle are the
            # certificate's; those inside it (the selector's threshold admits deeply damped
            # roots) are damped more than the bound, so the every-mode minimum is the same
            chosen = np.sort_complex(cert.aeroelastic_s)
            assert chosen.size == np.count_nonzero(outer)
            np.testing.assert_allclose(chosen, np.sort_complex(s[outer]), rtol=1e-9)
            assert np.all(zeta[inner] > inner_damping_bound(radius))
            assert cert.min_damping_ratio == pytest.approx(np.min(zeta[mask]), rel=1e-9, abs=1e-10)
            assert cert.spectral_radius == pytest.approx(np.max(np.abs(z)), rel=1e-9)
            # the flutter branch: the largest overlap with the open-loop mode among them
            W = V[np.asarray(idx)][:, outer]
            branch = int(np.argmax(np.abs(np.conj(ref) @ (W / np.linalg.norm(W, axis=0)))))
            fb = zeta[outer][branch]
            assert cert.flutter_branch_damping_ratio == pytest.approx(fb, rel=1e-9, abs=1e-10)
            arnoldi += cert.eigenvalue_method == "arnoldi"
    assert arnoldi == 4  # every loop took the outer-spectrum path: the check is not vacuous
