"""Imported last by the fork server of the worker processes (:mod:`rhubm_qp._plumbing.parallel`),
after the modules the workers run: it computes the fingerprint of the measurement's code there, so
that every worker forked from the server keys the measured-trial cache by the code it actually
runs (imported when the server started), not by source files edited since
(:func:`~rhubm_qp._plumbing.fingerprint.source_fingerprint` is computed once per process and kept).
"""

from __future__ import annotations

from .keys import pin_code_fingerprint

try:
    pin_code_fingerprint()
except Exception:  # never the fork server's end (its preload survives ImportError only): a
    pass  # worker that needs the fingerprint computes it, and reports what fails, itself
