"""Optional compilation of the hot loops with numba (the ``fast`` extra): :func:`njit`.

``pip install rhubm-qp[fast]`` brings numba; without it (or with the environment variable
``RHUBM_QP_NO_JIT=1``, read once at import) :func:`njit` returns None and every caller keeps its
pure-numpy code, which gives the same numbers (to rounding: the compiled kernels do the same
operations in plain floating point, where numpy's BLAS calls may fuse a multiply and an add;
``tests/test_kernels.py`` holds the two paths together).

The compiled code is cached on disk (``cache=True``: numba's ``__pycache__`` beside the module,
else its per-user cache folder, else ``NUMBA_CACHE_DIR``), so only the first process after an
install or an edit pays for the compilation (a few seconds); a function is compiled on its first
call, not at import. Where no cache folder is writable numba refuses ``cache=True``: the
function is then compiled in memory in every process (still correct, only slower to start).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__ = ["ENABLED", "njit"]

_numba: Any
if os.environ.get("RHUBM_QP_NO_JIT", "").strip() not in ("", "0"):
    _numba = None
else:
    try:
        import numba as _numba
    except ImportError:  # the fast extra is not installed: the numpy paths
        _numba = None

#: True when the compiled kernels are used (numba installed and not switched off).
ENABLED: bool = _numba is not None


def njit(function: Callable[..., Any], depends: tuple[str, ...] = ()) -> Any:
    """``function`` compiled in nopython mode (cached on disk where possible, numpy's error
    model: a division by zero gives inf or NaN as in numpy, never an exception), or None
    without numba. The plain Python function stays reachable as ``.py_func`` (the tests run
    both).

    ``depends``: the modules (dotted names) whose compiled functions ``function`` calls.
    numba's cache checks only the source file of the function itself, so a kernel that calls
    another module's kernel would keep running that kernel's old code from the cache after an
    edit there; the hash of those modules' sources goes into the cache entry's name instead
    (a new entry whenever they change).
    """
    if _numba is None:
        return None
    if depends:
        import hashlib
        import importlib.util

        digest = hashlib.sha256()
        for name in depends:
            spec = importlib.util.find_spec(name)
            if spec is not None and spec.origin is not None:
                with open(spec.origin, "rb") as handle:
                    digest.update(handle.read())
        import functools
        import types

        original = function
        function = types.FunctionType(
            original.__code__,
            original.__globals__,
            original.__name__,
            original.__defaults__,
            original.__closure__,
        )
        functools.update_wrapper(function, original)
        function.__qualname__ = f"{original.__qualname__}_{digest.hexdigest()[:12]}"
    options = {"nogil": True, "error_model": "numpy"}
    try:
        return _numba.njit(cache=True, **options)(function)
    except RuntimeError:  # no writable cache location for this module: compile in memory
        return _numba.njit(**options)(function)
