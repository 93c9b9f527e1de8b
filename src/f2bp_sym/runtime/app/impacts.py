"""Runs with impacts: the scenario's ``[[impact]]`` impulses applied between integrator steps.

One :class:`~f2bp_sym.runtime.core.integrator.Integrator` carries the whole run: it stops
exactly at each impact (``propagate_until`` the impact time, or a terminal periapsis /
apoapsis / half-plane event for event-triggered impacts), the state is replaced by
:func:`~f2bp_sym.runtime.core.impact.kinetic_impact` (writing ``Integrator.z`` restarts the
step at the impact time) and the run continues; the pieces of output are joined into one
:class:`~f2bp_sym.runtime.core.solution.Solution`. A non-terminal sidereal half-plane event
(:func:`~f2bp_sym.runtime.core.orbit.sidereal_event`) is added when the attitude is
integrated, so the sidereal periods before and after each impact can be measured
(:func:`period_change`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import contract
from ..core.events import Event
from ..core.impact import kinetic_impact
from ..core.integrator import Integrator
from ..core.orbit import (
    SIDEREAL_EVENT_NAME,
    libration_angle,
    libration_summary,
    orbit_elements,
    sidereal_event,
    sidereal_periods,
    spin_periods,
)
from ..core.solution import Solution
from .scenario.impacts import ImpactSpec

__all__ = ["AppliedImpact", "PeriodChange", "impact_after", "period_change", "run_with_impacts"]

_TRIGGER_PREFIX = "impact-trigger:"


@dataclass(frozen=True)
class AppliedImpact:
    """An impact applied during the run: its spec, the time, the state before and after
    (y = [z, R1] when the attitude is integrated, else z)."""

    spec: ImpactSpec
    t: float
    before: np.ndarray
    after: np.ndarray


def _trigger_event(spec: ImpactSpec, k: int, z0: np.ndarray) -> Event:
    name = f"{_TRIGGER_PREFIX}{k}"
    if spec.at == "periapsis":
        return Event.radial_velocity(direction=1, terminal=True, name=name)
    if spec.at == "apoapsis":
        return Event.radial_velocity(direction=-1, terminal=True, name=name)
    ev = sidereal_event(z0)
    return Event.half_plane(ev.normal, ev.inplane, direction=1, terminal=True, name=name)


def impact_after(spec: ImpactSpec, y: np.ndarray, params: Any) -> np.ndarray:
    """The state just after the impulse ``spec`` applied to ``y`` (z, or [z, R1]):
    :func:`~f2bp_sym.runtime.core.impact.kinetic_impact` with the spec's fields."""
    return kinetic_impact(y, params, dv=spec.dv, momentum=spec.momentum,
                          beta=spec.beta if spec.momentum is not None else 1.0,
                          point=spec.point,
                          ejecta_direction=spec.ejecta_direction if spec.momentum is not None
                          else None, frame=spec.frame)


def _apply(integ: Integrator, spec: ImpactSpec, params: Any, attitude: bool) -> AppliedImpact:
    y = integ.z if not attitude else np.concatenate([integ.z, integ.R1.ravel()])
    after = impact_after(spec, y, params)
    integ.z = after[: contract.NSTATE]
    return AppliedImpact(spec=spec, t=float(integ.t), before=y, after=after)


def run_with_impacts(z0: Any, params: Any, t_eval: Any, impacts: Sequence[ImpactSpec], *,
                     progress: Callable[[float, float], Any] | None = None,
                     reconstruct: bool = False,
                     events: Sequence[Event] = (), **kwargs: Any
                     ) -> tuple[Solution, list[AppliedImpact]]:
    """Integrate like :func:`f2bp_sym.simulate` (same keywords) with the impulses applied;
    returns the joined Solution and the impacts applied (in order). ``progress(t, fraction)`` is
    called between chunks (the CLI's stop-signal check and bar)."""
    t_eval = np.asarray(t_eval, dtype=float)
    z0 = np.asarray(z0, dtype=float)
    evs = list(events)
    if reconstruct:
        evs.append(sidereal_event(z0))
    for k, spec in enumerate(impacts):
        if spec.at is not None:
            evs.append(_trigger_event(spec, k, z0))
    t0 = kwargs.pop("t0", None)
    integ = Integrator(z0, params, kwargs.pop("method", "dop853"),
                       t0=float(t_eval[0]) if t0 is None else t0, attitude=reconstruct,
                       events=tuple(evs), **kwargs)
    cb = progress  # called between chunks with (t, fraction of the current part)
    pending = list(enumerate(impacts))
    pieces: list[Solution] = []
    applied: list[AppliedImpact] = []
    grid = t_eval
    status = "success"
    while True:
        if pending and pending[0][1].at is None:
            k, spec = pending[0]
            part = grid[grid <= spec.time]
            if part.size:
                sol = integ.propagate_grid(part, progress=cb)
                pieces.append(sol)
                grid = grid[sol.t.size:]
                if sol.status not in ("success", "event"):
                    status = sol.status
                    break
                if sol.status == "event" and sol.t.size < part.size:
                    continue  # stopped by another impact's trigger before reaching the time
            if integ.t < spec.time:
                st = integ.propagate_until(spec.time)
                if st not in ("success", "event"):
                    status = st
                    break
                if integ.t < spec.time:
                    continue
            applied.append(_apply(integ, spec, params, reconstruct))
            pending.pop(0)
            continue
        if not grid.size:
            break
        sol = integ.propagate_grid(grid, progress=cb)
        pieces.append(sol)
        grid = grid[sol.t.size:]
        if sol.status != "event":
            status = sol.status
            break
        rec = integ.events[-1]
        if pending and rec.name == f"{_TRIGGER_PREFIX}{pending[0][0]}" \
                and rec.t >= pending[0][1].time:
            applied.append(_apply(integ, pending[0][1], params, reconstruct))
            pending.pop(0)
    return _join(pieces, integ, z0, params, status), applied


