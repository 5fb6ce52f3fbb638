"""Private plumbing: code that any layer may use and that imports nothing of the package but
:mod:`rhubm_qp.exceptions`.

* ``parallel``: picklable jobs run in this process, a process pool (fork server or spawn) or on
  dask (:class:`~rhubm_qp._plumbing.parallel.Workers`);
* ``trial_cache``: the measured-trial cache, keyed by the raw files' content and the code;
* ``fingerprint``: the code fingerprints that key it (read from the source files);
* ``version``: the package version.

Not part of the public API: names may change without notice.
"""
