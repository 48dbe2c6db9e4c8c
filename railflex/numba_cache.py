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
It changes nothing for code outside railflex. Public names: :func:`sources_digest`.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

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


def _install() -> None:
    classes = _caching.CacheImpl._locator_classes
    if any(getattr(c, "__name__", "").startswith("Railflex") for c in classes):
        return
    ours = [_railflex_locator(c) for c in classes]
    classes[0:0] = ours  # tried first; code outside railflex falls through to numba's own


_install()
