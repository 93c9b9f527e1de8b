"""ctypes mirror of the C integrator interface ``csrc/f2bp_integrators.h``.

The structures :class:`Options`, :class:`Stats`, :class:`Event` and :class:`EventHit` have the
fields of ``f2bp_options``, ``f2bp_stats``, ``f2bp_event`` and ``f2bp_event_hit`` in the same
order; :func:`declare` sets the argument and result types of every entry point of a loaded
library.  Status and event codes come from :mod:`f2bp_sym.contract` (the C header includes the
generated ``f2bp_contract.h`` printed from the same numbers).
"""

from __future__ import annotations

import ctypes

from ... import contract

__all__ = [
    "BAD_INPUT",
    "BATCH_METHODS",
    "COLLISION",
    "DOP853_PRECISION",
    "EVENT",
    "EVENT_KINDS",
    "GBS_SEQUENCES",
    "MAX_STEPS",
    "NONFINITE",
    "STATUS_NAMES",
    "STEP_TOO_SMALL",
    "SUCCESS",
    "Event",
    "EventHit",
    "Options",
    "Stats",
    "declare",
    "function_pointer",
]

SUCCESS: int = contract.STATUS_CODES["success"]
#: reserved: the C steppers no longer return it (a minimum separation is a terminal event)
COLLISION: int = contract.STATUS_CODES["collision"]
MAX_STEPS: int = contract.STATUS_CODES["max_steps"]
NONFINITE: int = contract.STATUS_CODES["nonfinite"]
STEP_TOO_SMALL: int = contract.STATUS_CODES["step_too_small"]
BAD_INPUT: int = contract.STATUS_CODES["bad_input"]
EVENT: int = contract.STATUS_CODES["event"]
STATUS_NAMES: dict[int, str] = dict(contract.STATUS_NAMES)
EVENT_KINDS: dict[str, int] = dict(contract.EVENT_KINDS)

#: precision modes of f2bp_dop853_set_precision (F2BP_DOP853_AUTO, _PLAIN, _COMPENSATED)
DOP853_PRECISION: dict[str, int] = {"auto": 0, "plain": 1, "compensated": 2}
#: step-number sequences of f2bp_gbs_set_sequence (F2BP_GBS_SEQ_HARMONIC, _BULIRSCH, _ROMBERG)
GBS_SEQUENCES: dict[str, int] = {"harmonic": 0, "bulirsch": 1, "romberg": 2, "odex": 3}

#: methods of the batched driver f2bp_batch_* (F2BP_BATCH_DOP853, _GBS, _RK4)
BATCH_METHODS: dict[str, int] = {"dop853": 0, "gbs": 1, "rk4": 2}

_VP = ctypes.c_void_p
_L = ctypes.c_long
_D = ctypes.c_double
_I = ctypes.c_int


class Stats(ctypes.Structure):
    """``f2bp_stats``: cumulative counters of a stepper, the time reached, the last status and
    the number of event hits waiting in the hit buffer."""

    _fields_ = [
        ("nfev", _L),
        ("nsteps", _L),
        ("naccept", _L),
        ("nreject", _L),
        ("nout", _L),
        ("t", _D),
        ("status", _I),
        ("nhits", _L),
    ]


class Event(ctypes.Structure):
    """``f2bp_event``: kind (EVENT_KINDS), direction (+1, -1, 0), terminal, value, and for
    half-plane events the plane normal and the in-plane direction (inertial frame)."""

    _fields_ = [
        ("kind", _I),
        ("direction", _I),
        ("terminal", _I),
        ("value", _D),
        ("normal", _D * 3),
        ("inplane", _D * 3),
    ]


class EventHit(ctypes.Structure):
    """``f2bp_event_hit``: time, index into the events, direction of the crossing."""

    _fields_ = [("t", _D), ("index", _L), ("direction", _I)]


class Options(ctypes.Structure):
    """``f2bp_options`` (see f2bp_integrators.h for the meaning of each field)."""

    _fields_ = [
        ("rtol", _D),
        ("atol", _D),
        ("h", _D),
        ("hmax", _D),
        ("t_end", _D),
        ("max_steps", _L),
        ("order", _I),
        ("atol_vec", _VP),
        ("error_mask", _VP),
        ("events", _VP),
        ("nevents", _L),
        ("hits", _VP),
        ("hit_y", _VP),
        ("max_hits", _L),
    ]


