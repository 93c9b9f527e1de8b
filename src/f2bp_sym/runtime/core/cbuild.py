"""Compile C sources once into a cached shared library and load it with ctypes.

The system C compiler is used (``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on the PATH)
with the portable flags :data:`DEFAULT_FLAGS` (no ``-march``, never ``-ffast-math``; the generated
``rhs_vec`` picks an AVX2 instance at run time by itself); extra flags
can be given in ``$F2BP_SYM_CFLAGS`` (e.g. ``-march=native``).  Libraries are cached in
``$F2BP_SYM_CACHE`` (default ``$XDG_CACHE_HOME/f2bp_sym`` or ``~/.cache/f2bp_sym``) under a name
keyed by a SHA-256 of the sources, the headers in the include directories, the flags and the
compiler's version text, so a change to any of them triggers a rebuild.  The shared object is
written to a temporary file and moved into place with :func:`os.replace`, so concurrent
processes never load a half-written library.

Fast path (no compiler process, no OpenSSL): next to each library a small ``*.key`` file maps a
BLAKE2 fingerprint of everything that enters the key (sources, headers, flags, platform, the
compiler command and the identity of the compiler executable: its resolved path, inode, size,
mtime and ctime) to the library's file name.  When the fingerprint's file names a library that
is on disk, that library is used without running ``cc --version``; any change to the sources,
flags or the compiler binary changes the fingerprint and takes the full path again.  Compilers
whose executable does not determine their version text (scripts, ``ccache``-style wrappers)
always take the full path.

Damaged caches heal themselves: next to each library ``<lib>.so`` a ``<lib>.so.sum`` records its
size and BLAKE2 hash, written after a successful build and published together with the library
(both renames under an exclusive ``flock`` of the cache folder).  A library whose size or hash
does not match its record (a truncated file would otherwise kill the process with SIGBUS when
mapped), or that ``ctypes`` cannot load, is removed and rebuilt once with a one-line notice on
stderr (:func:`load_built_library`); if the rebuilt library still cannot be loaded,
:class:`LibraryLoadError` names it.  A library without a record (cached by an older version) is
rebuilt quietly.  A cache folder that cannot be created or written is replaced, for the
process, by a private temporary folder (notice naming both and ``F2BP_SYM_CACHE``); sound
libraries already in a read-only cache are still used.  Temporary build folders are named
``.tmp-build-<pid>-<host>-...``; a build removes the ones whose owner process is dead (same
host), or older than 6 h (its pid reused), or of another host and older than
:data:`STALE_AGE` seconds, with a notice, so a build killed mid-way leaves nothing behind for
long.

Libraries built at install time (``pip install .``, see ``setup.py``): :func:`library_inputs`
is the one list of what the library of an order is compiled from (the generated
``f2bp_oN.c``/``.h``, ``f2bp_contract.h`` when it exists, every ``*.c``/``*.h`` of the steppers'
``csrc/``); :func:`prebuild` compiles it for each configured order into a folder with a
``manifest.json`` naming each library and the :func:`inputs_digest` of its inputs, and
:func:`prebuilt_library` returns such a library at run time only when the digest of the inputs
the caller would compile is the recorded one (no compiler needed); otherwise the caller
compiles (and caches) at first use as above.  The manifest also records each library's size and
hash; a prebuilt library that does not match them is skipped with a notice (the cache is used).
This module imports the standard library alone,
so the install-time hook loads it by file path without importing the package.
"""

from __future__ import annotations

import _thread
import ctypes
import functools
import json
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

try:  # the builtin BLAKE2 (hashlib would load OpenSSL: milliseconds at start-up)
    from _blake2 import blake2b as _fast_hash
except ImportError:  # pragma: no cover - every CPython build has _blake2
    from hashlib import blake2b as _fast_hash

__all__ = [
    "DEFAULT_FLAGS",
    "CompilerError",
    "CompilerNotFoundError",
    "LibraryLoadError",
    "PREBUILT_DIR",
    "PREBUILT_MANIFEST",
    "build_shared_library",
    "c_folder_sources",
    "cache_dir",
    "find_compiler",
    "inputs_digest",
    "library_inputs",
    "load_built_library",
    "load_library",
    "package_folder",
    "prebuild",
    "prebuilt_library",
    "remove_stale_temporaries",
    "temporary_prefix",
    "STALE_AGE",
    "SUM_SUFFIX",
]

