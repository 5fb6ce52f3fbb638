"""How many threads the BLAS numpy calls may start: one in a worker process of a busy machine.

numpy's wheels bundle OpenBLAS, which starts a thread per core for a large product or
eigendecomposition and lets idle threads spin. ``crossval --jobs 2`` runs two worker
processes on a 2-core machine; each worker's BLAS starting two more threads puts four busy
threads on two cores, and the spinning ones take the cores from the working ones: one fold's
posture prior (its inner-grid designs: a 15000 x 313 Gram matrix and its eigendecomposition,
22 times) took 35 s of CPU with two BLAS threads and 6.4 s with one, at load 5 (the same
numbers to about 1e-10: a different split of the products). The workers are already one a
core, so :func:`one_blas_thread` runs a job's work with one.

It calls OpenBLAS' own ``*openblas_set_num_threads*`` (found among the shared libraries this
process has loaded, as ``threadpoolctl`` does); with another BLAS, or none found, it changes
nothing.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: The names OpenBLAS builds give the setter and getter (numpy's wheels: the first pair).
_SETTERS = (
    "scipy_openblas_set_num_threads64_",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)
_GETTERS = (
    "scipy_openblas_get_num_threads64_",
    "openblas_get_num_threads64_",
    "openblas_get_num_threads",
)


def _openblas() -> tuple[Any, Any] | None:
    """``(setter, getter)`` of the OpenBLAS this process has loaded, or None."""
    import numpy  # noqa: F401  (loads numpy's BLAS)

    try:
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps if "openblas" in line.lower()})
    except OSError:  # not Linux
        return None
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in zip(_SETTERS, _GETTERS, strict=True):
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes, setter.restype = [ctypes.c_int], None
                getter.argtypes, getter.restype = [], ctypes.c_int
                return setter, getter
    return None


def blas_threads() -> int | None:
    """The number of threads OpenBLAS may use now, or None (no OpenBLAS found)."""
    found = _openblas()
    return None if found is None else int(found[1]())


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one BLAS thread; the number before is restored after it."""
    found = _openblas()
    if found is None:
        yield
        return
    setter, getter = found
    before = int(getter())
    setter(1)
    try:
        yield
    finally:
        setter(before)


__all__ = ["blas_threads", "one_blas_thread"]
