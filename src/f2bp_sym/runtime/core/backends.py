"""Backends: the generated NumPy and C code.

* :class:`NumpyBackend` imports ``f2bp_sym._generated.f2bp_o{N}_numpy``.
* :class:`CBackend` loads the shared library of an order built by ``pip install .``, or compiles
  it at first use (:mod:`.cbuild`, cached), from ``f2bp_o{N}.c`` (in the folder of the package
  ``f2bp_sym._generated``) with the integrator sources of ``csrc/``
  (:func:`~f2bp_sym.runtime.core.cbuild.library_inputs`); loaded with ctypes. The
  attitude-augmented right-hand side is the generated ``f2bp_o{N}_rhs_attitude``.
* :func:`select_system` picks the C kernel of the system ``rhs`` for the parameters: the
  specialised ``rhs_sym`` (generated with the entries
  :func:`f2bp_sym.contract.reflection_zero_params` of p fixed to 0, fewer operations) when
  all of them are exactly 0 in p, else the general ``rhs``, which stays the reference
  (``$F2BP_SYM_KERNEL=general`` or ``kernel="general"`` forces it). The C backend's
  ``evaluate("rhs", ...)`` and ``system_ptr`` (given p), hence the C integrators, go through
  it; the generated C functions that evaluate the rhs first (``rhs_attitude``,
  ``rhs_variational``, ...) apply the same rule in C (``f2bp_oN_rhs_auto``), so they agree
  with the plain rhs bit for bit. The NumPy backend runs the general ``rhs``.
* :func:`get_backend` returns a cached backend; ``"c"`` falls back to ``"numpy"`` with a one-line
  warning when no C compiler is available (a failing compilation is raised, never hidden).

The C steppers that drive a :class:`CBackend`'s functions are in :mod:`.steppers` (the whole
stepping loop runs in C); without a compiler the integrators run SciPy's DOP853 on the NumPy
backend (:mod:`.fallback`).
"""

from __future__ import annotations

import _thread
import ctypes
import importlib
import importlib.util
import os
import warnings
from types import ModuleType
from typing import Any

import numpy as np

from ... import contract
from . import cabi, cbuild
from .errors import F2BPInputError
from .params import GENERATED_PACKAGE, Params, nparams
from .steppers import CSRC

__all__ = [
    "CBackend",
    "GeneratedCodeMissing",
    "KERNELS",
    "KERNEL_ENV",
    "NumpyBackend",
    "clear_backends",
    "evaluate",
    "get_backend",
    "resolve_params",
    "select_system",
]



class GeneratedCodeMissing(ImportError):
    """The generated code for the requested order is not there (run ``make derive``)."""


# --------------------------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------------------------


#: raw parameter vectors already validated (their bytes -> the Params built from them)
_VALIDATED: dict[bytes, Params] = {}
_VALIDATED_MAX = 64


def resolve_params(p: Any) -> tuple[int, np.ndarray]:
    """(order, parameter vector) from a :class:`Params` or a raw vector of length NPARAMS(N).

    A raw vector is validated as fully as a :class:`Params` (:meth:`Params.from_vector`: errors
    name the entry, e.g. ``p[1] (m1)``) and replaced by that Params' read-only vector (equal to
    it for a vector taken from a Params); validated vectors are remembered by value, so
    repeated calls with the same values cost one look-up."""
    if isinstance(p, Params):
        return p.order, p.vector
    if isinstance(p, np.ndarray) and p.dtype == np.float64 and p.ndim == 1:
        key = p.tobytes()
        hit = _VALIDATED.get(key)
        if hit is not None:
            return hit.order, hit.vector
    else:
        key = None
    params = Params.from_vector(p)
    if key is None:
        key = params.vector.tobytes()
    if len(_VALIDATED) >= _VALIDATED_MAX:
        _VALIDATED.clear()
    _VALIDATED[key] = params
    return params.order, params.vector


def evaluate(name: str, z: Any, p: Any, backend: str = "c", kernel: str | None = None) -> Any:
    """One generated function (``name`` in :data:`f2bp_sym.contract.FUNCTIONS`) at one state
    (``nin``,) or a batch (n, ``nin``) for a :class:`Params` or a raw parameter vector (the
    public ``f2bp_sym.rhs`` etc.); output shape ``shape`` or (n, *``shape``). ``kernel``
    ``"general"``: the general program even where :func:`select_system` would pick a
    specialised one (for results that must come from the program of the generated jacobian)."""
    order, vec = resolve_params(p)
    be = get_backend(order, backend)
    if kernel == "general" and isinstance(be, CBackend):
        return be.evaluate(name, z, vec, general=True)
    return be.evaluate(name, z, vec)


