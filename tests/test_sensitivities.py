"""Parameter sensitivities ``S = dz(t)/dq`` (``sensitivities=`` with ``variational=True``,
generated ``dzdot_dp``, ``param_jacobian`` and ``rhs_sensitivity``).

Checked against routes that use no generated parameter derivative:
- central differences of whole trajectories in the parameter, each run on a perturbed
  :class:`~f2bp_sym.Params` built by ``p.replace(...)`` (which recomputes I^-1 from I, so an
  inertia column must carry the chain rule through I^-1 to agree), integrated by the plain C
  stepper on the generated ``rhs``, at two steps a decade apart;
- the generated dense ``d zdot/dp`` against central differences of the generated ``rhs`` in the
  same perturbed parameters;
- the generated ``rhs_sensitivity`` against NumPy products of the generated jacobian.
"""

from __future__ import annotations

import numpy as np
import pytest

import f2bp_sym
from f2bp_sym import Integrator, contract
from f2bp_sym.runtime.app.scenario import load_scenario
from f2bp_sym.runtime.core import backends, steppers
from f2bp_sym.runtime.core.errors import F2BPInputError

NZ = contract.NSTATE
RTOL = 1e-13


def didymos(order: int, duration: float = 0.3):
    """The shipped Didymos scenario over ``duration`` orbits, 11 output times, and the scale of
    each component of z (max |block| of z0; 1 for R)."""
    sc = load_scenario("didymos", {"time.duration": duration, "order": order})
    z0, p, t, _ = sc.build()
    t = np.linspace(t[0], t[-1], 11)
    s = np.ones(NZ)
    for b in contract.STATE_BLOCKS:
        if b.name != "R":
            s[b.slice] = np.abs(z0[b.slice]).max()
    return z0, p, t, s


def perturbed(p, name: str, h: float):
    """``p`` with the physical parameter ``name`` moved by ``h`` through ``Params.replace``
    (symmetric inertia entries move in both triangles; I^-1 is recomputed by Params)."""
    if name in ("G", "m1", "m2"):
        return p.replace(**{name: getattr(p, name) + h})
    if name.startswith("I"):
        a, b = int(name[3]), int(name[5])
        inertia = np.array(getattr(p, name[:2]), dtype=float)
        inertia[a, b] += h
        if a != b:
            inertia[b, a] += h
        return p.replace(**{name[:2]: inertia})
    body = name[:2]
    offset = contract.integral_offsets(p.order)[0 if body == "T1" else 1]
    T = np.array(getattr(p, body), dtype=float)
    T[contract.sensitivity_parameters(p.order)[name] - offset] += h
    return p.replace(**{body: T})


def step_scale(p, name: str) -> float:
    """Size of the parameter (the tensor's norm for an inertia entry; for an inertia integral
    of degree n, ``m a^n`` with the body's radius of gyration ``a = sqrt(|I| / m)``, since
    a symmetric body's odd integrals vanish)."""
    if name.startswith("I"):
        return float(np.linalg.norm(getattr(p, name[:2])))
    if name.startswith("T"):
        m = p.m1 if name[1] == "1" else p.m2
        a = np.sqrt(float(np.linalg.norm(getattr(p, "I" + name[1]))) / m)
        return float(m * a ** sum(int(d) for d in name[3:]))
    return abs(float(p.vector[contract.sensitivity_parameters(p.order)[name]]))


def plain_run(p, z0, t, s) -> np.ndarray:
    """z at ``t`` from the plain dop853 C stepper on the generated rhs."""
    be = backends.get_backend(p.order)
    st = steppers.Dop853(be.lib, be.rhs_ptr, p.vector, z0, t[0], rtol=RTOL, atol=RTOL * s)
    st.t_end = float(t[-1])
    st.hmax = float(t[-1] - t[0])
    y = np.empty((t.size, NZ))
    assert st.advance(t, y) == contract.STATUS_CODES["success"]
    return y


CASES = {2: ("m2", "I2[0,0]", "I2[0,1]", "G"), 4: ("m2", "I2[1,1]", "T2_400", "T2_220")}


