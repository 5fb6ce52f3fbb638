"""Ridge regression on Gaussian radial basis functions: the posture prior's regressor.

``y(x) = mean + [exp(-gamma |x - c_1|^2), ..., exp(-gamma |x - c_M|^2), x, 1] @ coef``

with M centres ``c_m`` (k-means centres of the training features), the width ``gamma`` and the
ridge penalty ``lam`` chosen by leave-one-participant-out cross-validation inside the training
data (:func:`fit_rbf_ridge`). The linear and constant columns carry the trend, the RBF columns
the rest; the penalty ``lam * n`` is on every coefficient (the targets are centred first).

Why this regressor (leave-one-participant-out on the 8 shipped participants, right arm; see
the issue-11 report): a smooth regressor generalises across people better than a nearest-
neighbour lookup (mean 7-arm-joint RMS of the prior alone about 5 deg vs 7-9 deg for k-NN),
one prediction costs microseconds, and the file holds only the centres and coefficients.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.exceptions import PriorError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class RBFRidge:
    """A fitted RBF ridge regressor (module docstring).

    Attributes:
        centres: (M, F) RBF centres in feature space.
        gamma: RBF width: ``exp(-gamma |x - c|^2)``.
        coef: (M + F + 1, T) coefficients (RBF columns, linear columns, constant).
        mean: (T,) target mean added back.
        lam: The ridge penalty it was fitted with (for the record).
    """

    centres: Array
    gamma: float
    coef: Array
    mean: Array
    lam: float = 0.0

    def __post_init__(self) -> None:
        m, f = np.shape(self.centres)
        if np.shape(self.coef)[0] != m + f + 1 or np.shape(self.coef)[1] != np.shape(self.mean)[0]:
            raise PriorError(
                f"RBFRidge: coef {np.shape(self.coef)} does not match centres "
                f"{np.shape(self.centres)} and mean {np.shape(self.mean)}"
            )
        # |c|^2 once, for the expansion |x - c|^2 = |x|^2 - 2 x.c + |c|^2
        object.__setattr__(self, "_c2", np.einsum("mf,mf->m", self.centres, self.centres))

    @property
    def n_features(self) -> int:
        return int(self.centres.shape[1])

    @property
    def n_targets(self) -> int:
        return int(self.coef.shape[1])

    def design(self, x: Array) -> Array:
        """The design matrix (N, M + F + 1) of features (N, F)."""
        return _design(x, self.centres, self._c2, self.gamma)  # type: ignore[attr-defined]

    def predict(self, x: Array) -> Array:
        """Targets (N, T) of features (N, F), vectorised over rows."""
        return self.design(x) @ self.coef + self.mean

    def predict_one(self, x: Array) -> Array:
        """Targets (T,) of one feature vector (F,): the per-frame path (no (N, .) temporaries)."""
        c = self.centres
        m, f = c.shape
        d2 = self._c2 - 2.0 * (c @ x) + x @ x  # type: ignore[attr-defined]
        np.maximum(d2, 0.0, out=d2)
        phi = np.exp(-self.gamma * d2)
        coef = self.coef
        return phi @ coef[:m] + x @ coef[m : m + f] + coef[m + f] + self.mean


def _design(x: Array, centres: Array, c2: Array, gamma: float) -> Array:
    n, f = x.shape
    m = centres.shape[0]
    out = np.empty((n, m + f + 1))
    d2 = np.einsum("nf,nf->n", x, x)[:, None] - 2.0 * (x @ centres.T) + c2[None, :]
    np.maximum(d2, 0.0, out=d2)
    np.exp(-gamma * d2, out=out[:, :m])
    out[:, m : m + f] = x
    out[:, m + f] = 1.0
    return out


def choose_centres(x: Array, n_centres: int, seed: int = 0, iterations: int = 10) -> Array:
    """k-means centres of the rows of ``x``: a seeded random subset refined by ``iterations``
    vectorised Lloyd steps (an empty cluster keeps its centre). Deterministic for a seed."""
    n = x.shape[0]
    k = int(min(n_centres, n))
    if k < 1:
        raise PriorError("no training features to place RBF centres on")
    rng = np.random.default_rng(seed)
    centres = x[rng.choice(n, k, replace=False)].copy()
    x2 = np.einsum("nf,nf->n", x, x)
    for _ in range(iterations):
        d2 = x2[:, None] - 2.0 * (x @ centres.T) + np.einsum("kf,kf->k", centres, centres)
        label = np.argmin(d2, axis=1)
        counts = np.bincount(label, minlength=k)
        # per column, the rows added in order: np.add.at(sums, label, x)'s sums, cheaper
        sums = np.stack(
            [np.bincount(label, weights=x[:, f], minlength=k) for f in range(x.shape[1])], axis=1
        )
        filled = counts > 0
        centres[filled] = sums[filled] / counts[filled, None]
    return centres


@dataclass(frozen=True)
class RidgeFit:
    """Sufficient statistics of one RBF design, for solving many penalties cheaply."""

    centres: Array
    gamma: float
    eigvals: Array
    eigvecs: Array
    projected: Array  # V^T Phi^T (Y - mean)
    mean: Array
    n: int

    def solve(self, lam: float) -> RBFRidge:
        """The ridge solution ``(Phi^T Phi + lam n I)^-1 Phi^T (Y - mean)``."""
        coef = self.eigvecs @ (self.projected / (self.eigvals + lam * self.n)[:, None])
        return RBFRidge(self.centres, self.gamma, coef, self.mean, lam)


def ridge_statistics(x: Array, y: Array, centres: Array, gamma: float) -> RidgeFit:
    """Build the design on training rows ``x`` (N, F), targets ``y`` (N, T)."""
    mean = y.mean(axis=0)
    c2 = np.einsum("mf,mf->m", centres, centres)
    phi = _design(x, centres, c2, gamma)
    gram = phi.T @ phi
    eigvals, eigvecs = np.linalg.eigh(gram)
    eigvals = np.maximum(eigvals, 0.0)
    projected = eigvecs.T @ (phi.T @ (y - mean))
    return RidgeFit(centres, gamma, eigvals, eigvecs, projected, mean, x.shape[0])


@dataclass(frozen=True)
class CVResult:
    """The inner cross-validation of :func:`fit_rbf_ridge`.

    Attributes:
        gammas, lams: The grid.
        scores: (len(gammas), len(lams)) mean held-out score (lower is better).
        gamma, lam: The chosen pair.
        groups: The held-out groups, in order.
    """

    gammas: tuple[float, ...]
    lams: tuple[float, ...]
    scores: Array
    gamma: float
    lam: float
    groups: tuple[str, ...]


def fit_rbf_ridge(
    x: Array,
    y: Array,
    groups: Sequence[str],
    *,
    gammas: Sequence[float] = (1.0, 2.0, 5.0),
    lams: Sequence[float] = (1e-4, 1e-3, 1e-2),
    n_centres: int = 500,
    score_columns: Sequence[int] | None = None,
    seed: int = 0,
) -> tuple[RBFRidge, CVResult]:
    """Fit an RBF ridge regressor, choosing ``gamma`` and ``lam`` by leave-one-group-out CV.

    For each held-out group (participant) the centres are placed on the other groups' features
    only, so the held-out score sees nothing of the held-out person. The score is the RMS over
    the held-out rows of ``score_columns`` (default all), averaged over columns and groups. The
    final model is fitted on all rows with the chosen pair. With one group or a single grid
    point, no CV.

    Args:
        x: (N, F) features; y: (N, T) targets; groups: (N,) group label per row.
        gammas, lams: The grid.
        n_centres: Number of RBF centres (k-means).
        score_columns: Target columns the CV score averages (e.g. the 7 arm joints).
        seed: k-means seed.

    Raises:
        PriorError: Shapes disagree, non-finite values, or no rows.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    g = np.asarray(groups)
    if x.ndim != 2 or y.ndim != 2 or x.shape[0] != y.shape[0] or g.shape != (x.shape[0],):
        raise PriorError(
            f"training data: features {x.shape}, targets {y.shape} and groups {g.shape} must "
            "share their first dimension"
        )
    if x.shape[0] == 0 or not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise PriorError("training data: no rows, or non-finite features/targets")
    gammas = tuple(float(v) for v in gammas)
    lams = tuple(float(v) for v in lams)
    cols = np.arange(y.shape[1]) if score_columns is None else np.asarray(score_columns)
    labels = tuple(str(v) for v in dict.fromkeys(g.tolist()))
    scores = np.zeros((len(gammas), len(lams)))
    if len(labels) > 1 and scores.size > 1:
        for label in labels:
            held = g == label
            centres = kept_centres(x[~held], n_centres, seed)
            for i, gamma in enumerate(gammas):
                stats = kept_statistics(x[~held], y[~held], centres, gamma)
                phi = None  # the held-out rows' design: the same for every penalty
                for j, lam in enumerate(lams):
                    model = stats.solve(lam)
                    phi = model.design(x[held]) if phi is None else phi
                    err = (phi @ model.coef + model.mean)[:, cols] - y[held][:, cols]
                    scores[i, j] += np.sqrt(np.mean(err**2, axis=0)).mean() / len(labels)
    best_i, best_j = (int(k) for k in np.unravel_index(int(np.argmin(scores)), scores.shape))
    centres = kept_centres(x, n_centres, seed)
    model = kept_statistics(x, y, centres, gammas[best_i]).solve(lams[best_j])
    return model, CVResult(gammas, lams, scores, gammas[best_i], lams[best_j], labels)