# --------------------------------------------------------------------------------------------
# kernel choice
# --------------------------------------------------------------------------------------------


#: kernel choices of :func:`select_system`: ``"auto"`` (the specialised kernel when p allows
#: it) or ``"general"`` (always the general one)
KERNELS: tuple[str, ...] = ("auto", "general")
#: environment variable with the default kernel choice (one of :data:`KERNELS`)
KERNEL_ENV = "F2BP_SYM_KERNEL"
#: systems with a kernel specialised for reflection-symmetric bodies
_SPECIALISED = {"rhs": "rhs_sym"}
_ZERO_ENTRIES: dict[int, np.ndarray] = {}


def _zero_entries(order: int) -> np.ndarray:
    idx = _ZERO_ENTRIES.get(order)
    if idx is None:
        idx = np.asarray(contract.reflection_zero_params(order), dtype=np.intp)
        _ZERO_ENTRIES[order] = idx
    return idx


def select_system(name: str, order: int, p: Any, kernel: str | None = None) -> str:
    """The generated function to run for the system ``name`` at the parameters ``p`` (one
    vector, or one row per state): ``"rhs_sym"`` for ``name == "rhs"`` when every entry
    :func:`f2bp_sym.contract.reflection_zero_params` ``(order)`` of p (of every row) is exactly 0
    (both bodies symmetric under the reflections of their body frames), else ``name``.
    ``kernel`` (default ``$F2BP_SYM_KERNEL``, else ``"auto"``): ``"general"`` always gives
    ``name``. A pure function of p: call it again when p changes."""
    mode = kernel if kernel is not None else os.environ.get(KERNEL_ENV) or "auto"
    if mode not in KERNELS:
        where = "kernel" if kernel is not None else f"${KERNEL_ENV}"
        raise F2BPInputError(f"{where} must be one of {KERNELS}, got {mode!r}")
    special = _SPECIALISED.get(name)
    if special is None or mode == "general":
        return name
    v = np.asarray(p, dtype=np.float64)
    idx = _zero_entries(order)
    if v.shape[-1] < nparams(order):
        raise F2BPInputError(f"p must have at least {nparams(order)} entries for order "
                             f"{order}, got shape {v.shape}")
    sel = v[..., idx]
    return special if bool(np.all(sel == 0.0)) else name


# --------------------------------------------------------------------------------------------
# ctypes plumbing
# --------------------------------------------------------------------------------------------


_VP = ctypes.c_void_p
_L = ctypes.c_long


def _ptr(arr: np.ndarray) -> int:
    """Address of a C-contiguous float64 array (the caller keeps ``arr`` alive)."""
    if arr.dtype != np.float64 or not arr.flags.c_contiguous:
        raise TypeError("internal error: expected a C-contiguous float64 array")
    return arr.ctypes.data


# --------------------------------------------------------------------------------------------
# backends
# --------------------------------------------------------------------------------------------


_F64 = np.dtype(np.float64)
_FUNCTIONS = contract.FUNCTIONS
#: ctypes input and output buffers of the scalar calls (np.frombuffer: no address look-up)
_INBUF = {f.name: ctypes.c_double * f.nin for f in _FUNCTIONS.values()}
_OUTBUF = {f.name: ctypes.c_double * f.nout for f in _FUNCTIONS.values()}


def _function(name: str) -> contract.Function:
    try:
        return _FUNCTIONS[name]
    except KeyError:
        raise F2BPInputError(
            f"no generated function {name!r}; functions: {tuple(_FUNCTIONS)}"
        ) from None


def _check_z(z: Any, nin: int) -> np.ndarray:
    """``z`` as a C-contiguous float64 array of shape (nin,) or (n, nin)."""
    try:
        arr = np.ascontiguousarray(z, dtype=np.float64)
    except (TypeError, ValueError):
        raise F2BPInputError(
            f"z must be an array of shape ({nin},) or (n, {nin}), got {z!r}"
        ) from None
    if not (arr.shape == (nin,) or (arr.ndim == 2 and arr.shape[1] == nin)):
        raise F2BPInputError(f"z must have shape ({nin},) or (n, {nin}), got shape {arr.shape}")
    return arr


