"""Optional numba: ``njit`` that falls back to plain Python without it, and
:func:`parallel_for`, which runs a compiled kernel over ranges of rows on a few threads.

The package uses no numba parallel region (``prange``): compiling one costs seconds on
every cold start, and numba's ``workqueue`` threading layer (its fallback where neither
OpenMP nor TBB is available) aborts the whole process when two Python threads enter
parallel regions at once. Compiled kernels release the GIL, so :func:`parallel_for`'s
threads run them side by side, under any layer.

numba's on-disk cache (``cache=True``) is keyed by each function's own file: a kernel
that inlines a helper from another module keeps its old machine code when only that
module changes (measured: a changed voxel hash left the placement kernel on the old
one). So the package's kernels are cached under a digest of the whole package's source,
``<cache>/numba/<digest>`` (the datasets' cache root), unless ``NUMBA_CACHE_DIR`` is set.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import math
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np


@functools.cache
def _source_digest() -> str:
    """A digest of every .py file of the package (read once per process: numba's cache
    folder is chosen once, at the first kernel call)."""
    pkg = Path(__file__).parent
    h = hashlib.sha256()
    for f in sorted(pkg.rglob("*.py")):
        h.update(str(f.relative_to(pkg)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _code_cache_dir() -> str | None:
    """``<cache root>/numba/<digest of every .py file of the package>``, or None when the
    user chose a numba cache directory."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    root = os.environ.get("HYPERSEED_NB_CACHE") or Path.home() / ".cache" / "hyperseed_nb"
    return str(Path(root) / "numba" / _source_digest())


KEEP_OTHER_VERSIONS = 4
"""Kernel folders of other package versions kept beside the current one (each is
10-30 MB; an editable install makes one per source change)."""


def _prune(current: str) -> None:
    """Mark ``current`` used, and remove all but the :data:`KEEP_OTHER_VERSIONS` most
    recently used other version folders beside it. Only on a version's first use:
    later runs pay nothing. A folder another process still uses only costs it a
    recompile."""
    import shutil

    here = Path(current)
    if here.is_dir():
        with contextlib.suppress(OSError):
            os.utime(here)
        return
    parent = here.parent

    def version(p: Path) -> bool:  # (a digest folder: twelve hex digits)
        return len(p.name) == 12 and all(c in "0123456789abcdef" for c in p.name)

    try:
        others = [p for p in parent.iterdir() if p.name != here.name and version(p)]
        others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:  # (no cache folder yet, or an unreadable one: nothing to do)
        return
    for old in others[KEEP_OTHER_VERSIONS:]:
        shutil.rmtree(old, ignore_errors=True)


def cache_root() -> str | None:
    """Where numba keeps the package's compiled kernels (``NUMBA_CACHE_DIR`` when set)."""
    return os.environ.get("NUMBA_CACHE_DIR") or _code_cache_dir()


HAVE_NUMBA = importlib.util.find_spec("numba") is not None

# numba takes ~0.2 s to import, most of ``import hyperseed_nb``: the kernels are made
# lazily. Until the first kernel call, ``njit`` returns ``_Lazy`` stand-ins; that first
# call imports numba, makes every dispatcher and rebinds the stand-ins in the package's
# modules to the real objects, so a kernel that calls another resolves a numba
# dispatcher when it compiles.
_LOCK = threading.RLock()
_PENDING: list[_Lazy] = []
_READY = False


class _Lazy:
    """A kernel whose numba dispatcher is made on first use."""

    def __init__(self, fn, options: dict) -> None:
        self.fn, self.options = fn, options
        self.real = None
        functools.update_wrapper(self, fn)

    def make(self, numba):
        if self.real is None:
            self.real = numba.njit(**self.options)(self.fn)
        return self.real

    def __call__(self, *args):
        if self.real is None:
            _load()
        return self.real(*args)

    def __getattr__(self, name):
        if name in ("fn", "options", "real"):
            raise AttributeError(name)
        _load()
        return getattr(self.real, name)