# ------------------------------------------------------------------ shared designs
#: Designs kept per process (:func:`kept_statistics`): an inner-CV fold's, about 1 MB each
#: (a fit of the shipped data makes 22: the last four folds' a worker trained).
CACHED_DESIGNS = 96
_DESIGNS: OrderedDict[tuple[Any, ...], RidgeFit] = OrderedDict()
_CENTRES: OrderedDict[tuple[Any, ...], Array] = OrderedDict()


def _digest(*arrays: Array) -> bytes:
    """A digest of arrays' shapes, dtypes and bytes (what the kept designs are keyed by)."""
    digest = hashlib.blake2b(digest_size=20)
    for a in arrays:
        digest.update(repr((a.shape, a.dtype.str)).encode())
        digest.update(np.ascontiguousarray(a).tobytes())
    return digest.digest()


def _keep(cache: OrderedDict[tuple[Any, ...], Any], key: tuple[Any, ...], value: Any) -> None:
    """Keep ``value`` (the oldest entry leaves past :data:`CACHED_DESIGNS`)."""
    cache[key] = value
    while len(cache) > CACHED_DESIGNS:
        cache.popitem(last=False)


def _read_only(*arrays: Array) -> None:
    for array in arrays:
        array.flags.writeable = False  # shared by every hit: nobody may change it