def _shaped(fn: contract.Function, out: np.ndarray, batch: bool) -> np.ndarray:
    """Generated outputs in the contract's shape: ``fn.shape`` per state (a scalar for ())."""
    if batch:
        return out.reshape((-1, *fn.shape))
    return out.reshape(fn.shape)[()] if not fn.shape else out.reshape(fn.shape)


class NumpyBackend:
    """Generated NumPy code of one order."""

    name = "numpy"

    def __init__(self, order: int) -> None:
        self.order = order
        modname = f"{GENERATED_PACKAGE}.f2bp_o{order}_numpy"
        try:
            self.module: ModuleType = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
            raise GeneratedCodeMissing(
                f"generated NumPy code {modname} not found: run `make derive` "
                f"(orders in [tool.f2bp-sym] of pyproject.toml)"
            ) from None
        self.nparams = nparams(order)
        for attr, want in (("NPARAMS", self.nparams), ("NSTATE", contract.NSTATE),
                           ("ORDER", order)):
            got = getattr(self.module, attr, want)
            if got != want:
                raise GeneratedCodeMissing(f"{modname}.{attr} = {got}, expected {want}")

    def evaluate(self, name: str, z: Any, p: np.ndarray) -> np.ndarray:
        spec = _function(name)
        arr = _check_z(z, spec.nin)
        out = np.asarray(getattr(self.module, name)(arr, p), dtype=np.float64)
        return _shaped(spec, out, arr.ndim == 2)

    # plain callables for the NumPy steppers
    def system_fn(self, name: str, p: np.ndarray):
        """``y -> ydot``: the generated right-hand side ``name`` (a system of
        :data:`f2bp_sym.contract.FUNCTIONS`: ``rhs``, ``rhs_attitude``, ``rhs_tidal`` at
        ``p = [p, tide]``, ``rhs_solar``, ...) at the parameters ``p`` (the NumPy backend
        always runs the function named; ``rhs_sym`` only when asked for)."""
        fn = getattr(self.module, name)
        return lambda y: np.asarray(fn(y, p), dtype=np.float64)

    def rhs_fn(self, p: np.ndarray):
        """``z -> zdot``: the generated ``rhs``."""
        return self.system_fn("rhs", p)

    def rhs_attitude_fn(self, p: np.ndarray):
        """``y -> [zdot, R1 hat(Omega1)]``: the generated ``rhs_attitude``."""
        return self.system_fn("rhs_attitude", p)

    def potential_fn(self, p: np.ndarray):
        pot = self.module.potential
        return lambda z: np.asarray(pot(z, p), dtype=np.float64)


