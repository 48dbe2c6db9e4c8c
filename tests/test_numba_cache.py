"""railflex.numba_cache: saving and loading a railflex function's numba cache entries is
locked across processes (numba's own index update is not: parallel workers on a fresh cache
could be handed another overload's machine code and crash)."""

import fcntl
import inspect
import subprocess
import sys
import time
from pathlib import Path

import numba.core.caching as caching

import railflex
import railflex.numba_cache  # noqa: F401

CHILD = (
    "import numpy as np\n"
    "from railflex.track.contact_kernel import scratch_size\n"
    "print('imported', flush=True)\n"
    "print(scratch_size(np.zeros((1, 1, 1, 15)), np.zeros((1, 1, 1, 3)), 19))\n"
)


def test_cache_index_operations_are_wrapped_for_railflex_only():
    assert caching.IndexDataCacheFile.save._railflex_locked
    assert caching.IndexDataCacheFile.load._railflex_locked
    other = caching.IndexDataCacheFile.__new__(caching.IndexDataCacheFile)
    other._source_stamp = (1.0, 2)  # numba's own stamp: not railflex's
    assert not railflex.numba_cache._ours(other)


def test_a_process_waits_for_the_lock_of_a_function_cache():
    # a child process that loads (or compiles and saves) a railflex kernel runs once; then, with
    # the lock of that kernel's cache index held here, a second child waits until it is released
    first = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    from railflex.track.contact_kernel import scratch_size

    cache = Path(railflex.__file__).parent / "track" / "__pycache__"
    line = inspect.getsourcelines(scratch_size.py_func)[1]  # numba names the index by the def's line
    locks = sorted(cache.glob(f"contact_kernel.scratch_size-{line}.*.nbi.lock"))
    assert len(locks) == 1, sorted(p.name for p in cache.glob("*scratch_size*"))
    with open(locks[0], "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        child = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)
        assert child.stdout.readline().strip() == "imported"  # its next step loads the cache entry
        time.sleep(1.5)
        waiting = child.poll() is None
        fcntl.flock(fh, fcntl.LOCK_UN)
    out, err = child.communicate(timeout=600)
    assert waiting, "the child did not wait for the cache lock"
    assert child.returncode == 0, err[-2000:]
    assert int(out.split()[-1]) > 0
