"""The spm1d adapter: paired t-tests on 1-D continua (dissertation section 3.6).

Imported only when a comparison is run (:mod:`rhubm_qp.evaluate.analysis.phase_dominance` imports it
inside the function), so ``import rhubm_qp`` and ``import rhubm_qp.evaluate.analysis`` do not load
spm1d. Nothing outside this module touches spm1d.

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
  estimate sees a continuous field; where that fill has no variance either, e.g. between
  differences of opposite sign, by the nearest tested node's), and they are reported as
  untested (``t`` = NaN there).
  Such nodes also end a cluster.
* If no node can be tested (e.g. two identical criteria), no test is run: no cluster, ``t`` all
  NaN, threshold NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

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


def critical_threshold(a: float, df: float, resels: Any, n_nodes: int) -> float:
    """The RFT critical threshold ``u`` of SPM{t} with ``sf(u) = a`` (Bonferroni-limited, as
    ``spm1d``'s inference): the root of spm1d's own survival function
    ``rft1d.t.sf_resels(u, df, resels, withBonf=True, nNodes=n_nodes)``.

    spm1d finds it by Nelder-Mead on the squared difference (``xtol`` 1e-9, about 50 ms per
    test); Brent's method on the monotone difference finds the same root (to 1e-9) in about a
    tenth of the time, which matters for thousands of tests (cross-validation folds x phases x
    pairs). Bracket: the uncorrected 0-D threshold ``t.isf(a)`` below (RFT only raises it) and
    the Bonferroni threshold ``t.isf(a / n_nodes)`` above (the correction never exceeds it).
    """
    from scipy import optimize, stats

    def excess(u: float) -> float:
        return float(spm1d.rft1d.t.sf_resels(u, df, resels, withBonf=True, nNodes=n_nodes)) - a

    lo = float(stats.t.isf(a, df)) - 1e-6
    hi = float(stats.t.isf(a / max(n_nodes, 1), df)) + 1e-6
    if excess(lo) <= 0.0:  # no correction at all (e.g. a field of one resel)
        return lo + 1e-6
    if excess(hi) > 0.0:  # cannot happen (Bonferroni bounds it); fall back to spm1d's search
        return float(spm1d.rft1d.t.isf_resels(a, df, resels, withBonf=True, nNodes=n_nodes))
    return float(optimize.brentq(excess, lo, hi, xtol=1e-12, rtol=1e-12))


def _threshold_of(spm: Any) -> Any:
    """A replacement for ``spm._isf(a, withBonf)`` of an SPM{t} (:func:`critical_threshold`)."""

    def isf(a: float, with_bonf: bool) -> float:
        if not with_bonf:  # not what the adapter asks for; keep spm1d's own search
            return float(spm1d.rft1d.t.isf_resels(a, spm.df[1], spm.resels, nNodes=spm.Q))
        return critical_threshold(a, float(spm.df[1]), spm.resels, int(spm.Q))

    return isf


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
        filled = np.array([np.interp(nodes, nodes[tested], row[tested]) for row in diff])
        # A linear fill can itself have no variance (neighbours of opposite differences, e.g.
        # a criterion and its mirror image): spm1d refuses any such node, so those copy
        # their nearest tested node instead.
        flat = ~tested & ~(filled.std(axis=0) > ZERO_STD_RTOL * scale)
        known = nodes[tested]
        for j in nodes[flat]:
            filled[:, j] = diff[:, known[np.argmin(np.abs(known - j))]]
        diff, roi = filled, tested
    try:
        spm = spm1d.stats.ttest(diff, roi=roi)
        spm._isf = _threshold_of(spm)  # the same root as spm1d's, found ~10x faster
        inference = spm.inference(alpha, two_tailed=two_tailed)
    except Exception as exc:  # spm1d raises bare exceptions of its own; keep ours
        raise AnalysisError(f"spm1d paired t-test failed: {str(exc).strip()}") from exc
    t = np.ma.filled(np.ma.masked_array(spm.z, mask=~tested), np.nan).astype(float)
    clusters = tuple(
        SPMCluster(float(c.endpoints[0]), float(c.endpoints[1]), int(c.csign), float(c.P))
        for c in inference.clusters
    )
    return SPMResult(t, float(inference.zstar), clusters, tested, float(spm.df[1]))