class CBackend:
    """Generated C code of one order compiled with the integrators (ctypes)."""

    name = "c"
    #: instruction set of the batched rhs (``f2bp_oN_rhs_vec``): 2 AVX2, 0 the compiler flags'
    #: baseline, -1 the scalar loop (code generated without the vectorised kernel)
    vec_isa: int = -1
    #: whether the library has the specialised kernels (``f2bp_oN_rhs_sym``) to choose from
    has_sym: bool = False

    def __init__(self, order: int) -> None:
        self.order = order
        self.nparams = nparams(order)
        N = order
        try:  # the one source list, shared with the install-time build (cbuild.prebuild)
            src, hdr = cbuild.library_inputs(N, cbuild.package_folder(GENERATED_PACKAGE), CSRC)
        except FileNotFoundError as exc:
            raise GeneratedCodeMissing(f"generated C code of order {N} not found in "
                                       f"{GENERATED_PACKAGE}: run `make derive` ({exc})") from None
        # built by `pip install .` from these very inputs? then no compiler is needed
        prebuilt = cbuild.prebuilt_library(f"f2bp_o{N}", cbuild.inputs_digest(src, hdr),
                                           cbuild.PREBUILT_DIR)
        if prebuilt is None:  # compile at first use (cached)
            cbuild.find_compiler()  # CompilerNotFoundError first: the caller falls back to NumPy
        # checked against its size/hash record, rebuilt once if damaged or unloadable
        self.lib = cabi.declare(cbuild.load_built_library(f"f2bp_o{N}", src, headers=hdr,
                                                          prebuilt=prebuilt))
        self._fn = {}
        self._scalar = {}
        self._batch = {}
        for fname in _FUNCTIONS:
            fn = getattr(self.lib, f"f2bp_o{N}_{fname}")
            fn.restype = None
            fn.argtypes = [_VP, _VP, _VP]
            self._fn[fname] = fn
            # the same function without argtypes, for ctypes buffers only (no conversions)
            sfn = self.lib[f"f2bp_o{N}_{fname}"]
            sfn.restype = None
            self._scalar[fname] = sfn
            bfn = getattr(self.lib, f"f2bp_o{N}_{fname}_batch")
            bfn.restype = None
            bfn.argtypes = [_L, _VP, _VP, _VP]
            self._batch[fname] = bfn
        # batches of rhs: the generated kernel vectorised across states (bit for bit the
        # scalar rhs; AVX2 chosen in C by the CPU's features); vec_isa: 2 AVX2, 0 baseline
        for fam in ("rhs", *_SPECIALISED.values()):
            try:
                vec = getattr(self.lib, f"f2bp_o{N}_{fam}_vec")
                isa = getattr(self.lib, f"f2bp_o{N}_{fam}_vec_isa")
            except AttributeError:  # generated by an older template: the scalar loop
                continue
            vec.restype = None
            vec.argtypes = [_L, _VP, _VP, _VP]
            isa.restype = ctypes.c_int
            isa.argtypes = []
            self._batch[fam] = vec
            if fam == "rhs":
                self.vec_isa = int(isa())
        self.has_sym = all(name in self._fn for name in _SPECIALISED.values())
        # addresses of ``f2bp_oN_<family>_vecp`` (the vectorised rhs with one parameter row per
        # state, an ``f2bp_rhs_vecp_fn`` for the lockstep dop853) per rhs family generated
        self._vecp: dict[str, int] = {}
        for fam in ("rhs", *_SPECIALISED.values()):
            if hasattr(self.lib, f"f2bp_o{N}_{fam}_vecp"):
                self._vecp[fam] = cabi.function_pointer(self.lib, f"f2bp_o{N}_{fam}_vecp")
        #: address of the general kernel's ``f2bp_oN_rhs_vecp``, None when not generated
        self.rhs_vecp_ptr: int | None = self._vecp.get("rhs")
        self.rhs_ptr = self.system_ptr("rhs")
        self.potential_ptr = cabi.function_pointer(self.lib, f"f2bp_o{N}_potential")
        self.rhs_attitude_ptr = self.system_ptr("rhs_attitude")

    def system_ptr(self, name: str, p: Any = None) -> int:
        """Address of the generated C right-hand side ``name`` (``f2bp_oN_<name>``, an
        ``f2bp_rhs_fn`` for the C steppers; ``name`` as in :meth:`NumpyBackend.system_fn`);
        given the parameters ``p`` (one vector or one row per state), the kernel
        :func:`select_system` picks for them (``rhs``: ``rhs_sym`` when p allows it)."""
        if p is not None:
            name = self.select(name, p)
        return cabi.function_pointer(self.lib, f"f2bp_o{self.order}_{name}")

    def taylor_ptr(self, name: str) -> int:
        """Address of the generated Taylor-coefficient function ``f2bp_oN_<name>``
        (:data:`f2bp_sym.contract.TAYLOR_FUNCTIONS`, an ``f2bp_taylor_fn``); raises
        :class:`GeneratedCodeMissing` when the library has none (an order outside
        :data:`f2bp_sym.contract.TAYLOR_MODEL_ORDERS`, or code generated before them)."""
        try:
            return cabi.function_pointer(self.lib, f"f2bp_o{self.order}_{name}")
        except AttributeError:
            raise GeneratedCodeMissing(f"f2bp_o{self.order}_{name} not in the generated C "
                                       f"code: run `make derive`") from None

    def taylor_nwork(self, name: str) -> int:
        """Series per coefficient order of ``f2bp_oN_<name>`` (its ``_NWORK`` macro)."""
        fn = getattr(self.lib, f"f2bp_o{self.order}_{name}_nwork")
        fn.restype = ctypes.c_long
        fn.argtypes = []
        return int(fn())

    def vecp_ptr(self, p: Any) -> int | None:
        """Address of the vectorised rhs with one parameter row per state
        (``f2bp_oN_<kernel>_vecp``) of the kernel :meth:`select` picks for ``"rhs"`` at ``p``
        (one vector or one row per state), so that it is the scalar kernel of
        ``system_ptr("rhs", p)`` lane by lane; None when that kernel has no such function."""
        return self._vecp.get(self.select("rhs", p))

    def select(self, name: str, p: Any) -> str:
        """The function this backend runs for the system ``name`` at ``p``:
        :func:`select_system` when the library has the specialised kernels, else ``name``."""
        return select_system(name, self.order, p) if self.has_sym else name

    #: (parameter array, ctypes pointer to its data) of the last read-only p (a Params vector)
    _p_last: tuple[np.ndarray, ctypes.c_void_p] | None = None

    def _p_arg(self, p: Any, extra: int = 0) -> ctypes.c_void_p | ctypes.Array:
        """``p`` as a ctypes argument: a cached pointer for the (read-only) vector of a
        :class:`Params` seen last, else a copy of the validated values (``extra``: entries
        read after the order's parameters, ``Function.p_extra``)."""
        last = self._p_last
        if last is not None and last[0] is p and not extra:
            return last[1]
        p = np.ascontiguousarray(p, dtype=np.float64)
        if p.shape != (self.nparams + extra,):
            raise F2BPInputError(f"p must have length {self.nparams + extra}, got shape "
                                 f"{p.shape}")
        if p.flags.writeable:  # the caller may change it: pass the current values
            return (ctypes.c_double * p.size).from_buffer_copy(p)
        arg = ctypes.c_void_p(p.ctypes.data)
        self._p_last = (p, arg)  # keeps p (hence the memory arg points to) alive
        return arg

    #: (read-only parameter vector, kernel setting, system, its kernel) of the last choice
    _sel_last: tuple[np.ndarray, str | None, str, str] | None = None

    def _selected(self, name: str, p: Any) -> str:
        """:func:`select_system` for ``p``, remembered for the read-only vector seen last."""
        mode = os.environ.get(KERNEL_ENV)
        last = self._sel_last
        if last is not None and last[0] is p and last[1] == mode and last[2] == name:
            return last[3]
        got = self.select(name, p)
        if isinstance(p, np.ndarray) and not p.flags.writeable:
            self._sel_last = (p, mode, name, got)
        return got

    def evaluate(self, name: str, z: Any, p: np.ndarray, general: bool = False) -> np.ndarray:
        spec = _function(name)
        if (type(z) is np.ndarray and z.dtype is _F64 and z.shape == (spec.nin,)
                and z.flags.c_contiguous):
            arr = z  # fast path: one state, already float64 and contiguous
        else:
            arr = _check_z(z, spec.nin)
        if name in _SPECIALISED and not general:
            name = self._selected(name, p)
        parg = self._p_arg(p, spec.p_extra)
        if arr.ndim == 1:
            # ctypes buffers in and out: no numpy address look-ups (~1.5 us each)
            out = _OUTBUF[name]()
            self._scalar[name](_INBUF[name].from_buffer_copy(arr), parg, out)
            if not spec.shape:
                return np.float64(out[0])
            res = np.frombuffer(out, dtype=np.float64)
            return res.reshape(spec.shape) if len(spec.shape) > 1 else res
        out = np.empty((arr.shape[0], spec.nout))
        if arr.shape[0]:
            self._batch[name](arr.shape[0], _ptr(arr), parg, _ptr(out))
        return _shaped(spec, out, True)


