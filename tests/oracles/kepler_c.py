"""The Kepler problem as a C right-hand side for the steppers' tests: ``y = [r, v]`` (6),
``ydot = [v, -mu r / |r|^3]`` with ``mu = p[0]`` (an ``f2bp_rhs_fn``), written by hand apart
from the generated code, so that the steppers can be checked against the exact Kepler orbit."""

from __future__ import annotations


def kepler_source(name: str) -> str:
    """C99 source defining ``void name(const double *y, const double *p, double *out)``."""
    return f"""
#include <math.h>
void {name}(const double *y, const double *p, double *out);
/* Kepler problem in Cartesian coordinates, mu = p[0] */
void {name}(const double *y, const double *p, double *out)
{{
    const double r2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2], r3 = r2 * sqrt(r2);
    int i;
    for (i = 0; i < 3; ++i) {{
        out[i] = y[3 + i];
        out[3 + i] = -p[0] * y[i] / r3;
    }}
}}
"""
