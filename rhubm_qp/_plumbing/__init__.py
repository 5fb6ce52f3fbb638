"""Private plumbing: code that any layer may use and that imports nothing of the package but
:mod:`rhubm_qp.exceptions`.

* ``parallel``: picklable jobs run in this process, a process pool (fork server or spawn) or on
  dask (:class:`~rhubm_qp._plumbing.parallel.Workers`);
* ``fingerprint``: the code fingerprints that key the measured-trial cache
  (:mod:`rhubm_qp.datasets.trial_cache`, on the data side: it rebuilds the trial's model and
  fit from plain arrays) and the bounded reading of regular files;
* ``version``: the package version.

Not part of the public API: names may change without notice.
"""
