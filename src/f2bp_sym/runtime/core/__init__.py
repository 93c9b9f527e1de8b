"""Runtime core: parameters, backends, the C build, steppers and integrators."""
