"""Independent oracles for the F2BP equations and the integrators.

``analytic`` and ``newton_euler`` import nothing from ``f2bp_sym``: they are written from first
principles (inertial-frame Newton-Euler rigid-body mechanics, the Kepler problem, the Euler top)
so that the tests can compare the symbolically derived, generated equations against an
independent answer.  ``pysteppers`` holds the line-by-line Python ports of the C steppers
(DOP853, RK4, the Lie-group splitting, the 3x3 eigen-solver), the reference the C is compared
with step for step; it shares only the status codes with the runtime (``f2bp_sym.contract``).
"""