#: ``-fno-math-errno``: math functions need not set ``errno`` (nothing reads it), so ``sqrt`` is
#: an instruction and the generated ``rhs_vec`` loop vectorises; it changes no value (unlike
#: ``-ffast-math``); ``-std=c99`` keeps GCC from contracting to fused multiply-adds
DEFAULT_FLAGS: tuple[str, ...] = ("-O3", "-std=c99", "-fno-math-errno", "-fPIC", "-shared")
LIBS: tuple[str, ...] = ("-lm",)

Source = Path | str | tuple[str, str]
"""A source file path, or ``(file name, C text)`` for a source held in memory."""

#: version of the ``*.key`` fingerprint layout (bump when the fingerprint's content changes)
_STAMP_VERSION = "1"
#: executables that run another compiler: their own file says nothing about its version
_WRAPPERS = frozenset({"ccache", "sccache", "distcc", "icecc", "buildcache"})


class CompilerNotFoundError(RuntimeError):
    """No usable C compiler: callers fall back to the NumPy backend."""


class CompilerError(RuntimeError):
    """The C compiler failed; the message holds the command line and the full compiler output."""


class LibraryLoadError(RuntimeError):
    """A freshly rebuilt library still cannot be loaded; the message names its path."""


def _which(cmd: str) -> str | None:
    """Path of the executable ``cmd`` (as :func:`shutil.which`, POSIX rules, no import cost)."""
    def ok(path: str) -> bool:
        return os.path.isfile(path) and os.access(path, os.X_OK)

    if os.path.dirname(cmd):
        return cmd if ok(cmd) else None
    search = os.environ.get("PATH")
    if search is None:
        search = os.defpath
    for folder in search.split(os.pathsep) if search else ():
        path = os.path.join(folder or os.curdir, cmd)
        if ok(path):
            return path
    return None


def _split(text: str) -> list[str]:
    if not any(c in text for c in "\"'\\"):
        return text.split()
    import shlex  # noqa: PLC0415 - only for quoted values

    return shlex.split(text)


def find_compiler() -> list[str]:
    """The compiler command as an argument list: ``$CC`` (may hold arguments) or cc/gcc/clang."""
    env = os.environ.get("CC", "").strip()
    if env:
        argv = _split(env)
        if _which(argv[0]) is None:
            raise CompilerNotFoundError(f"C compiler CC={env!r} not found on the PATH")
        return argv
    for name in ("cc", "gcc", "clang"):
        if _which(name) is not None:
            return [name]
    raise CompilerNotFoundError("no C compiler found (set CC, or install cc/gcc/clang)")


@functools.lru_cache(maxsize=8)
def _compiler_version(argv: tuple[str, ...]) -> str:
    import subprocess  # noqa: PLC0415 - not needed when the library is cached

    try:
        res = subprocess.run(
            [*argv, "--version"], capture_output=True, text=True, check=False, timeout=60
        )
    except OSError as exc:  # pragma: no cover - which() found it, but it does not run
        raise CompilerNotFoundError(f"C compiler {argv[0]!r} cannot be run: {exc}") from exc
    return res.stdout + res.stderr


def _compiler_identity(argv: Sequence[str]) -> str | None:
    """The compiler executable's resolved path and file identity, or None if that does not
    determine its version text (a script or a wrapper such as ccache)."""
    exe = _which(argv[0])
    if exe is None:
        return None
    real = os.path.realpath(exe)
    if os.path.basename(real) in _WRAPPERS or os.path.basename(argv[0]) in _WRAPPERS:
        return None
    try:
        st = os.stat(real)
        with open(real, "rb") as fh:
            if fh.read(2) == b"#!":
                return None
    except OSError:
        return None
    return f"{real}\0{st.st_dev}\0{st.st_ino}\0{st.st_size}\0{st.st_mtime_ns}\0{st.st_ctime_ns}"


#: configured cache folder -> the private temporary folder used instead (it cannot be written)
_FALLBACK: dict[str, Path] = {}