@pytest.mark.parametrize("order", sorted(CASES))
def test_sensitivities_match_central_differences_of_trajectories(order):
    z0, p, t, s = didymos(order)
    names = CASES[order]
    sol = f2bp_sym.simulate(z0, p, t, variational=True, sensitivities=names, rtol=RTOL,
                            atol=RTOL * s)
    assert sol.success, sol.message
    assert sol.sensitivity_names == names
    assert sol.sensitivities.shape == (t.size, NZ, len(names))
    np.testing.assert_array_equal(sol.sensitivities[0], 0.0)
    for c, name in enumerate(names):
        q = step_scale(p, name)
        S = sol.sensitivities[:, :, c] * q / s[None, :]  # dz/z_scale per relative dq
        errs = []
        for rel in (1e-3, 1e-4):
            h = rel * q
            fd = (plain_run(perturbed(p, name, h), z0, t, s)
                  - plain_run(perturbed(p, name, -h), z0, t, s)) / (2.0 * h)
            errs.append(float(np.abs(S - fd * q / s[None, :]).max()))
        big = float(np.abs(S).max())
        assert big > 1e-6, name  # the parameter moves the trajectory
        assert errs[1] < 1e-6 * big, (name, errs, big)
        # both steps agree with S (the larger one within its h^2 truncation); the flow is
        # nearly linear in some parameters (T2_400: both errors at the rounding level), so no
        # falloff between the two steps is asserted
        assert errs[0] < 1e-4 * big, (name, errs, big)


@pytest.mark.parametrize(("order", "backend"),
                         [(2, "c"), (2, "numpy"), (4, "c"), (4, "numpy"), (3, "c"), (5, "c"),
                          (6, "c")])
def test_param_jacobian_against_central_differences_of_rhs(order, backend):
    """Every physical column (and the inertia columns' I^-1 chain rule) against the generated
    rhs at perturbed Params; the columns of I^-1 and of the lower triangles are zero."""
    z0, p, _, _ = didymos(order)
    table = contract.sensitivity_parameters(order)
    integrals = [n for n in table if n.startswith("T")]
    # the lowest-degree integrals and the two of the highest degree (body 2's last ones)
    names = [n for n in table if not n.startswith("T")] + integrals[:6] + integrals[-2:]
    for start in range(0, len(names), contract.SENSITIVITY_MAX):
        chunk = names[start:start + contract.SENSITIVITY_MAX]
        x = np.zeros(contract.NIN_PARAM_JACOBIAN)
        x[:NZ] = z0
        x[NZ] = len(chunk)
        x[NZ + 1:NZ + 1 + len(chunk)] = [table[n] for n in chunk]
        out = backends.evaluate("param_jacobian", x, p.vector, backend)
        assert out.shape == (NZ, contract.SENSITIVITY_MAX)
        np.testing.assert_array_equal(out[:, len(chunk):], 0.0)
        for c, name in enumerate(chunk):
            q = step_scale(p, name) or 1.0
            h = 1e-5 * q
            fd = (backends.evaluate("rhs", z0, perturbed(p, name, h).vector)
                  - backends.evaluate("rhs", z0, perturbed(p, name, -h).vector)) / (2 * h)
            scale = float(np.abs(fd).max())
            # the central difference's own rounding, eps |zdot| / h, bounds what it can tell
            # (a column that vanishes at z0 by symmetry, e.g. T2_015, is pure rounding there)
            rounding = 1e-15 * float(np.abs(backends.evaluate("rhs", z0, p.vector)).max()) / h
            assert np.abs(out[:, c] - fd).max() <= 1e-6 * scale + 10 * rounding, name


