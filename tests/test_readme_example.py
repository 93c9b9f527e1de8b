"""The README's worked Integrator example runs as printed, and its answer is physics: a
tangential impulse dv on a near-circular orbit changes the period by dT/T = 3 dv / v
(vis-viva: da/a = 2 dv/v, Kepler's third law: dT/T = 3/2 da/a)."""

from __future__ import annotations

import math
import re

import numpy as np
from conftest import ROOT


def _example() -> str:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    (code,) = [b for b in blocks if "Integrator(" in b and "propagate_grid" in b]
    return code


def test_readme_integrator_example(capsys):
    ns: dict = {}
    exec(compile(_example(), "README.md", "exec"), ns)  # our own documentation
    printed = capsys.readouterr().out
    assert "sidereal periods [h]:" in printed
    t = ns["t"]
    periods = np.diff(t)
    before, after = periods[:4], periods[5:]
    assert periods.size == 9 and ns["sol"].success
    # each block of periods is steady (the system is near a relative equilibrium)
    assert np.ptp(before) < 1e-4 * before.mean() and np.ptp(after) < 1e-3 * after.mean()
    z0 = ns["z0"]
    r = float(np.linalg.norm(z0[ns["contract"].GAMMA]))
    v = 2.0 * math.pi * r / before.mean()
    predicted = 3.0 * 1e-3 / v  # dT / T for dv = 1 mm/s against the motion (shorter)
    measured = (before.mean() - after.mean()) / before.mean()
    assert abs(measured - predicted) < 0.15 * predicted, (measured, predicted)