def cache_dir() -> Path:
    """The cache directory (created if missing): ``$F2BP_SYM_CACHE``, else
    ``$XDG_CACHE_HOME/f2bp_sym`` or ``~/.cache/f2bp_sym``.  If it cannot be created or written,
    a private temporary folder (removed at exit) serves for this process, with a notice
    (:func:`build_shared_library` still uses sound libraries of a read-only cache)."""
    env = os.environ.get("F2BP_SYM_CACHE")
    if env:
        path = Path(env).expanduser()
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
        path = base / "f2bp_sym"
    try:
        path.mkdir(parents=True, exist_ok=True)
        if not os.access(path, os.W_OK | os.X_OK):
            raise PermissionError(f"no write permission on {path}")
    except OSError as exc:
        return _fallback_cache(path, exc)
    return path


def _fallback_cache(path: Path, exc: OSError) -> Path:
    """The private temporary folder that replaces the unusable cache ``path`` (one per process)."""
    with _LOCK:
        tmp = _FALLBACK.get(str(path))
        if tmp is None:
            import atexit  # noqa: PLC0415 - only without a usable cache
            import shutil  # noqa: PLC0415
            import tempfile  # noqa: PLC0415

            tmp = Path(tempfile.mkdtemp(prefix="f2bp_sym-cache-"))
            atexit.register(shutil.rmtree, tmp, ignore_errors=True)
            _FALLBACK[str(path)] = tmp
            if path.is_dir():  # still read: sound libraries already there are used
                _READ_ONLY[str(tmp)] = path
            reason = exc.strerror or str(exc)
            _report(f"f2bp_sym: the C library cache {path} cannot be written ({reason}); "
                    f"using the private temporary folder {tmp} for this process (set "
                    f"F2BP_SYM_CACHE to a writable folder to keep the compiled libraries)")
    return tmp


#: private temporary cache -> the read-only cache it replaces (looked up, never written)
_READ_ONLY: dict[str, Path] = {}


def _read_only_hit(folder: Path | None, lib_name: str | None) -> Path | None:
    """The library ``lib_name`` of the read-only cache ``folder`` if it matches its record."""
    if folder is None or lib_name is None:
        return None
    lib = folder / lib_name
    if not lib.is_file():
        return None
    reason = _entry_damage(lib)
    if reason is None:
        return lib
    _report(f"f2bp_sym: the cached library {lib} {reason}; the cache is read-only, so it is "
            "compiled into the temporary folder instead")
    return None


def _extra_flags_from_env() -> list[str]:
    return _split(os.environ.get("F2BP_SYM_CFLAGS", ""))


def _read_source(src: Source) -> tuple[str, bytes, Path | None]:
    if isinstance(src, tuple):
        name, text = src
        return name, text.encode(), None
    path = Path(src)
    return path.name, path.read_bytes(), path


def _include_headers(incs: Sequence[Path]) -> list[tuple[str, bytes]]:
    return [(hdr.name, hdr.read_bytes()) for d in incs for hdr in sorted(d.glob("*.h"))]


def _fingerprint(cc_id: str, cc: Sequence[str], all_flags: Sequence[str],
                 read: Sequence[tuple[str, bytes, Path | None]],
                 inc_headers: Sequence[tuple[str, bytes]]) -> str:
    """BLAKE2 of every input of the cache key, with the compiler's file identity standing in
    for its version text."""
    h = _fast_hash(digest_size=16)
    for part in (_STAMP_VERSION, sys.platform, "\0".join(cc), cc_id, "\0".join(all_flags),
                 "\0".join(LIBS)):
        h.update(part.encode() + b"\1")
    for fname, data, path in read:
        h.update(f"{fname}\0{path or ''}\0{len(data)}\1".encode())
        h.update(data)
    h.update(b"\2")
    for fname, data in inc_headers:
        h.update(f"{fname}\0{len(data)}\1".encode())
        h.update(data)
    return h.hexdigest()


