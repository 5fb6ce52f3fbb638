"""Optional compilation of the hot loops with numba (the ``fast`` extra): :func:`njit`.

``pip install rhubm-qp[fast]`` brings numba; without it (or with the environment variable
``RHUBM_QP_NO_JIT=1``, read once at import) :func:`njit` returns None and every caller keeps its
pure-numpy code, which gives the same numbers (to rounding: the compiled kernels do the same
operations in plain floating point, where numpy's BLAS calls may fuse a multiply and an add;
``tests/test_kernels.py`` holds the two paths together).

The compiled code is cached on disk (``cache=True``: numba's ``__pycache__`` beside the module,
else its per-user cache folder, else ``NUMBA_CACHE_DIR``), so only the first process after an
install or an edit pays for the compilation (a few seconds); a function is compiled on its first
call, not at import, and numba itself is imported then (``import numba`` takes ~0.5 s and
loads scipy: ``import rhubm_qp`` stays light). Where no cache folder is writable numba
refuses ``cache=True``: the function is then compiled in memory in every process (still
correct, only slower to start).

**Trust (decision).** numba's cache files (``*.nbi``, ``*.nbc``) are pickles that numba loads
at the first call. They are trusted as the ``.pyc`` files beside them are: whoever can write
into the package's ``__pycache__`` (or the per-user cache folder) can change the code itself.
A ``NUMBA_CACHE_DIR`` that other users can write is not safe in the same way, so do not share
one between users; ``RHUBM_QP_NO_JIT=1`` runs without any cache.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__ = ["ENABLED", "Kernel", "njit"]


def _numba_wanted() -> bool:
    """numba installed (found, not imported: ``import numba`` costs ~0.5 s and loads scipy,
    which ``import rhubm_qp`` does not) and not switched off."""
    if os.environ.get("RHUBM_QP_NO_JIT", "").strip() not in ("", "0"):
        return False
    import importlib.util

    return importlib.util.find_spec("numba") is not None


#: True when the compiled kernels are used (numba installed and not switched off).
ENABLED: bool = _numba_wanted()


class Kernel:
    """A function compiled by numba on its first call (module docstring): numba is imported
    then, not when the module defining the kernel is. Calls go to the numba dispatcher
    (:attr:`dispatcher`); ``py_func`` is the plain Python function.

    A kernel that calls other kernels reads them as globals of its module: on compilation
    every :class:`Kernel` among those globals is compiled first and replaced there by its
    dispatcher (numba compiles calls to dispatchers, not to other objects).
    """

    def __init__(self, function: Callable[..., Any]) -> None:
        self.py_func = function
        self._dispatcher: Any = None
        self.__doc__ = function.__doc__
        self.__name__ = function.__name__

    @property
    def dispatcher(self) -> Any:
        """The numba dispatcher (numba imported and the function wrapped on first use)."""
        if self._dispatcher is None:
            self._dispatcher = _compile(self.py_func)
        return self._dispatcher

    def __call__(self, *args: Any) -> Any:
        return self.dispatcher(*args)

    def __getattr__(self, name: str) -> Any:  # signatures, ... of the dispatcher
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.dispatcher, name)


def _compile(function: Callable[..., Any]) -> Any:
    import numba

    module_globals = function.__globals__
    for name in function.__code__.co_names:
        value = module_globals.get(name)
        if isinstance(value, Kernel):  # a kernel it calls: a dispatcher in its module
            module_globals[name] = value.dispatcher
    try:
        return numba.njit(function, cache=True, nogil=True, error_model="numpy")
    except RuntimeError:  # no writable cache location for this module: compile in memory
        return numba.njit(function, nogil=True, error_model="numpy")


def njit(function: Callable[..., Any], depends: tuple[str, ...] = ()) -> Any:
    """``function`` as a :class:`Kernel`: compiled in nopython mode on its first call (cached
    on disk where possible, numpy's error model: a division by zero gives inf or NaN as in
    numpy, never an exception), or None without numba. The plain Python function stays
    reachable as ``.py_func`` (the tests run both).

    ``depends``: the modules (dotted names) whose compiled functions ``function`` calls.
    numba's cache checks only the source file of the function itself, so a kernel that calls
    another module's kernel would keep running that kernel's old code from the cache after an
    edit there; the hash of those modules' sources goes into the cache entry's name instead
    (a new entry whenever they change).
    """
    if not ENABLED:
        return None
    if depends:
        import functools
        import hashlib
        import importlib.util
        import types

        digest = hashlib.sha256()
        for name in depends:
            spec = importlib.util.find_spec(name)
            if spec is not None and spec.origin is not None:
                with open(spec.origin, "rb") as handle:
                    digest.update(handle.read())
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
    return Kernel(function)
