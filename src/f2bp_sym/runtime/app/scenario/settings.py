"""Run settings of a scenario: the output time grid ([time]), the integrator ([integrator])
and the output options ([output])."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .... import contract
from .fields import Reader

__all__ = [
    "BACKENDS",
    "DEFAULT_N_OUTPUTS",
    "DURATION_UNITS",
    "FIXED_STEP",
    "METHODS",
    "IntegratorSettings",
    "integrator_settings",
    "reconstruct_setting",
    "scaled_atol",
    "time_grid",
]

METHODS = contract.METHODS
BACKENDS = contract.BACKENDS
FIXED_STEP = ("rk4", "splitting")
DEFAULT_N_OUTPUTS = 1001
#: units of time.duration (and time.output_step) besides "orbits" and "time_units", in s
DURATION_UNITS = {
    "s": 1.0, "seconds": 1.0, "min": 60.0, "minutes": 60.0, "h": 3600.0, "hours": 3600.0,
    "d": 86400.0, "days": 86400.0,
}


def time_grid(f: Reader, tt: dict, period: float | None, T: float) -> tuple[float, np.ndarray]:
    """``(duration, t_eval)`` in time units from the [time] table ``tt``; ``period``: the
    orbital period at t0 (None if unbound), ``T``: seconds per time unit."""
    dur = f.number(tt, "time", "duration", required=True)
    if not dur > 0:
        raise f.err(f"time.duration must be > 0, got {tt['duration']!r}")
    unit = f.string(tt, "time", "unit", "time_units",
                    choices=(*DURATION_UNITS, "orbits", "time_units"))
    if unit == "orbits":
        if period is None:
            raise f.err("time.unit = \"orbits\" needs a bound initial orbit")
        scale = period
    elif unit == "time_units":
        scale = 1.0
    else:
        scale = DURATION_UNITS[unit] / T
    duration = dur * scale
    given = [k for k in ("outputs_per_orbit", "n_outputs", "output_step") if k in tt]
    if len(given) > 1:
        raise f.err(f"give only one of time.{', time.'.join(given)}")
    if "outputs_per_orbit" in tt:
        k = f.integer(tt, "time", "outputs_per_orbit", minimum=1)
        if period is None:
            raise f.err("time.outputs_per_orbit needs a bound initial orbit")
        n = max(2, int(math.ceil(duration / period * k - 1e-9)) + 1)
    elif "output_step" in tt:
        step = f.number(tt, "time", "output_step", positive=True) * scale
        if step > duration:
            raise f.err(f"time.output_step = {tt['output_step']!r} exceeds the duration")
        n = int(math.floor(duration / step * (1.0 + 1e-12))) + 1
        t = np.arange(n) * step
        if duration - t[-1] > 1e-9 * step:
            t = np.append(t, duration)
        return duration, t
    else:
        n = f.integer(tt, "time", "n_outputs", DEFAULT_N_OUTPUTS, minimum=2)
    if n > 50_000_000:
        raise f.err(f"too many outputs ({n}); raise time.output_step")
    return duration, np.linspace(0.0, duration, n)


def _atol(f: Reader, it: dict) -> float | str | tuple[float, ...]:
    v = it.get("atol", 1e-12)
    if isinstance(v, str):
        if v != "scaled":
            raise f.err(f"integrator.atol = {v!r}: use a number, 21 numbers or \"scaled\"")
        return v
    if isinstance(v, list):
        arr = f.vector(it, "integrator", "atol", contract.NSTATE)
        if not np.all(arr > 0):
            raise f.err(f"integrator.atol must be positive, got {v!r}")
        return tuple(float(x) for x in arr)
    return f.number(it, "integrator", "atol", 1e-12, positive=True)


def _min_separation(f: Reader, it: dict, radii: tuple[float | None, float | None]
                    ) -> float | None:
    v = it.get("min_separation", "bounding")
    r1, r2 = radii
    if v is False:
        return None
    if v == "bounding":
        if r1 is None or r2 is None:
            if "min_separation" in it:
                raise f.err("integrator.min_separation = \"bounding\" needs semi_axes, "
                            "radius or shape for both bodies")
            return None
        return r1 + r2
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise f.err(f"integrator.min_separation must be a distance, \"bounding\" or "
                    f"false, got {v!r}")
    return f.number(it, "integrator", "min_separation", nonneg=True) or None


class IntegratorSettings:
    """The validated [integrator] table: ``method``, ``rtol``, ``atol`` (a number, "scaled" or
    21 numbers), ``h`` (None for adaptive methods without a step), ``backend`` and
    ``min_separation`` (None: no collision check)."""

    def __init__(self, method: str, rtol: float, atol: float | str | tuple[float, ...],
                 h: float | None, backend: str, min_separation: float | None) -> None:
        self.method = method
        self.rtol = rtol
        self.atol = atol
        self.h = h
        self.backend = backend
        self.min_separation = min_separation


def integrator_settings(f: Reader, it: dict, *, period: float | None,
                        radii: tuple[float | None, float | None],
                        separation: float) -> IntegratorSettings:
    """Read the [integrator] table ``it``; ``radii``: the bodies' bounding radii (None if
    unknown) for ``min_separation = "bounding"``; ``separation``: |Gamma| at t0, which must be
    above the collision distance."""
    method = f.string(it, "integrator", "method", "dop853", choices=METHODS)
    rtol = f.number(it, "integrator", "rtol", 1e-12, positive=True)
    atol = _atol(f, it)
    h = f.number(it, "integrator", "h", None, positive=True)
    spo = f.integer(it, "integrator", "steps_per_orbit", None, minimum=1)
    if h is not None and spo is not None:
        raise f.err("give only one of integrator.h and integrator.steps_per_orbit")
    if spo is not None:
        if period is None:
            raise f.err("integrator.steps_per_orbit needs a bound orbit (no period)")
        h = period / spo
    if method in FIXED_STEP and h is None:
        raise f.err(f"integrator.method = {method!r} needs a step: integrator.h (time "
                    "units) or integrator.steps_per_orbit")
    backend = f.string(it, "integrator", "backend", "c", choices=BACKENDS)
    min_sep = _min_separation(f, it, radii)
    if min_sep is not None and separation <= min_sep:
        raise f.err(f"initial separation {separation:.6g} is not above the collision distance "
                    f"integrator.min_separation = {min_sep:.6g}")
    return IntegratorSettings(method, rtol, atol, h, backend, min_sep)


def reconstruct_setting(f: Reader, outt: dict) -> bool:
    """``output.reconstruct`` (default true): also integrate body 1's attitude R1."""
    reconstruct = outt.get("reconstruct", True)
    if not isinstance(reconstruct, bool):
        raise f.err(f"output.reconstruct must be true or false, got {reconstruct!r}")
    return reconstruct


def scaled_atol(rtol: float, z0: np.ndarray, Gamma: np.ndarray, velocity: np.ndarray,
                I2: np.ndarray) -> np.ndarray:
    """``atol = "scaled"``: rtol times each state block's size at t0 (R: 1, |Pi1|, |Pi2| (at
    least tr(I2)/3 times the orbital rate), |Gamma|, |P|; a zero size counts as 1), one value
    per component of z."""
    h = np.linalg.norm(np.cross(Gamma, velocity))
    n = float(h / (Gamma @ Gamma))  # orbital angular rate
    size = {"R": 1.0, "Pi1": float(np.linalg.norm(z0[contract.PI1]))}
    size["Pi2"] = max(float(np.linalg.norm(z0[contract.PI2])), np.trace(I2) / 3.0 * n)
    size["Gamma"] = float(np.linalg.norm(z0[contract.GAMMA]))
    size["P"] = float(np.linalg.norm(z0[contract.P]))
    sizes: list[Any] = [size[b.name] for b in contract.STATE_BLOCKS]
    reps = [b.size for b in contract.STATE_BLOCKS]
    vec = np.repeat([x if x > 0 else 1.0 for x in sizes], reps)
    return rtol * vec