def _full_key(cc: Sequence[str], version: str, all_flags: Sequence[str],
              read: Sequence[tuple[str, bytes, Path | None]],
              inc_headers: Sequence[tuple[str, bytes]]) -> str:
    import hashlib  # noqa: PLC0415 - not needed when the library is cached

    h = hashlib.sha256()
    for part in (sys.platform, " ".join(cc), version, " ".join(all_flags), " ".join(LIBS)):
        h.update(part.encode())
        h.update(b"\0")
    for fname, data, _ in read:
        h.update(fname.encode() + b"\0")
        h.update(hashlib.sha256(data).digest())
    for fname, data in inc_headers:
        h.update(fname.encode() + b"\0")
        h.update(hashlib.sha256(data).digest())
    return h.hexdigest()[:20]


def _stamp_lookup(stamp: Path, name: str) -> Path | None:
    try:
        target = stamp.read_text().strip()
    except (OSError, UnicodeDecodeError):
        return None
    if not (target.startswith(f"{name}-") and target.endswith(".so") and "/" not in target):
        return None
    out = stamp.parent / target
    return out if out.is_file() else None


def _stamp_write(stamp: Path, out: Path) -> None:
    tmp = stamp.parent / f"{temporary_prefix('key')}{stamp.stem}-{_thread.get_ident()}.tmp"
    try:
        tmp.write_text(out.name + "\n")
        os.replace(tmp, stamp)
    except OSError:  # a read-only cache still works, only without the fast path
        try:
            tmp.unlink()
        except OSError:
            pass


def build_shared_library(
    name: str,
    sources: Sequence[Source],
    include_dirs: Iterable[Path | str] = (),
    flags: Sequence[str] = DEFAULT_FLAGS,
    extra_flags: Sequence[str] = (),
    headers: Sequence[Source] = (),
) -> Path:
    """Compile ``sources`` into one shared library, or return the cached one.

    ``name`` is a readable prefix of the library file name.  ``headers`` (paths or
    ``(file name, text)``) are copied next to the in-memory sources, on the include path; they
    and every ``*.h`` in ``include_dirs`` enter the cache key.  Raises
    :class:`CompilerNotFoundError` when there is no compiler and :class:`CompilerError`
    (with the compiler's full output) when compilation fails.  A cached library is returned
    only if its size and hash match its ``.sum`` record; otherwise it is removed (notice on
    stderr) and rebuilt.
    """

    cc = find_compiler()
    all_flags = [*flags, *extra_flags, *_extra_flags_from_env()]
    incs = [Path(d) for d in include_dirs]
    read = [_read_source(s) for s in sources]
    read_h = [_read_source(s) for s in headers]
    inc_headers = _include_headers(incs)
    cdir = cache_dir()

    cc_id = _compiler_identity(cc)
    stamp = None
    if cc_id is not None:
        fp = _fingerprint(cc_id, cc, all_flags, [*read, *read_h], inc_headers)
        stamp = cdir / f"{name}-{fp[:24]}.key"
        out = _stamp_lookup(stamp, name)
        if out is not None and _entry_ok(out):
            return out
    read_only = _READ_ONLY.get(str(cdir))
    if read_only is not None and stamp is not None:
        hit = _stamp_lookup(read_only / stamp.name, name)
        hit = _read_only_hit(read_only, hit.name if hit is not None else None)
        if hit is not None:
            return hit

    version = _compiler_version(tuple(cc))
    key = _full_key(cc, version, all_flags, [*read, *read_h], inc_headers)
    out = cdir / f"{name}-{key}.so"
    if not (out.is_file() and _entry_ok(out)):
        hit = _read_only_hit(read_only, out.name)
        if hit is not None:
            return hit
        _compile(name, cc, all_flags, incs, read, read_h, cdir, out)
    if stamp is not None and _compiler_identity(cc) == cc_id:  # unchanged meanwhile
        _stamp_write(stamp, out)
    return out


