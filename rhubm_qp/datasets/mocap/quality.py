"""When a cluster's pose is trusted: a threshold from the cluster's own fit noise, and one
outlying marker left out rather than the frame lost.

A cluster's rigid fit leaves an RMS marker residual per frame
(:mod:`~rhubm_qp.datasets.mocap.rigid`). Its level is the cluster's own: on the 128 shipped UE ADL
trials (both arms, markers low-passed at 10 Hz) the per-trial median is 0.1-1.4 mm for the upper-arm
and forearm clusters, up to
3.4 mm for an acromion cluster and 4.3 mm for a hand cluster whose markers sit a little
differently than in the static trial, and 0.3-4.0 mm for the thorax (sternum + contralateral
acromion cluster, its shape taken from the trial, :mod:`~rhubm_qp.datasets.mocap.thorax`). One
constant cut either flags a clean cluster's whole trial or lets a marker jump through on another.

**Threshold (per trial and cluster).** The cluster's *noise* is the median RMS over the frames
where its pose is defined, its *spread* 1.4826 times the median absolute deviation. A frame's
fit is an outlier above::

    threshold = min(noise + max(OUTLIER_SPREADS * spread, MIN_EXCESS), MAX_CLUSTER_RMS)

``MIN_EXCESS`` = 3 mm: a marker moving 6 mm or more against the other three raises a 4-marker
cluster's RMS by about that much; below it the pose error is a degree or two. ``MAX_CLUSTER_RMS``
= 15 mm is the ceiling whatever the noise (a cluster that never fits better than that has lost
its shape). On the shipped trials the largest excess over a cluster's own noise is 3.3 mm (a
hand cluster), so nothing there is an outlier.

**One marker left out.** In a frame above the threshold with at least four visible markers,
the cluster is refitted leaving out each marker in turn; when the best of those fits is as good
as the cluster's ordinary frames (``noise + max(OUTLIER_SPREADS * spread, RESCUE_EXCESS)``,
``RESCUE_EXCESS`` = 1 mm), the frame keeps that pose and the marker is recorded as dropped (a
marker knocked, swapped with a ghost, or mislabelled for a few frames). The bar is lower than
the outlier threshold because three markers can absorb part of a fourth's error by turning:
with two of four markers 20 mm off, the best three-marker fit still reaches 3 mm RMS, while
with one off it is back at the noise (0.5 mm; ``tests/mocap/test_mocap_thorax_quality.py``).
Two bad markers of four cannot be told from a deformed cluster: those frames are flagged.

**Two markers swapped** (their labels exchanged, e.g. ``RLAR1`` <-> ``RLAR2`` from some frame
on). Before a single marker is left out, a frame above the threshold is refitted with each pair
of its markers exchanged; when the best exchange fits as well as the cluster's ordinary frames
(the bar of the one-marker rescue), the two markers fit each other's places: the frame is
flagged as a swap, naming the pair. Leaving one of the two out would not do: with two markers
of a nearly isosceles triangle exchanged, the three left fit a pose turned by tens of degrees
(the elbow RMS of a trial went from 16.8 to 30 deg, with "one outlying marker left out"). A
marker swapped with one of *another* cluster is left out of each cluster by the rescue (the
poses stay right); :func:`swaps_across` then finds that each sits where the other cluster puts
the other, and those frames are flagged as a swap as well. On the shipped trials no frame is
above its threshold, so neither test changes them.

**Frozen markers.** A cluster whose every marker keeps exactly the same coordinates, as read,
for :data:`FROZEN_FRAMES` frames or more in a row (a marker set replaced by a constant, a
stuck export) is no measurement of its segment, however well it fits its shape: those frames
are flagged (:func:`frozen_frames`). Real markers jitter by tenths of a millimetre; no frame of
the 128 shipped trials repeats the previous one exactly, in any cluster.

**Flagged** (no pose for the segment): fewer than three visible markers after gap filling (or
collinear ones: a *dropout*, named with its markers), or an outlier no single left-out marker
explains.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from .gaps import gap_runs
from .rigid import RigidFit, rigid_fit

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Ceiling of every cluster's threshold [m].
MAX_CLUSTER_RMS = 0.015
#: Least excess over the cluster's noise that makes a frame an outlier [m].
MIN_EXCESS = 0.003
#: Robust spreads above the noise that make a frame an outlier.
OUTLIER_SPREADS = 6.0
#: Least excess over the noise that a fit without one marker may keep to be accepted [m].
RESCUE_EXCESS = 0.001
#: Frames in a row with bit-identical cluster markers that make a frozen run (module docstring).
FROZEN_FRAMES = 5
#: Largest distance [m] of a marker from where another cluster's pose puts the marker it was
#: swapped with (:func:`swaps_across`).
SWAP_DISTANCE = 0.010


@dataclass(frozen=True, eq=False)
class ClusterQuality:
    """How far one cluster's pose can be trusted in each frame of a trial.

    Attributes:
        markers: The cluster's marker names.
        noise: Median RMS of its fit over the frames with a pose [m] (NaN if none).
        spread: 1.4826 x the median absolute deviation of that RMS [m].
        threshold: RMS above which a frame is an outlier [m].
        dropout: (N,) fewer than three visible (non-collinear) markers.
        outlier: (N,) above the threshold and not explained by one left-out marker.
        dropped: (N,) index into ``markers`` of the marker left out, -1 where none.
        missing: (N, M) markers not visible (after gap filling).
        swapped: (N,) index into ``swap_pairs`` of the two markers found exchanged, -1 where
            none (those frames are outliers).
        swap_pairs: The pairs of marker names ``swapped`` indexes (within the cluster, or
            ``(own, other cluster's)`` across clusters).
        frozen: (N,) frames of a frozen run (:func:`frozen_frames`; outliers too), or None.
    """

    markers: tuple[str, ...]
    noise: float
    spread: float
    threshold: float
    dropout: BoolArray
    outlier: BoolArray
    dropped: NDArray[np.int64]
    missing: BoolArray
    swapped: NDArray[np.int64] | None = None
    swap_pairs: tuple[tuple[str, str], ...] = ()
    frozen: BoolArray | None = None

    @property
    def valid(self) -> BoolArray:
        """(N,) True where the cluster's pose is trusted."""
        return ~(self.dropout | self.outlier)

    def describe(self, segment: str, named: bool = True) -> list[str]:
        """Plain sentences on this cluster's flagged and repaired frames (empty if none), each
        starting with the cluster and its markers unless ``named`` is False."""
        label = f"{segment} cluster ({', '.join(self.markers)})" if named else segment
        out = []
        if self.dropout.any():
            lost = self.missing[self.dropout].sum(axis=0)
            names = ", ".join(f"{m} {int(k)}" for m, k in zip(self.markers, lost, strict=True) if k)
            out.append(
                f"{label}: fewer than 3 markers visible in {int(self.dropout.sum())} frames "
                f"({_runs(self.dropout)}; frames missing per marker: {names or 'none'})"
            )
        swapped = self.swapped if self.swapped is not None else np.full(0, -1)
        for k, (a, b) in enumerate(self.swap_pairs):
            mask = swapped == k
            if mask.any():
                out.append(
                    f"{label}: markers {a} and {b} swapped (each fits the other's place) in "
                    f"{int(mask.sum())} frames ({_runs(mask)}): flagged"
                )
        frozen = self.frozen if self.frozen is not None else np.zeros_like(self.outlier)
        if frozen.any():
            out.append(
                f"{label}: markers frozen (the same coordinates in consecutive frames) in "
                f"{int(frozen.sum())} frames ({_runs(frozen)}): flagged"
            )
        other = self.outlier & ~frozen
        if swapped.size:
            other &= ~(swapped >= 0)
        if other.any():
            out.append(
                f"{label}: {int(other.sum())} frames fit worse than "
                f"{self.threshold * 1e3:.1f} mm RMS (its noise {self.noise * 1e3:.1f} mm; "
                f"{_runs(other)})"
            )
        if (self.dropped >= 0).any():  # (those of a swap across clusters are named above)
            counts = np.bincount(self.dropped[self.dropped >= 0], minlength=len(self.markers))
            names = ", ".join(
                f"{m} in {int(k)}" for m, k in zip(self.markers, counts, strict=True) if k
            )
            out.append(f"{label}: one outlying marker left out ({names} frames)")
        return out


def _runs(mask: BoolArray, shown: int = 3) -> str:
    runs = gap_runs(mask)
    text = ", ".join(f"{a}-{b - 1}" if b - a > 1 else f"{a}" for a, b in runs[:shown])
    more = f" and {len(runs) - shown} more runs" if len(runs) > shown else ""
    return f"frames {text}{more}"


def noise_threshold(rms: Array) -> tuple[float, float, float]:
    """``(noise, spread, threshold)`` [m] of a cluster's per-frame RMS (module docstring);
    NaN RMS (no pose) are ignored; with none, the threshold is :data:`MAX_CLUSTER_RMS`."""
    r = np.asarray(rms, dtype=float)
    r = r[np.isfinite(r)]
    if r.size == 0:
        return float("nan"), float("nan"), MAX_CLUSTER_RMS
    noise = float(np.median(r))
    spread = float(1.4826 * np.median(np.abs(r - noise)))
    threshold = min(noise + max(OUTLIER_SPREADS * spread, MIN_EXCESS), MAX_CLUSTER_RMS)
    return noise, spread, threshold


def checked_fit(
    reference: Array, measured: Array, markers: tuple[str, ...]
) -> tuple[RigidFit, ClusterQuality]:
    """Rigid fit of a cluster with its noise threshold and single-marker outliers left out.

    Args:
        reference: (M, 3) the cluster's reference shape [m].
        measured: (N, M, 3) marker positions [m], NaN where missing.
        markers: The M marker names (for the messages).

    Returns:
        The fit (outlier frames keep their pose; use ``quality.valid``) and its quality.
    """
    meas = np.asarray(measured, dtype=float)
    fit = rigid_fit(reference, meas)
    noise, spread, threshold = noise_threshold(fit.rms)
    finite = np.all(np.isfinite(meas), axis=-1)
    dropped = np.full(fit.valid.shape[0], -1, dtype=np.int64)
    high = fit.valid & (fit.rms > threshold)
    idx = np.flatnonzero(high & (fit.n_visible >= 4))
    rotation, translation = fit.rotation.copy(), fit.translation.copy()
    rms, n_visible = fit.rms.copy(), fit.n_visible.copy()
    ordinary = noise + max(OUTLIER_SPREADS * spread, RESCUE_EXCESS)
    swapped = np.full(fit.valid.shape[0], -1, dtype=np.int64)
    pairs = [(i, j) for i in range(len(markers)) for j in range(i + 1, len(markers))]
    if idx.size:  # two markers exchanged: they fit each other's places (module docstring)
        best = np.full(idx.size, np.inf)
        best_k = np.full(idx.size, -1)
        for k, (i, j) in enumerate(pairs):
            exchanged = meas[idx].copy()
            exchanged[:, [i, j]] = exchanged[:, [j, i]]
            f = rigid_fit(reference, exchanged)
            better = f.valid & (f.rms < best)
            best = np.where(better, f.rms, best)
            best_k = np.where(better, k, best_k)
        hit = np.isfinite(best) & (best <= min(ordinary, threshold))
        swapped[idx[hit]] = best_k[hit]
        idx = idx[~hit]
    if idx.size:
        best = np.full(idx.size, np.inf)
        best_j = np.full(idx.size, -1)
        best_fit: list[RigidFit | None] = [None] * len(markers)
        for j in range(len(markers)):
            vis = finite[idx].copy()
            if not vis[:, j].any():
                continue
            vis[:, j] = False
            f = rigid_fit(reference, meas[idx], vis)
            better = f.valid & (f.rms < best)
            best = np.where(better, f.rms, best)
            best_j = np.where(better, j, best_j)
            best_fit[j] = f
        ok = np.isfinite(best) & (best <= min(ordinary, threshold))
        for j, candidate in enumerate(best_fit):
            take = ok & (best_j == j)
            if candidate is None or not take.any():
                continue
            f = candidate
            rows = idx[take]
            rotation[rows], translation[rows] = f.rotation[take], f.translation[take]
            rms[rows], n_visible[rows] = f.rms[take], f.n_visible[take]
            dropped[rows] = j
    outlier = high & (dropped < 0)  # a swap among them
    repaired = RigidFit(
        rotation=rotation, translation=translation, rms=rms, n_visible=n_visible, valid=fit.valid
    )
    quality = ClusterQuality(
        markers=tuple(markers),
        noise=noise,
        spread=spread,
        threshold=threshold,
        dropout=~fit.valid,
        outlier=outlier,
        dropped=dropped,
        missing=~finite,
        swapped=swapped,
        swap_pairs=tuple((markers[i], markers[j]) for i, j in pairs),
    )
    return repaired, quality


def frozen_frames(raw: Array, least: int = FROZEN_FRAMES) -> BoolArray:
    """(N,) frames of runs of at least ``least`` frames in which every marker of a cluster
    (``raw``: (N, M, 3) as read, before gap filling or filtering) has exactly the coordinates
    of the frame before (module docstring; a run includes its first frame)."""
    pos = np.asarray(raw, dtype=float)
    n = pos.shape[0]
    same = np.zeros(n, dtype=bool)
    if n > 1:
        with np.errstate(invalid="ignore"):
            same[1:] = np.all(pos[1:] == pos[:-1], axis=(1, 2))
    out = np.zeros(n, dtype=bool)
    for start, stop in gap_runs(same):
        if stop - start + 1 >= least:
            out[max(start - 1, 0) : stop] = True
    return out


def swaps_across(
    quality: dict[str, ClusterQuality],
    fits: dict[str, RigidFit],
    references: dict[str, Array],
    measured: dict[str, Array],
) -> dict[str, ClusterQuality]:
    """The clusters' qualities with the frames where a marker of one cluster and a marker of
    another were exchanged flagged as swaps (module docstring): in each frame where cluster A
    left out marker a and cluster B marker b, and a lies within :data:`SWAP_DISTANCE` of
    where B's pose puts b, and b of where A's pose puts a.

    Args:
        quality, fits, references: Per cluster, of :func:`checked_fit`.
        measured: Per cluster, its (N, M, 3) marker positions as fitted.
    """
    out = dict(quality)
    names = list(quality)
    for ia, seg_a in enumerate(names):
        for seg_b in names[ia + 1 :]:
            qa, qb = out[seg_a], out[seg_b]
            both = np.flatnonzero((qa.dropped >= 0) & (qb.dropped >= 0))
            if not both.size:
                continue
            a, b = qa.dropped[both], qb.dropped[both]
            at_b = fits[seg_b].apply(references[seg_b])[both, b]  # where B puts b
            at_a = fits[seg_a].apply(references[seg_a])[both, a]
            with np.errstate(invalid="ignore"):
                near = (
                    np.linalg.norm(measured[seg_a][both, a] - at_b, axis=-1) < SWAP_DISTANCE
                ) & (np.linalg.norm(measured[seg_b][both, b] - at_a, axis=-1) < SWAP_DISTANCE)
            if not near.any():
                continue
            rows = both[near]
            for seg, own, q, other, theirs in (
                (seg_a, a, qa, seg_b, b),
                (seg_b, b, qb, seg_a, a),
            ):
                pairs = list(q.swap_pairs)
                swapped = q.swapped.copy() if q.swapped is not None else np.full(q.dropped.size, -1)
                for r, m, t in zip(rows, own[near], theirs[near], strict=True):
                    pair = (q.markers[m], f"{quality[other].markers[t]} ({other})")
                    if pair not in pairs:
                        pairs.append(pair)
                    swapped[r] = pairs.index(pair)
                outlier = q.outlier.copy()
                outlier[rows] = True
                out[seg] = replace(q, outlier=outlier, swapped=swapped, swap_pairs=tuple(pairs))
    return out
