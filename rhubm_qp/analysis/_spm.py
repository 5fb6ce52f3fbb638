"""The spm1d adapter: paired t-tests on 1-D continua (dissertation section 3.6).

Imported only when a comparison is run (:mod:`rhubm_qp.analysis.phase_dominance` imports it
inside the function), so ``import rhubm_qp`` and ``import rhubm_qp.analysis`` do not load spm1d.
Nothing outside this module touches spm1d.

``spm1d.stats.ttest_paired(a, b)`` is ``spm1d.stats.ttest(a - b)`` after data checks; the
adapter calls ``ttest`` on the difference itself, because ``ttest_paired`` also refuses a node
where ``a`` or ``b`` *alone* has zero variance (e.g. a criterion normalised to 0 at the same
node in every subject) although the difference there may vary. What spm1d cannot take, and what
this adapter does instead:

* Nodes where the paired differences have (numerically) zero variance over the subjects (e.g.
  both criteria at exactly the same normalised value in every subject) stop
  ``spm1d.stats.ttest_paired`` with an error, and would break its smoothness estimate. They
  carry no test: they are left out through spm1d's region of interest (``roi``), their
  differences filled in by linear interpolation from the tested nodes (so the smoothness
  estimate sees a continuous field), and they are reported as untested (``t`` = NaN there).
  Such nodes also end a cluster.
* If no node can be tested (e.g. two identical criteria), no test is run: no cluster, ``t`` all
  NaN, threshold NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import spm1d
from numpy.typing import NDArray

from rhubm_qp.exceptions import AnalysisError

Array = NDArray[np.float64]

#: A node whose difference has a standard deviation below this (times max(1, max |d|)) is
#: untestable (zero variance up to rounding).
ZERO_STD_RTOL = 1e-10


@dataclass(frozen=True)
class SPMCluster:
    """A supra-threshold cluster of SPM{t}: nodes ``start .. end`` (interpolated to the
    threshold crossing, in node units 0 .. Q-1), its sign (+1: a > b) and p-value."""

    start: float
    end: float
    sign: int
    p: float


@dataclass(frozen=True)
class SPMResult:
    """SPM{t} of ``a - b`` (Q,) (NaN at untested nodes), the critical threshold, the clusters,
    the tested-node mask (Q,) and the degrees of freedom."""

    t: Array
    threshold: float
    clusters: tuple[SPMCluster, ...]
    tested: NDArray[np.bool_]
    df: float


def paired_ttest(a: Array, b: Array, alpha: float, two_tailed: bool = True) -> SPMResult:
    """``spm1d.stats.ttest_paired(a, b).inference(alpha, two_tailed=two_tailed)`` (module
    docstring: computed as ``ttest(a - b)``, untestable nodes left out).

    Args:
        a: Observations (J, Q): J subjects, Q nodes.
        b: The paired observations (J, Q).
        alpha: Type I error rate of the test (random field theory, whole continuum).
        two_tailed: Two-tailed inference (clusters of either sign).

    Raises:
        AnalysisError: spm1d failed (the message carries spm1d's).
    """
    diff = np.asarray(a, float) - np.asarray(b, float)
    n_subjects, n_nodes = diff.shape
    scale = max(1.0, float(np.max(np.abs(diff)))) if diff.size else 1.0
    tested = diff.std(axis=0) > ZERO_STD_RTOL * scale
    if not np.any(tested):
        return SPMResult(np.full(n_nodes, np.nan), np.nan, (), tested, float(n_subjects - 1))
    roi = None
    if not np.all(tested):
        nodes = np.arange(n_nodes)
        diff = np.array([np.interp(nodes, nodes[tested], row[tested]) for row in diff])
        roi = tested
    try:
        spm = spm1d.stats.ttest(diff, roi=roi)
        inference = spm.inference(alpha, two_tailed=two_tailed)
    except Exception as exc:  # spm1d raises bare exceptions of its own; keep ours
        raise AnalysisError(f"spm1d paired t-test failed: {str(exc).strip()}") from exc
    t = np.ma.filled(np.ma.masked_array(spm.z, mask=~tested), np.nan).astype(float)
    clusters = tuple(
        SPMCluster(float(c.endpoints[0]), float(c.endpoints[1]), int(c.csign), float(c.P))
        for c in inference.clusters
    )
    return SPMResult(t, float(inference.zstar), clusters, tested, float(spm.df[1]))