def _compile(name, cc, all_flags, incs, read, read_h, cdir: Path, out: Path, *,
             record: bool = True) -> None:
    """Compile into a temporary folder of ``cdir`` and move the library to ``out``; with
    ``record``, publish its ``.sum`` record with it (both under the cache lock)."""
    import shlex  # noqa: PLC0415 - only needed to compile
    import subprocess  # noqa: PLC0415
    import tempfile  # noqa: PLC0415

    remove_stale_temporaries(cdir)
    _notice(f"f2bp_sym: compiling {name} with {cc[0]} (once; cached in {cdir})")
    with tempfile.TemporaryDirectory(prefix=f"{temporary_prefix('build')}{name}-", dir=cdir) as tmp:
        tmpdir = Path(tmp)
        for fname, data, _ in read_h:
            (tmpdir / fname).write_bytes(data)
        src_paths: list[str] = []
        for fname, data, path in read:
            if path is None:
                p = tmpdir / fname
                p.write_bytes(data)
                src_paths.append(str(p))
            else:
                src_paths.append(str(path))
        target = tmpdir / out.name
        cmd = [
            *cc,
            *all_flags,
            *(f"-I{d}" for d in incs),
            f"-I{tmpdir}",
            *src_paths,
            "-o",
            str(target),
            *LIBS,
        ]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        except OSError as exc:
            raise CompilerNotFoundError(f"C compiler {cc[0]!r} cannot be run: {exc}") from exc
        if res.returncode != 0 or not target.is_file():
            raise CompilerError(
                f"C compilation failed (exit status {res.returncode}):\n"
                f"$ {shlex.join(cmd)}\n{res.stdout}{res.stderr}"
            )
        if not record:
            os.replace(target, out)
            return
        size, digest = _file_record(target.read_bytes())
        sum_tmp = tmpdir / f"{out.name}{SUM_SUFFIX}"
        sum_tmp.write_text(json.dumps({"size": size, "blake2b": digest}) + "\n")
        with _cache_lock(cdir):  # readers see the library and its record change together
            os.replace(sum_tmp, _sum_path(out))
            os.replace(target, out)


# --------------------------------------------------------------------------------------------
# integrity of the cache: size/hash records, healing, stale temporaries
# --------------------------------------------------------------------------------------------

#: suffix of the record next to a cached library: ``{"size": bytes, "blake2b": hex digest}``
SUM_SUFFIX = ".sum"
#: seconds after which a temporary build item of another host (liveness unknown) is stale
STALE_AGE = 600.0
#: seconds after which a temporary item of a live process of this host is stale (pid reuse)
_REUSED_PID_AGE = 6 * 3600.0


def _file_record(data: bytes) -> tuple[int, str]:
    """(size, BLAKE2b-160 hex digest) of a library's bytes."""
    return len(data), _fast_hash(data, digest_size=20).hexdigest()


def _sum_path(lib: Path) -> Path:
    return lib.with_name(lib.name + SUM_SUFFIX)


def _damage(lib: Path, size: object, digest: object) -> str | None:
    """Why the library ``lib`` does not match the recorded ``size`` and ``digest``, or None."""
    if not isinstance(size, int) or not isinstance(digest, str):
        return "has no valid size/hash record"
    try:
        data = lib.read_bytes()
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if len(data) != size:
        return f"is damaged ({len(data)} bytes, {size} recorded)"
    if _file_record(data)[1] != digest:
        return "is damaged (its hash is not the recorded one)"
    return None


def _entry_damage(lib: Path) -> str | None:
    try:
        rec = json.loads(_sum_path(lib).read_text())
    except (OSError, ValueError):
        rec = None
    if not isinstance(rec, dict):
        return f"has no valid size/hash record ({_sum_path(lib).name})"
    return _damage(lib, rec.get("size"), rec.get("blake2b"))


def _entry_ok(lib: Path) -> bool:
    """True if the cached library ``lib`` matches its record; else remove the entry (with a
    notice) and return False.  A library without a record (cached by a version before the
    records) is quietly rebuilt (the compilation replaces it)."""
    if _entry_damage(lib) is None:
        return True
    if not os.path.lexists(_sum_path(lib)):
        return False
    with _cache_lock(lib.parent):  # a publisher may have been between its two renames
        if not lib.is_file():
            return False
        reason = _entry_damage(lib)
        if reason is None:
            return True
        _report(f"f2bp_sym: the cached library {lib} {reason}; removing it and rebuilding")
        _remove_entry(lib)
    return False


def _remove_entry(lib: Path) -> None:
    for path in (lib, _sum_path(lib)):
        try:
            path.unlink()
        except OSError:  # gone already, or not ours to remove: a rebuild replaces it
            pass