def _load() -> dict:
    """Import numba, make every pending dispatcher and rebind the stand-ins."""
    global _READY
    with _LOCK:
        made = {}
        if _READY and not _PENDING:
            return made
        import numba

        if not _READY:
            cache = _code_cache_dir()
            if cache is not None:  # read by numba when each dispatcher is made
                _prune(cache)
                numba.config.CACHE_DIR = cache
        for lazy in _PENDING:
            made[id(lazy)] = lazy.make(numba)
        _PENDING.clear()
        for name, mod in list(sys.modules.items()):
            if mod is None or not (name == __package__ or name.startswith(__package__ + ".")):
                continue
            env = vars(mod)
            for key, value in list(env.items()):
                if isinstance(value, _Lazy) and value.real is not None:
                    env[key] = value.real
        _READY = True
        return made


def _make(fn, options: dict):
    options.setdefault("nogil", True)
    # numpy's error model: a float division is one instruction, not a zero test and a
    # branch to raise ZeroDivisionError, so loops over lanes become vector code (the
    # kernels guard their divisions themselves)
    options.setdefault("error_model", "numpy")
    if not HAVE_NUMBA:  # pragma: no cover
        return fn
    lazy = _Lazy(fn, options)
    with _LOCK:
        _PENDING.append(lazy)
        if _READY:  # a module imported after the first kernel call
            return _load()[id(lazy)]
    return lazy


def njit(*args, **kwargs):
    """``numba.njit`` with ``nogil=True`` (the kernels hold no Python objects, so dask's
    threaded workers and any caller's threads run them side by side), made lazily; the
    function itself when numba is missing."""
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return _make(args[0], {})
    return lambda fn: _make(fn, dict(kwargs))


class _LazyIntrinsic(_Lazy):
    """A numba intrinsic made, like the kernels, when numba is loaded."""

    def make(self, numba):
        if self.real is None:
            self.real = self.fn(numba)
        return self.real


def _make_prefetch(numba):
    """``prefetch(a, index)``: ask the CPU to bring in the cache line of ``a[index]``, an
    index tuple for the leading dims, 0 for the rest (no fault, no result: a hint).
    LLVM's ``llvm.prefetch`` for reading, kept in every cache level."""
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def prefetch(typingctx, arr, index):
        if not isinstance(arr, types.Array) or not isinstance(index, types.UniTuple):
            return None
        if not isinstance(index.dtype, types.Integer) or index.count > arr.ndim:
            return None
        sig = types.void(arr, index)

        def codegen(context, builder, signature, args):
            aryty, idxty = signature.args
            ary = context.make_array(aryty)(context, builder, args[0])
            idx = [
                context.cast(builder, v, idxty.dtype, types.intp)
                for v in cgutils.unpack_tuple(builder, args[1], idxty.count)
            ]
            idx += [context.get_constant(types.intp, 0)] * (aryty.ndim - idxty.count)
            ptr = cgutils.get_item_pointer(context, builder, aryty, ary, idx, wraparound=False)
            if getattr(ptr.type, "is_opaque", False):  # LLVM >= 15's opaque pointers
                name = "llvm.prefetch.p0"
            else:
                ptr = builder.bitcast(ptr, ir.IntType(8).as_pointer())
                name = "llvm.prefetch.p0i8"
            i32 = ir.IntType(32)
            fnty = ir.FunctionType(ir.VoidType(), [ptr.type, i32, i32, i32])
            fn = cgutils.get_or_insert_function(builder.module, fnty, name)
            # read, keep in all cache levels, data cache
            builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
            return context.get_dummy_value()

        return sig, codegen

    return prefetch


def _no_prefetch(arr, index) -> None:
    """Without numba there is nothing to prefetch for."""


if HAVE_NUMBA:
    prefetch = _LazyIntrinsic(_make_prefetch, {})
    _PENDING.append(prefetch)
else:  # pragma: no cover
    prefetch = _no_prefetch


def _usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask: a container or ``taskset`` may
    allow fewer than the machine has, and numba's default counts them all)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # (no affinity call on macOS and Windows)
        return os.cpu_count() or 1


