"""numba's disk cache for railflex: invalidated by any change to railflex's compiled code.

numba decides whether a cached function is fresh from the modification time and size of the
function's *own* source file. A cached function that calls (and so compiles in) a function
of another file -- the native step's callback core calls the force kernels of
:mod:`railflex.mjcf.kernel`, the plugin export's entries call both -- would keep the old
machine code after that other file changed: a stale kernel that gives wrong forces and looks
right. Here every railflex function cached by numba gets, on top of numba's own stamp, a digest
of the sources of every railflex module that holds numba code; a change to any of them
recompiles all of them.

Import this module before any ``@numba.njit(cache=True)`` / ``numba.cfunc(..., cache=True)``
decorator of a railflex module (tests/test_architecture.py checks that every such module does).
Saving and loading a railflex function's cache entries is locked across processes
(:func:`_index_lock`: numba's own index update is not, which can crash parallel workers on a
fresh cache). It changes nothing for code outside railflex. Public names: :func:`sources_digest`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None  # type: ignore[assignment]

import numba.core.caching as _caching

__all__ = ["sources_digest"]

_PACKAGE = Path(__file__).resolve().parent


@functools.lru_cache(maxsize=1)
def sources_digest() -> str:
    """SHA-256 over the path and text of every railflex module that mentions numba or
    llvmlite (the compiled code and the intrinsics it inlines)."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text or b"llvmlite" in text:
            h.update(str(path.relative_to(_PACKAGE)).encode())
            h.update(b"\0")
            h.update(text)
    return h.hexdigest()


def _in_package(py_file) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE)
    except (ValueError, OSError):
        return False
    return True


def _railflex_locator(base: type) -> type:
    """``base`` (one of numba's cache locators), for railflex files only, with the stamp extended
    by :func:`sources_digest`."""

    def from_function(cls, py_func, py_file):
        if not _in_package(py_file):
            return None
        return base.from_function.__func__(cls, py_func, py_file)

    def get_source_stamp(self):
        return (base.get_source_stamp(self), sources_digest())

    return type(f"Railflex{base.__name__}", (base,), {"from_function": classmethod(from_function),
                                                       "get_source_stamp": get_source_stamp})


def _ours(cache_file) -> bool:
    stamp = getattr(cache_file, "_source_stamp", None)
    return isinstance(stamp, tuple) and len(stamp) == 2 and stamp[1] == sources_digest()


@contextlib.contextmanager
def _index_lock(cache_file):
    """An exclusive lock (``flock``) on ``<index>.lock`` beside the function's cache index, held
    across processes. numba's ``IndexDataCacheFile.save`` reads the index, picks the first free
    data-file number and writes both without a lock: two processes saving different overloads
    of one function at once (a fresh cache, several workers of a sweep or of the test suite)
    can give both the same data file, and the other overload's index entry then loads machine
    code of another signature -- a segmentation fault (numba issues #4807, #10128; seen here as
    a Dask worker dying four times in a row). Loads take the lock too, so an index and its data
    file are read as one."""
    if fcntl is None:  # pragma: no cover - platforms without flock
        yield
        return
    try:
        fh = open(cache_file._index_path + ".lock", "a")
    except OSError:  # an unwritable cache folder: numba itself falls back, so do we
        yield
        return
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _locked(method):
    def wrapper(self, *args, **kwargs):
        if not _ours(self):
            return method(self, *args, **kwargs)
        with _index_lock(self):
            return method(self, *args, **kwargs)

    wrapper.__name__ = method.__name__
    wrapper._railflex_locked = True
    return wrapper


def _install() -> None:
    classes = _caching.CacheImpl._locator_classes
    if any(getattr(c, "__name__", "").startswith("Railflex") for c in classes):
        return
    ours = [_railflex_locator(c) for c in classes]
    classes[0:0] = ours  # tried first; code outside railflex falls through to numba's own
    for name in ("save", "load"):  # railflex's cache files only (_ours); numba's own otherwise
        method = getattr(_caching.IndexDataCacheFile, name)
        if not getattr(method, "_railflex_locked", False):
            setattr(_caching.IndexDataCacheFile, name, _locked(method))


_install()