class _cache_lock:  # noqa: N801 - used like a function: ``with _cache_lock(folder):``
    """Exclusive ``flock`` of a folder (a no-op where the folder cannot be opened)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.fd: int | None = None

    def __enter__(self) -> None:
        import fcntl  # noqa: PLC0415 - only when publishing or healing

        try:
            self.fd = os.open(self.folder, os.O_RDONLY)
            fcntl.flock(self.fd, fcntl.LOCK_EX)
        except OSError:
            if self.fd is not None:
                os.close(self.fd)
            self.fd = None

    def __exit__(self, *exc: object) -> None:
        if self.fd is not None:
            os.close(self.fd)  # releases the lock
            self.fd = None


@functools.lru_cache(maxsize=1)
def _host_tag() -> str:
    return _fast_hash(os.uname().nodename.encode(), digest_size=4).hexdigest()


def temporary_prefix(kind: str) -> str:
    """Name prefix of this process's temporary items: ``.tmp-<kind>-<pid>-<host tag>-``."""
    return f".tmp-{kind}-{os.getpid()}-{_host_tag()}-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. EPERM: the process exists (another user's)
        return True
    return True


def remove_stale_temporaries(folder: Path | str) -> int:
    """Remove the temporary build folders and record files of ``folder`` left by killed
    builds: those of a dead process of this host, of a live one older than 6 h (its pid was
    reused), or of another host older than :data:`STALE_AGE`.  Says so on stderr; returns
    how many were removed."""
    import shutil  # noqa: PLC0415 - only when compiling
    import time  # noqa: PLC0415

    folder = Path(folder)
    try:
        names = [n for n in os.listdir(folder) if n.startswith(".tmp-")]
    except OSError:
        return 0
    now, host, removed = time.time(), _host_tag(), 0
    for entry in names:
        parts = entry.split("-", 4)
        if len(parts) < 5 or parts[1] not in ("build", "key") or not parts[2].isdigit():
            continue
        path = folder / entry
        try:
            age = now - path.lstat().st_mtime
        except OSError:
            continue
        if parts[3] == host:
            stale = not _pid_alive(int(parts[2])) or age > _REUSED_PID_AGE
        else:
            stale = age > STALE_AGE
        if not stale:
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            try:
                path.unlink()
            except OSError:
                pass
        removed += not os.path.lexists(path)
    if removed:
        _report(f"f2bp_sym: removed {removed} stale temporary build item(s) from {folder} "
                "(left by interrupted builds)")
    return removed


def _report(text: str) -> None:
    """One line on stderr, always (damage, healing and fallbacks are rare and worth seeing)."""
    stream = sys.stderr
    if stream is not None:
        try:
            stream.write(text + "\n")
            stream.flush()
        except (OSError, ValueError):  # a closed or broken stderr must not stop the run
            pass


def _notice(text: str) -> None:
    """One line on a terminal's stderr (compilation can take a while), else the log."""
    stream = sys.stderr
    if stream is not None and getattr(stream, "isatty", lambda: False)():
        stream.write(text + "\n")
        stream.flush()
    else:
        import logging  # noqa: PLC0415 - only when compiling

        logging.getLogger("f2bp_sym").info(text)


_LOADED: dict[str, ctypes.CDLL] = {}
_LOCK = _thread.allocate_lock()


def load_library(path: Path | str) -> ctypes.CDLL:
    """Load a shared library once per process (ctypes.CDLL); raises OSError if it cannot be
    loaded.  :func:`load_built_library` checks, heals and loads a cached library."""
    key = str(Path(path).resolve())
    with _LOCK:
        lib = _LOADED.get(key)
        if lib is None:
            lib = ctypes.CDLL(key)
            _LOADED[key] = lib
        return lib