_BACKENDS: dict[tuple[int, str], CBackend | NumpyBackend] = {}
_BLOCK = _thread.allocate_lock()


def clear_backends() -> None:
    """Forget the cached backends (the next :func:`get_backend` builds or loads them anew, e.g.
    after ``CC`` or the generated code changed); loaded libraries stay loaded."""
    with _BLOCK:
        _BACKENDS.clear()


def get_backend(order: int, backend: str = "c") -> CBackend | NumpyBackend:
    """The (cached) backend for ``order``; ``"c"`` falls back to NumPy without a compiler."""
    key = (order, backend)
    be = _BACKENDS.get(key)  # lock-free when it exists (dict reads are atomic)
    if be is not None:
        return be
    if backend not in contract.BACKENDS:
        raise F2BPInputError(f"backend must be one of {contract.BACKENDS}, got {backend!r}")
    with _BLOCK:
        be = _BACKENDS.get(key)
        if be is not None:
            return be
        if backend == "numpy":
            be = NumpyBackend(order)
        else:
            try:
                be = CBackend(order)
            except cbuild.CompilerNotFoundError as exc:
                warnings.warn(
                    f"f2bp_sym: {exc}; using the NumPy backend instead (the compiler-less "
                    f"fallback: SciPy's DOP853 on the generated NumPy code, dop853 only)",
                    RuntimeWarning,
                    stacklevel=3,
                )
                be = _BACKENDS.get((order, "numpy")) or NumpyBackend(order)
                _BACKENDS[(order, "numpy")] = be
        _BACKENDS[key] = be
        return be