def test_rhs_sensitivity_is_variational_plus_jacobian_times_s():
    z0, p, _, _ = didymos(4)
    pv = p.vector
    table = contract.sensitivity_parameters(4)
    sel = [table["m2"], table["I2[0,2]"], table["T1_301"]]
    k = len(sel)
    rng = np.random.default_rng(3)
    phi, S = rng.standard_normal((NZ, NZ)), rng.standard_normal((NZ, k))
    y = np.zeros(contract.NSTATE_SENSITIVITY)
    y[:NZ], y[contract.PHI] = z0, phi.ravel()
    k0 = contract.SENSITIVITY_BLOCKS[0].start
    y[k0], y[k0 + 1:k0 + 1 + k] = k, sel
    y[k0 + 1 + k:k0 + 1 + k + NZ * k] = S.ravel()
    x = np.concatenate([z0, [k], sel, np.zeros(contract.SENSITIVITY_MAX - k)])
    cols = backends.evaluate("param_jacobian", x, pv, "numpy")[:, :k]
    jac = backends.evaluate("jacobian", z0, pv, "numpy")
    for backend in ("c", "numpy"):
        out = backends.evaluate("rhs_sensitivity", y, pv, backend)
        np.testing.assert_array_equal(out[:NZ], backends.evaluate("rhs", z0, pv, backend))
        np.testing.assert_array_equal(out[k0:k0 + 1 + k], 0.0)
        ref_phi = jac @ phi
        assert np.abs(out[contract.PHI].reshape(NZ, NZ) - ref_phi).max() \
            <= 1e-13 * np.abs(ref_phi).max()
        ref = jac @ S + cols
        got = out[k0 + 1 + k:k0 + 1 + k + NZ * k].reshape(NZ, k)
        assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()
    # an index outside p gives NaN in C, an error in NumPy: never a wrong column
    y[k0 + 1] = contract.nparams(4)
    assert np.isnan(backends.evaluate("rhs_sensitivity", y, pv, "c")[k0 + 1 + k])
    with pytest.raises(ValueError, match="sel"):
        backends.evaluate("rhs_sensitivity", y, pv, "numpy")


def test_sensitivity_run_keeps_the_plain_steps_state_and_stm():
    z0, p, t, s = didymos(2, duration=1.0)
    opts = {"rtol": 1e-12, "atol": 1e-12 * s}
    var = f2bp_sym.simulate(z0, p, t, variational=True, **opts)
    sens = f2bp_sym.simulate(z0, p, t, variational=True, sensitivities=("m2", "I2"), **opts)
    assert (sens.nsteps, sens.naccept, sens.nreject) == (var.nsteps, var.naccept, var.nreject)
    np.testing.assert_array_equal(sens.z, var.z)
    np.testing.assert_array_equal(sens.stm, var.stm)
    assert sens.sensitivity_names == ("m2", "I2[0,0]", "I2[0,1]", "I2[0,2]", "I2[1,1]",
                                      "I2[1,2]", "I2[2,2]")
    assert var.sensitivities is None and var.sensitivity_names is None


def test_integrator_sensitivities_restart_at_zero_on_assignment():
    z0, p, t, s = didymos(2)
    integ = Integrator(z0, p, variational=True, sensitivities=["I2[2,1]"], rtol=RTOL,
                       atol=RTOL * s)
    assert integ.sensitivity_names == ("I2[1,2]",)
    np.testing.assert_array_equal(integ.sensitivities, np.zeros((NZ, 1)))
    integ.propagate_until(float(t[5]))
    assert np.abs(integ.sensitivities).max() > 0
    integ.z = integ.z
    np.testing.assert_array_equal(integ.sensitivities, np.zeros((NZ, 1)))
    np.testing.assert_array_equal(integ.stm, np.eye(NZ))
    assert Integrator(z0, p, variational=True).sensitivities is None


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"sensitivities": ("m3",)}, "'m3'"),
        ({"sensitivities": ("I2_inv",)}, "I2_inv"),
        ({"sensitivities": ("T2_300",)}, "T2_300"),
        ({"sensitivities": ("T2",)}, "T2"),
        ({"sensitivities": ("m2", "m2")}, "twice"),
        ({"sensitivities": ("I2[0,1]", "I2[1,0]")}, "twice"),
        ({"sensitivities": ("m2", 3)}, r"sensitivities\[1\]"),
        ({"sensitivities": ()}, "non-empty"),
        ({"sensitivities": ("m2",), "variational": False}, "variational=True"),
    ],
)
def test_sensitivity_refusals_name_the_argument(kwargs, needle):
    z0, p, _, _ = didymos(2)
    kw = {"variational": True, **kwargs}
    with pytest.raises(F2BPInputError, match=needle):
        Integrator(z0, p, **kw)


def test_too_many_sensitivities_are_refused():
    z0, p, _, _ = didymos(4)
    with pytest.raises(F2BPInputError, match="at most"):
        Integrator(z0, p, variational=True, sensitivities=("T1", "T2"))