def load_built_library(
    name: str,
    sources: Sequence[Source],
    include_dirs: Iterable[Path | str] = (),
    flags: Sequence[str] = DEFAULT_FLAGS,
    extra_flags: Sequence[str] = (),
    headers: Sequence[Source] = (),
    *,
    prebuilt: Path | str | None = None,
) -> ctypes.CDLL:
    """The loaded library of :func:`build_shared_library` (same arguments), healing the cache.

    ``prebuilt`` (a library checked by :func:`prebuilt_library`) is loaded first if given; if
    ctypes cannot load it the cache is used, with a notice.  A cached library that ctypes
    cannot load is removed and rebuilt once, with a notice; if the rebuilt one cannot be loaded
    either, :class:`LibraryLoadError` names it.  Compiler errors propagate as in
    :func:`build_shared_library`."""
    if prebuilt is not None:
        try:
            return load_library(prebuilt)
        except OSError as exc:
            _report(f"f2bp_sym: the prebuilt library {prebuilt} cannot be loaded ({exc}); "
                    "using the cache instead")
    include_dirs = list(include_dirs)
    args = (name, sources, include_dirs, flags, extra_flags, headers)
    path = build_shared_library(*args)
    try:
        return load_library(path)
    except OSError as exc:
        _report(f"f2bp_sym: the cached library {path} cannot be loaded ({exc}); removing it "
                "and rebuilding")
        with _cache_lock(path.parent):
            _remove_entry(path)
    path = build_shared_library(*args)
    try:
        return load_library(path)
    except OSError as exc:
        raise LibraryLoadError(
            f"the C library {path} was rebuilt but still cannot be loaded: {exc} (remove it, "
            "check the compiler ($CC, $F2BP_SYM_CFLAGS), or set F2BP_SYM_CACHE to another "
            "folder)") from None


# --------------------------------------------------------------------------------------------
# libraries built at install time
# --------------------------------------------------------------------------------------------

#: where ``pip install .`` puts the libraries of the configured orders (``setup.py``)
PREBUILT_DIR = Path(__file__).resolve().parent / "_lib"
#: file name of the manifest of a folder of prebuilt libraries
PREBUILT_MANIFEST = "manifest.json"
#: version of the manifest layout and of :func:`inputs_digest` (bump when either changes;
#: 2: each library's ``size`` and ``blake2b`` hash)
_PREBUILT_VERSION = 2


TextSource = tuple[str, str]
"""``(file name, C text)``"""


def c_folder_sources(folder: Path | str) -> tuple[list[TextSource], list[TextSource]]:
    """(sources, headers) of a folder of C code: every ``*.c`` and every ``*.h``, as
    ``(file name, text)`` pairs sorted by name."""
    folder = Path(folder)
    return ([(f.name, f.read_text()) for f in sorted(folder.glob("*.c"))],
            [(f.name, f.read_text()) for f in sorted(folder.glob("*.h"))])


def package_folder(package: str) -> Path:
    """The file-system folder of the (installed or editable) package ``package``; raises
    FileNotFoundError when it has none (e.g. an installation in a zip archive)."""
    import importlib.util  # noqa: PLC0415 - already loaded by the backends

    spec = importlib.util.find_spec(package)
    for folder in (spec.submodule_search_locations or ()) if spec is not None else ():
        if os.path.isdir(folder):
            return Path(folder)
    raise FileNotFoundError(f"package {package} has no folder on the file system")


def library_inputs(order: int, generated_dir: Path | str, csrc_dir: Path | str,
                   ) -> tuple[list[TextSource], list[TextSource]]:
    """(sources, headers) of the C library of mutual-potential order ``order``: the generated
    ``f2bp_o{order}.c`` and every ``*.c`` of ``csrc_dir``; the generated ``f2bp_o{order}.h``,
    ``f2bp_contract.h`` (when ``generated_dir`` has it) and every ``*.h`` of ``csrc_dir``.

    The one definition of that list: the install-time build (:func:`prebuild`) and the
    run-time backend both take it from here, so their :func:`inputs_digest` agree."""
    gen = Path(generated_dir)
    src, hdr = c_folder_sources(csrc_dir)
    name = f"f2bp_o{order}"
    own_hdr = [(f"{name}.h", (gen / f"{name}.h").read_text())]
    contract = gen / "f2bp_contract.h"
    if contract.is_file():
        own_hdr.append((contract.name, contract.read_text()))
    return [(f"{name}.c", (gen / f"{name}.c").read_text()), *src], [*own_hdr, *hdr]


