"""Generated gradients and Hessians of the energy and the Casimir (``energy_gradient``,
``energy_hessian``, ``casimir_gradient``, ``casimir_hessian``) and the energy-Casimir chart
Hessian of the stability analysis built from them.

Independent routes: central differences of the generated ``energy`` / ``casimir`` (the
gradients) and of the generated gradients (the Hessians) on R^21, and, for the chart Hessian
(which adds the curvature of the rotation coordinates), second central differences of the
generated energy along the chart ``z(x)`` itself (``retract_many``).
"""

from __future__ import annotations

import numpy as np
import pytest

from f2bp_sym import Params, contract
from f2bp_sym.runtime.analysis.chart import NCHART, chart_scales, retract_many
from f2bp_sym.runtime.analysis.equilibria import relative_equilibrium
from f2bp_sym.runtime.analysis.linearisation import chart_hessian, generated_chart_gradient
from f2bp_sym.runtime.app.scenario import load_scenario
from f2bp_sym.runtime.core import backends

NZ = contract.NSTATE


def state(order: int, seed: int = 5):
    """The Didymos state moved off its orbit (and off SO(3): the functions live on R^21)."""
    sc = load_scenario("didymos", {"order": order})
    z0, p, _, _ = sc.build()
    rng = np.random.default_rng(seed)
    s = np.maximum(np.abs(z0), 1e-3 * np.abs(z0).max())
    s[contract.R] = 1.0
    return z0 + 0.05 * s * rng.standard_normal(NZ), p, s


@pytest.mark.parametrize("order", [2, 4])
@pytest.mark.parametrize("which", ["energy", "casimir"])
@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_gradient_and_hessian_against_central_differences(order, which, backend):
    z, p, s = state(order)
    pv = p.vector
    g = backends.evaluate(f"{which}_gradient", z, pv, backend)
    H = backends.evaluate(f"{which}_hessian", z, pv, backend)
    assert g.shape == (NZ,) and H.shape == (NZ, NZ)
    np.testing.assert_allclose(H, H.T, rtol=1e-12, atol=1e-14 * np.abs(H).max())
    gs, Hs = g * s, H * s[:, None] * s[None, :]  # in units of the components' scales
    errs = []
    for rel in (1e-3, 1e-4):
        fg, fH = np.empty(NZ), np.empty((NZ, NZ))
        for j in range(NZ):
            h = rel * s[j]
            zp, zm = z.copy(), z.copy()
            zp[j] += h
            zm[j] -= h
            fg[j] = (backends.evaluate(which, zp, pv) - backends.evaluate(which, zm, pv)) / (2 * h)
            fH[:, j] = (backends.evaluate(f"{which}_gradient", zp, pv)
                        - backends.evaluate(f"{which}_gradient", zm, pv)) / (2 * h)
        errs.append((np.abs(gs - fg * s).max(), np.abs(Hs - fH * s[:, None] * s[None, :]).max()))
    assert errs[1][0] < 1e-7 * np.abs(gs).max(), errs
    assert errs[1][1] < 1e-7 * np.abs(Hs).max(), errs


def test_chart_hessian_against_second_differences_along_the_chart():
    """At a relative equilibrium: the exact chart Hessian of H and of C (with the rotation
    coordinates' curvature) against second central differences of the generated functions."""
    G, M1, M2 = 6.674e-11, 0.98 * 5.4e11, 0.02 * 5.4e11

    def moments(m, a, b, c):
        return m * (b * b + c * c) / 5, m * (a * a + c * c) / 5, m * (a * a + b * b) / 5

    p = Params(G=G, m1=M1, m2=M2, I1=moments(M1, 423.57, 400.0, 313.93),
               I2=moments(M2, 87.4, 70.0, 57.3), order=2)
    eq = relative_equilibrium(p, 4000.0)
    s = chart_scales(eq.z)
    h = 1e-4
    eye = np.eye(NCHART)
    for which in ("energy", "casimir"):
        H = chart_hessian(eq, which)
        g = generated_chart_gradient(eq, which)
        pts = [eq.z]
        for i in range(NCHART):
            pts += [retract_many(eq.z, (h * eye[i] * s)[None])[0],
                    retract_many(eq.z, (-h * eye[i] * s)[None])[0]]
        F = backends.evaluate(which, np.array(pts), p)
        fg = (F[1::2] - F[2::2]) / (2 * h)
        assert np.abs(fg - g).max() < 1e-6 * np.abs(g).max() + 1e-9 * abs(F[0]), which
        fd = np.empty((NCHART, NCHART))
        for i in range(NCHART):
            for j in range(NCHART):
                d = [retract_many(eq.z, (h * (a * eye[i] + b * eye[j]) * s)[None])[0]
                     for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
                v = backends.evaluate(which, np.array(d), p)
                fd[i, j] = (v[0] - v[1] - v[2] + v[3]) / (4 * h * h)
        scale = np.abs(H).max()
        assert np.abs(fd - H).max() < 1e-5 * scale, (which, np.abs(fd - H).max(), scale)