def threads() -> int:
    """Threads a parallel call may use: numba's count (``NUMBA_NUM_THREADS``, or what
    ``numba.set_num_threads`` set in the calling thread), at most the CPUs this process
    may run on (more threads than those only wait for each other); 1 without numba."""
    if not HAVE_NUMBA:  # (plain Python kernels hold the GIL: threads would not help)
        return 1
    import numba

    return min(int(numba.get_num_threads()), _usable_cpus())


_THREADS: list = [None, 0]  # the executor and its number of workers
_THREADS_LOCK = threading.Lock()
PIECES_PER_THREAD = 4
"""A parallel call is cut into this many ranges per thread, taken in turn as threads
finish: rows of uneven cost (lines of different lengths) still end together."""


def _workers(n: int):
    with _THREADS_LOCK:
        if _THREADS[0] is None or _THREADS[1] < n:
            from concurrent.futures import ThreadPoolExecutor

            if _THREADS[0] is not None:
                _THREADS[0].shutdown(wait=False)
            _THREADS[0] = ThreadPoolExecutor(max_workers=n, thread_name_prefix="hyperseed_nb")
            _THREADS[1] = n
        return _THREADS[0]


def _forget_pool() -> None:  # a forked child has the executor but not its threads
    _THREADS[0], _THREADS[1] = None, 0


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def parallel_for(kernel: Callable, n: int, *args, grain: int = 1) -> None:
    """``kernel(*args, a, b)`` for ranges [a, b) that cover ``range(n)``, on
    :func:`threads` threads (the caller's among them), each range at least ``grain``
    rows: fewer rows than two ranges' worth run on the calling thread alone (waking a
    thread costs about 0.1 ms, more than a small pass takes).

    Instead of numba's ``prange``: a compiled kernel (``nogil``) run from a few Python
    threads is as fast, and its compile is not: numba's parallel lowering of a loop
    took 0.7 s for a trivial body and 2.3 s around the batch tracer's call, on every
    cold start. No numba threading layer is involved, so threads of the caller's may
    run these at once under any layer (``workqueue`` aborts on concurrent parallel
    regions). The kernel must write disjoint outputs for disjoint ranges.
    """
    if n <= 0:
        return
    t = threads()
    pieces = min(n // max(1, grain), PIECES_PER_THREAD * t)
    if t <= 1 or pieces <= 1:
        kernel(*args, 0, n)
        return
    ranges = iter([(n * i // pieces, n * (i + 1) // pieces) for i in range(pieces)])
    lock = threading.Lock()

    def work() -> None:
        while True:
            with lock:
                r = next(ranges, None)
            if r is None:
                return
            kernel(*args, r[0], r[1])

    pool = _workers(t - 1)
    helpers = [pool.submit(work) for _ in range(t - 1)]
    try:
        work()  # (the caller works too: the call ends even when the pool is busy)
    finally:
        for f in helpers:
            # one not started yet (the pool busy with other callers' work) has nothing
            # left to do; a started one is waited for, and re-raises its error
            if not f.cancel():
                f.result()


@njit(cache=True)
def buffer(shape):  # pragma: no cover - compiled
    """``np.empty(shape)`` from numba's allocator (malloc), for large short-lived
    arrays. numpy asks the kernel for huge pages on arrays of 4 MB or more, and where
    the kernel compacts memory to find them (Linux's default ``defrag=madvise``) one
    tracing call in two or three stalled for about 0.15 s (measured on 1M-point traces)."""
    return np.empty(shape)


SCRATCH_KEEP = 128 * 2**20  # bytes: the largest work array kept between calls
_SCRATCH_LOCK = threading.Lock()
_SCRATCH: list = [None]


@contextlib.contextmanager
def scratch(shape):
    """A float64 work array of ``shape``, contents undefined, kept for the next call.

    Fresh memory is faulted in page by page on first touch, and glibc returns large
    blocks to the kernel when they are freed, so every call paid that again: 15-20 ms
    of a 90 ms 3-D trace of 2000 seeds (measured). One array of at most
    :data:`SCRATCH_KEEP` bytes is kept per process (only the pages a call touched are
    resident); a larger request, or one made while another thread holds it, gets a
    fresh array. Nothing may keep a view of it past the ``with`` block.
    """
    size = math.prod(int(s) for s in shape)
    if size * 8 > SCRATCH_KEEP or not _SCRATCH_LOCK.acquire(blocking=False):
        yield buffer(shape)
        return
    try:
        buf = _SCRATCH[0]
        if buf is None or buf.size < size:
            _SCRATCH[0] = None  # (the old one is freed before the new one is made)
            buf = _SCRATCH[0] = buffer((size,))
        yield buf[:size].reshape(shape)
    finally:
        _SCRATCH_LOCK.release()


def release_scratch() -> int:
    """Free the kept work array of :func:`scratch`; returns the bytes freed."""
    with _SCRATCH_LOCK:
        buf, _SCRATCH[0] = _SCRATCH[0], None
    return 0 if buf is None else buf.nbytes


POOL_KEEP = 160 * 2**20  # bytes: freed result blocks kept (one result of 1.3 M points)
POOL_MIN = 2**20  # bytes: smaller arrays are left to malloc, which reuses them anyway
_POOL_LOCK = threading.Lock()
_POOL: list = []  # free blocks (1-D float64)
_POOL_BYTES = [0]


class _Owner:
    """The owner of a pooled block: numpy arrays made from it keep it alive, and when the
    last of them is gone, the block goes back to the pool instead of to the kernel."""

    __slots__ = ("block", "__array_interface__")

    def __init__(self, block: np.ndarray, shape: tuple) -> None:
        self.block = block
        self.__array_interface__ = {
            "data": (block.ctypes.data, False),
            "shape": shape,
            "typestr": "<f8",
            "version": 3,
        }

    def __del__(self) -> None:
        try:
            _give_back(self.block)
        except (AttributeError, TypeError):  # at interpreter exit, the module is gone
            pass


def _give_back(block: np.ndarray) -> None:
    # (never waits: this runs wherever the last array dies, on any thread; when another
    # thread holds the pool, or it is full, the block is simply freed)
    if not _POOL_LOCK.acquire(blocking=False):
        return
    try:
        if _POOL_BYTES[0] + block.nbytes <= POOL_KEEP:
            _POOL.append(block)
            _POOL_BYTES[0] += block.nbytes
    finally:
        _POOL_LOCK.release()


def pooled(shape) -> np.ndarray:
    """A float64 array of ``shape`` (contents undefined) for a result handed to the caller.

    Large results are fresh memory, faulted in page by page on first touch, and glibc
    gives freed blocks of that size back to the kernel: a 1 M-point trace (five arrays of
    24 MB) spent 20-40 ms of its 60-90 ms faulting (measured). Blocks of at least
    :data:`POOL_MIN` bytes therefore come from a pool: when every array made from one
    is gone, the block is kept (at most :data:`POOL_KEEP` bytes in all) for a later call.
    :func:`release_pool` frees them.
    """
    shape = tuple(int(s) for s in shape)
    size = math.prod(shape)
    if size * 8 < POOL_MIN:
        return buffer(shape)
    block = None
    with _POOL_LOCK:
        # the smallest free block that fits, and not one much too large: a result holds
        # its whole block, so it holds at most half as much again as it needs
        fits = [i for i, b in enumerate(_POOL) if size <= b.size <= size + size // 2]
        if fits:
            block = _POOL.pop(min(fits, key=lambda i: _POOL[i].size))
            _POOL_BYTES[0] -= block.nbytes
    if block is None:
        block = buffer((size,))
    return np.asarray(_Owner(block, shape))


def release_pool() -> int:
    """Free the result blocks the pool keeps; returns the bytes freed."""
    with _POOL_LOCK:
        freed = _POOL_BYTES[0]
        _POOL.clear()
        _POOL_BYTES[0] = 0
    return freed