def inputs_digest(sources: Sequence[TextSource], headers: Sequence[TextSource],
                  flags: Sequence[str] = DEFAULT_FLAGS) -> str:
    """BLAKE2 digest of what a library is made from: platform and machine, the flags (with
    ``$F2BP_SYM_CFLAGS``) and libraries, then every source and header (name and text).  The
    compiler is not part of it: a library built by any C99 compiler with these flags serves."""
    h = _fast_hash(digest_size=20)
    all_flags = [*flags, *_extra_flags_from_env()]
    for part in (str(_PREBUILT_VERSION), sys.platform, os.uname().machine,
                 "\0".join(all_flags), "\0".join(LIBS)):
        h.update(part.encode() + b"\1")
    for group in (sources, headers):
        for fname, text in group:
            data = text.encode()
            h.update(f"{fname}\0{len(data)}\1".encode())
            h.update(data)
        h.update(b"\2")
    return h.hexdigest()


_MANIFESTS: dict[str, dict] = {}


def _read_manifest(folder: Path) -> dict:
    key = str(folder)
    manifest = _MANIFESTS.get(key)
    if manifest is None:
        try:
            manifest = json.loads((folder / PREBUILT_MANIFEST).read_text())
        except (OSError, ValueError):
            manifest = {}
        if not isinstance(manifest, dict) or manifest.get("version") != _PREBUILT_VERSION:
            manifest = {}
        _MANIFESTS[key] = manifest
    return manifest


def prebuilt_library(name: str, digest: str, folder: Path | str) -> Path | None:
    """The library ``name`` of the prebuilt ``folder`` if its manifest records ``digest`` as
    the digest of its inputs and the file is there; else None (compile at first use)."""
    folder = Path(folder)
    entry = _read_manifest(folder).get("libraries", {}).get(name)
    if not isinstance(entry, dict) or entry.get("inputs") != digest:
        return None
    fname = entry.get("file")
    if not isinstance(fname, str) or "/" in fname or not fname.endswith(".so"):
        return None
    path = folder / fname
    if not path.is_file():
        return None
    reason = _damage(path, entry.get("size"), entry.get("blake2b"))
    if reason is not None:
        _report(f"f2bp_sym: the prebuilt library {path} {reason}; skipping it (the library is "
                "compiled into the cache instead)")
        return None
    return path


def prebuild(libraries: dict[str, tuple[Sequence[TextSource], Sequence[TextSource]]],
             out_dir: Path | str, *, jobs: int | None = None) -> dict:
    """Compile each ``name -> (sources, headers)`` of ``libraries`` with :data:`DEFAULT_FLAGS`
    into ``out_dir/<name>.so`` (in parallel, ``jobs`` at a time) and write ``manifest.json``:
    ``libraries`` maps each name built to its file, :func:`inputs_digest`, flags and the
    compiler's first version line; ``failed`` maps each name whose compilation failed to the
    compiler's message (those are compiled at first use, where the error is raised).

    Returns the manifest.  Raises :class:`CompilerNotFoundError` without a compiler (the
    install-time hook turns it into a warning)."""
    from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415 - install time only

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cc = find_compiler()
    version = _compiler_version(tuple(cc)).strip().splitlines()
    all_flags = [*DEFAULT_FLAGS, *_extra_flags_from_env()]

    def one(item: tuple[str, tuple[Sequence[TextSource], Sequence[TextSource]]]) -> dict | str:
        name, (sources, headers) = item
        read = [_read_source(s) for s in sources]
        read_h = [_read_source(s) for s in headers]
        try:
            _compile(name, cc, all_flags, [], read, read_h, out, out / f"{name}.so",
                     record=False)
        except CompilerError as exc:
            return str(exc)
        size, digest = _file_record((out / f"{name}.so").read_bytes())
        return {"file": f"{name}.so", "inputs": inputs_digest(sources, headers),
                "flags": all_flags, "compiler": version[0] if version else cc[0],
                "size": size, "blake2b": digest}

    workers = max(1, min(len(libraries), jobs or os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        results = dict(zip(libraries, pool.map(one, libraries.items()), strict=True))
    manifest = {"version": _PREBUILT_VERSION,
                "libraries": {k: v for k, v in results.items() if isinstance(v, dict)},
                "failed": {k: v for k, v in results.items() if isinstance(v, str)}}
    (out / PREBUILT_MANIFEST).write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    _MANIFESTS.pop(str(out), None)
    return manifest
