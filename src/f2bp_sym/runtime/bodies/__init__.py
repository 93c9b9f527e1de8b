"""Bodies: mesh I/O and validation, inertia integrals, quadrature, the exact mutual potential."""
