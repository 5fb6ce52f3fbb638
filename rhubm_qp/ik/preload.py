"""Imported by the fork server of the worker processes
(:data:`rhubm_qp._plumbing.parallel.PRELOAD`): numba, its compiler's registries and the
kernels that every step's setup calls first are loaded there once, so that each worker forked
from the server starts with them (about 0.5 s of ``import numba`` and numba's first cache load
per worker otherwise, paid after the worker is forked, on the way to its first trial). The
server does it while the command checks its input and lists the trials, before any worker
exists.

Only what is safe before a fork is done here: numba's compiled code (no threads of its own for
these kernels) and DAQP's C functions with their self-check (:func:`~rhubm_qp.ik.fast_step`),
on plain arrays of the signatures the tracker uses (``float64`` C arrays: no new compilation);
no MuJoCo model and no BLAS call of any size. Without numba (the ``fast`` extra absent, or
``RHUBM_QP_NO_JIT=1``) it does nothing.
"""

from __future__ import annotations

import numpy as np

from rhubm_qp._plumbing.jit import ENABLED


def load_kernels() -> None:
    """Load numba and the step's first kernels (compiled on a first run after an install)."""
    if not ENABLED:
        return
    from rhubm_qp.body.rotations import pose_error_single
    from rhubm_qp.ik.fast_step import _c_solver

    eye = np.eye(4)
    pose_error_single(eye, eye.copy(), np.zeros(6))  # numba, its registries, the pose error
    _c_solver()  # DAQP's C call and the self-check of the QP kernels


try:
    load_kernels()
except Exception:  # a failure here must not end the fork server: a worker meets it at its step
    pass