def kept_centres(x: Array, n_centres: int, seed: int = 0) -> Array:
    """:func:`choose_centres` of ``x``, kept per process by the rows' bytes (read-only).

    The same rows recur: an inner-CV fold's training rows (everyone but the held-out person)
    are the rows of that person's out-of-fold prior in the same fit
    (:mod:`rhubm_qp.prior.fit`), and across the folds of a cross-validation that run in one
    process, outer fold A's inner fold B trains on outer fold B's inner fold A's rows. A hit
    returns what the computation gives on the same bytes (it is deterministic).
    """
    key = (_digest(x), int(n_centres), int(seed))
    centres = _CENTRES.get(key)
    if centres is None:
        centres = choose_centres(x, n_centres, seed)
        _read_only(centres)
        _keep(_CENTRES, key, centres)
        return centres
    _CENTRES.move_to_end(key)
    return centres


def kept_statistics(x: Array, y: Array, centres: Array, gamma: float) -> RidgeFit:
    """:func:`ridge_statistics`, kept per process like :func:`kept_centres` (read-only)."""
    key = (_digest(x, y, centres), float(gamma))
    fit = _DESIGNS.get(key)
    if fit is None:
        fit = ridge_statistics(x, y, centres, gamma)
        _read_only(fit.eigvals, fit.eigvecs, fit.projected, fit.mean)
        _keep(_DESIGNS, key, fit)
        return fit
    _DESIGNS.move_to_end(key)
    return fit