def _join(pieces: list[Solution], integ: Integrator, z0: np.ndarray, params: Any,
          status: str) -> Solution:
    t = np.concatenate([s.t for s in pieces]) if pieces else np.empty(0)
    z = np.concatenate([s.z for s in pieces]) if pieces else np.empty((0, contract.NSTATE))
    R1 = None
    if pieces and pieces[0].R1 is not None:
        R1 = np.concatenate([s.R1 for s in pieces])
    last = pieces[-1] if pieces else None
    events = [e for e in integ.events if not e.name.startswith(_TRIGGER_PREFIX)]
    return Solution(
        t=t, z=z, status="success" if status == "event" else status,
        message="" if last is None else last.message,
        method=integ.method,
        backend=last.backend if last else "",
        nfev=sum(s.nfev for s in pieces), nsteps=sum(s.nsteps for s in pieces),
        naccept=sum(s.naccept for s in pieces), nreject=sum(s.nreject for s in pieces),
        t_reached=float(integ.t), params=params, z0=z0, R1=R1, events=events)


@dataclass(frozen=True)
class PeriodChange:
    """Sidereal periods measured from the half-plane crossings before and after an impact
    (means over the complete revolutions on each side; nan when there are none) and the
    osculating Keplerian periods just before and after it."""

    t: float
    before: float
    after: float
    n_before: int
    n_after: int
    osculating_before: float
    osculating_after: float

    @property
    def change(self) -> float:
        return self.after - self.before


def period_change(sol: Solution, impact: AppliedImpact, params: Any,
                  t_next: float | None = None) -> PeriodChange:
    """Sidereal periods of the revolutions completed before ``impact.t`` and between it and
    ``t_next`` (the next impact, default the end), from the run's sidereal events (defined at
    the run's initial state, so its start ``sol.t[0]`` is the first crossing)."""
    mid, periods = sidereal_periods(sol.events, SIDEREAL_EVENT_NAME,
                                    t0=float(sol.t[0]) if sol.t.size else None)
    starts = mid - periods / 2
    ends = mid + periods / 2
    t_end = np.inf if t_next is None else t_next
    pre = periods[ends <= impact.t]
    post = periods[(starts >= impact.t) & (ends <= t_end)]
    osc = orbit_elements(np.stack([impact.before, impact.after]), params).period
    nan = float("nan")
    return PeriodChange(t=impact.t, before=float(pre.mean()) if pre.size else nan,
                        after=float(post.mean()) if post.size else nan, n_before=pre.size,
                        n_after=post.size, osculating_before=float(osc[0]),
                        osculating_after=float(osc[1]))


def run_scenario(scen: Any, z0: Any, params: Any, t_eval: Any, kwargs: dict[str, Any],
                 progress: Callable[[float, float], Any] | None = None
                 ) -> tuple[Solution, list[AppliedImpact]]:
    """:func:`run_with_impacts` for a loaded scenario (its ``impacts``, ``build()`` values)."""
    return run_with_impacts(z0, params, t_eval, scen.impacts, progress=progress, **kwargs)


def impact_report(sol: Solution, applied: Sequence[AppliedImpact], params: Any,
                  time_s: float, time_unit: str) -> list[str]:
    """Lines for the terminal: per impact, the sidereal periods before and after it (hours)
    and the change in minutes, plus the osculating periods; ``time_s``: seconds per time unit."""
    lines = []
    for k, imp in enumerate(applied):
        t_next = applied[k + 1].t if k + 1 < len(applied) else None
        pc = period_change(sol, imp, params, t_next)
        h = time_s / 3600.0
        lines.append(f"impact {imp.spec.name!r} at t = {imp.t:.6g} {time_unit}")
        if np.isfinite(pc.before) and np.isfinite(pc.after):
            lines.append(f"  sidereal period before {pc.before * h:.5f} h ({pc.n_before} orbits), "
                         f"after {pc.after * h:.5f} h ({pc.n_after} orbits): change "
                         f"{pc.change * time_s / 60.0:+.3f} min")
        else:
            lines.append("  sidereal period: needs complete orbits before and after the impact "
                         "and [output] reconstruct = true")
        lines.append(f"  osculating Keplerian period (G(m1+m2)) {pc.osculating_before * h:.5f} h "
                     f"-> {pc.osculating_after * h:.5f} h: change "
                     f"{(pc.osculating_after - pc.osculating_before) * time_s / 60.0:+.3f} min")
        spins = spin_periods(np.stack([imp.before[: contract.NSTATE],
                                       imp.after[: contract.NSTATE]]), params)[1]
        lines.append(f"  body 2 spin period {spins[0] * h:.5f} h -> {spins[1] * h:.5f} h")
        keep = (sol.t >= imp.t) & (sol.t <= (np.inf if t_next is None else t_next))
        if keep.sum() >= 3:
            lib = libration_summary(sol.t[keep], libration_angle(sol.z[keep]))
            lines.append(f"  libration after it: amplitude {np.degrees(lib.amplitude):.3f} deg "
                         f"(half the peak-to-peak range over {keep.sum()} outputs)")
    return lines