def _signatures() -> dict[str, tuple[type | None, list[type]]]:
    opt_p = ctypes.POINTER(Options)
    st_p = ctypes.POINTER(Stats)
    run = [_VP, _VP, _VP, _L, _VP, _L, _VP, opt_p, st_p]
    return {
        "f2bp_dop853_work_size": (_L, [_L]),
        "f2bp_dop853_init": (_I, [_VP, _L, _D, _VP]),
        "f2bp_dop853_set_precision": (_I, [_VP, _I]),
        "f2bp_dop853_run": (_I, run),
        "f2bp_dop853_current": (None, [_VP, _L, _VP, _VP]),
        "f2bp_gbs_work_size": (_L, [_L]),
        "f2bp_gbs_init": (_I, [_VP, _L, _D, _VP]),
        "f2bp_gbs_set_sequence": (_I, [_VP, _I]),
        "f2bp_gbs_run": (_I, run),
        "f2bp_gbs_current": (None, [_VP, _L, _VP, _VP]),
        "f2bp_gbs_step_work_size": (_L, [_L, _I]),
        "f2bp_gbs_step": (_I, [_VP, _VP, _L, _VP, _D, _I, _I, _VP, _VP, ctypes.POINTER(_L)]),
        "f2bp_gbs_dense_step_work_size": (_L, [_L, _I]),
        "f2bp_gbs_dense_step": (_I, [_VP, _VP, _L, _VP, _D, _I, _D, _VP, _VP,
                                     ctypes.POINTER(_L)]),
        "f2bp_rk4_work_size": (_L, [_L]),
        "f2bp_rk4_init": (_I, [_VP, _L, _D, _VP]),
        "f2bp_rk4_run": (_I, run),
        "f2bp_rk4_current": (None, [_VP, _L, _VP, _VP]),
        "f2bp_taylor_work_size": (_L, [_L, _I, _L]),
        "f2bp_taylor_init": (_I, [_VP, _L, _I, _L, _D, _VP]),
        "f2bp_taylor_run": (_I, run),
        "f2bp_taylor_current": (None, [_VP, _L, _VP, _VP]),
        "f2bp_splitting_work_size": (_L, []),
        "f2bp_splitting_init": (_I, [_VP, _VP, _VP, _VP, _D]),
        "f2bp_splitting_run": (_I, [_VP, _VP, _VP, _VP, _L, _VP, opt_p, st_p]),
        "f2bp_splitting_current": (None, [_VP, _VP, _VP]),
        "f2bp_sym3_eigen": (None, [_VP, _VP, _VP]),
        "f2bp_batch_work_size": (_L, [_I, _L]),
        "f2bp_batch_init": (_I, [_I, _L, _L, _VP, _VP, _L, _VP, _VP, _I, _VP]),
        "f2bp_batch_current": (_I, [_I, _L, _L, _VP, _VP, _L, _VP, _VP]),
        "f2bp_batch_run": (_I, [_I, _L, _L, _VP, _VP, _L, _VP, _VP, _L, _L, _VP, _L, _VP, _VP,
                                _L, _VP, _VP, _VP, _VP, opt_p, _VP, _VP, _VP, _VP]),
        "f2bp_batch_run_vec": (_I, [_L, _L, _VP, _VP, _L, _VP, _VP, _VP, _L, _L, _VP, _L, _VP,
                                    _VP, _L, _VP, _VP, _VP, _VP, opt_p, _VP, _VP, _VP, _VP]),
    }


def declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    """Set ``argtypes``/``restype`` of every integrator entry point of ``lib``; returns ``lib``
    (idempotent)."""
    if getattr(lib, "_f2bp_integrators_declared", False):
        return lib
    for name, (res, args) in _signatures().items():
        fn = getattr(lib, name)
        fn.restype = res
        fn.argtypes = args
    lib._f2bp_integrators_declared = True
    return lib


def function_pointer(lib: ctypes.CDLL, name: str) -> int:
    """Address of the C function ``name`` in ``lib`` (to pass as an ``f2bp_rhs_fn``)."""
    return ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
