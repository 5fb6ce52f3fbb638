"""Segment frames and joint centres of a movement trial, carried by the technical clusters.

Pipeline per trial: short gaps filled (:mod:`~rhubm_qp.datasets.mocap.gaps`), optionally low-pass
filtered (:mod:`~rhubm_qp.datasets.mocap.filtering`), each cluster fitted
rigidly to its static reference in every frame (:mod:`~rhubm_qp.datasets.mocap.rigid`), and the
static calibration's frames and landmarks mapped through the cluster poses
(:mod:`~rhubm_qp.datasets.mocap.calibration`):

=================  ==============================================================
quantity           carried by
=================  ==============================================================
thorax frame       thorax cluster (sternum + contralateral acromion cluster)
GH centre          mean of the acromion-cluster (SCoRE ``c_a``, moves with the girdle)
                   and upper-arm-cluster (``c_b``) predictions
humerus frame      upper-arm cluster; elbow centre (epicondyle midpoint) too
forearm frame      forearm cluster; wrist centre (styloid midpoint) too
hand frame         hand cluster
=================  ==============================================================

The thorax cluster's reference shape is the trial's own (:mod:`~rhubm_qp.datasets.mocap.thorax`);
the other clusters keep their static shape, which carries the anatomical calibration. A frame is
**flagged** where a cluster it needs has fewer than three visible markers after gap filling, or
fits worse than that cluster's own noise allows with no single outlying marker to blame
(:mod:`~rhubm_qp.datasets.mocap.quality`). Flagged frames carry NaN for that segment; nothing is
extrapolated.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.datasets.io import MarkerTrial
from rhubm_qp.exceptions import MissingMarkerError, RhubmError

from .calibration import Calibration
from .filtering import lowpass
from .gaps import MAX_GAP_FRAMES, GapMethod, fill_gaps
from .quality import (
    MAX_CLUSTER_RMS,
    ClusterQuality,
    checked_fit,
    frozen_frames,
    swaps_across,
)
from .rigid import RigidFit
from .thorax import ThoraxShape, trial_shape

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

__all__ = ["MAX_CLUSTER_RMS", "SegmentKinematics", "track_segments"]


@dataclass(frozen=True, eq=False)
class SegmentKinematics:
    """Measured segment frames and joint centres of one trial, in the trial's lab frame.

    Attributes:
        time: (N,) [s].
        rotations: ``thorax``, ``humerus``, ``forearm``, ``hand`` -> (N, 3, 3) anatomical
            frames (columns x, y, z); NaN where flagged.
        points: ``shoulder`` (GH: mean of its two predictions, ``shoulder_acromion`` by the
            acromion cluster and ``shoulder_humerus`` by the upper-arm cluster, as Ehrig et al.
            2006 recommend), ``elbow``, ``wrist``, ``elbow_forearm`` (elbow carried by the
            forearm cluster), ``wrist_hand`` (wrist carried by the hand cluster), ``sternum``,
            ``acromion`` and ``contralateral_acromion`` (cluster centroids), ``fingertip``
            -> (N, 3) [m].
        valid: Cluster name -> (N,) True where its pose is trusted (``quality[name].valid``).
        cluster_rms: Cluster name -> (N,) RMS of the rigid fit [m].
        quality: Cluster name -> its noise, threshold, dropouts, outliers, dropped markers.
        filled: (N, M) markers interpolated over short gaps (M = the marker set's markers).
        unfilled: (N, M) markers still missing.
        marker_names: The M names of ``filled``/``unfilled``.
        flags: (N,) True where any arm segment or the thorax is unavailable.
        max_gap: The gap cap used [frames].
        source: The movement trial's file.
        thorax_shape: ``"trial"`` or ``"static"`` (:mod:`~rhubm_qp.datasets.mocap.thorax`).
    """

    time: Array
    rotations: Mapping[str, Array]
    points: Mapping[str, Array]
    valid: Mapping[str, BoolArray]
    cluster_rms: Mapping[str, Array]
    quality: Mapping[str, ClusterQuality]
    filled: BoolArray
    unfilled: BoolArray
    marker_names: tuple[str, ...]
    flags: BoolArray
    max_gap: int
    source: str = ""
    thorax_shape: str = "trial"

    @property
    def n_frames(self) -> int:
        """Number of frames N."""
        return int(self.time.shape[0])

    def flag_reasons(self) -> list[str]:
        """Why frames are flagged or repaired, cluster by cluster (empty if nothing is)."""
        return [line for seg, q in self.quality.items() for line in q.describe(seg)]


def _centroid(
    calibration: Calibration, references: Mapping[str, Array], names: tuple[str, ...]
) -> Array:
    """Centroid of some cluster markers in their cluster's reference shape [m]."""
    for seg, cluster in calibration.markerset.clusters.items():
        if set(names) <= set(cluster):
            ref = references[seg]
            return np.mean([ref[cluster.index(n)] for n in names], axis=0)
    raise MissingMarkerError(
        calibration.source, f"no cluster of the marker set holds {', '.join(names)}"
    )


def track_segments(
    trial: MarkerTrial,
    calibration: Calibration,
    max_gap: int = MAX_GAP_FRAMES,
    method: GapMethod = "cubic",
    positions: Array | None = None,
    lowpass_hz: float | None = None,
    thorax: ThoraxShape = "trial",
) -> SegmentKinematics:
    """Segment frames and joint centres in every frame of a movement trial.

    Args:
        trial: The movement trial (lab frame, metres).
        calibration: The participant's static calibration (ideally with a SCoRE GH centre).
        max_gap: Gap-filling cap [frames].
        method: Gap interpolation.
        positions: Optional (N, M_trial, 3) replacement of ``trial.positions`` (e.g. mirrored
            for a left arm), same marker order.
        lowpass_hz: If given, the gap-filled markers are low-pass filtered at this cut-off
            [Hz] (:mod:`~rhubm_qp.datasets.mocap.filtering`) before the cluster fits.
        thorax: The thorax cluster's reference shape: ``"trial"`` (default, the trial's first
            frames) or ``"static"`` (:mod:`~rhubm_qp.datasets.mocap.thorax`).

    Raises:
        MissingMarkerError: A marker the set needs is not in the trial.
        RhubmError: An unknown ``thorax``.
    """
    if thorax not in ("trial", "static"):
        raise RhubmError(f"thorax: expected 'trial' or 'static', got {thorax!r}")
    names = calibration.markerset.movement_markers
    trial.require(names)
    cols = [trial.index(n) for n in names]
    raw = trial.positions if positions is None else np.asarray(positions, dtype=float)
    gaps = fill_gaps(raw[:, cols], max_gap=max_gap, method=method)
    markers = gaps.positions
    if lowpass_hz is not None:
        markers = lowpass(markers, trial.rate, lowpass_hz)
    index = {n: i for i, n in enumerate(names)}
    references = dict(calibration.references)
    fits: dict[str, RigidFit] = {}
    quality: dict[str, ClusterQuality] = {}
    measured_of: dict[str, Array] = {}
    for seg, cluster in calibration.markerset.clusters.items():
        measured = measured_of[seg] = markers[:, [index[n] for n in cluster]]
        if seg == "thorax" and thorax == "trial":
            references[seg] = trial_shape(references[seg], measured)
        fits[seg], quality[seg] = checked_fit(references[seg], measured, cluster)
        frozen = frozen_frames(raw[:, [cols[index[n]] for n in cluster]])
        if frozen.any():  # markers that do not move are no measurement (quality docstring)
            q = quality[seg]
            quality[seg] = replace(q, outlier=q.outlier | frozen, frozen=frozen)
    quality = swaps_across(quality, fits, references, measured_of)  # labels of two clusters
    valid = {seg: q.valid for seg, q in quality.items()}

    def carry(fit: RigidFit, ok: BoolArray, point: Array) -> Array:
        out = fit.apply(point)
        out[~ok] = np.nan
        return out

    def carry_rot(fit: RigidFit, ok: BoolArray, rot: Array) -> Array:
        out = fit.rotation @ rot
        out[~ok] = np.nan
        return out

    cal = calibration
    rotations = {
        "thorax": carry_rot(fits["thorax"], valid["thorax"], cal.rotations["thorax"]),
        "humerus": carry_rot(fits["humerus"], valid["humerus"], cal.rotations["humerus"]),
        "forearm": carry_rot(fits["forearm"], valid["forearm"], cal.rotations["forearm"]),
        "hand": carry_rot(fits["hand"], valid["hand"], cal.rotations["hand"]),
    }
    tip_name = cal.markerset.landmarks.get("fingertip")
    tip = markers[:, index[tip_name]] if tip_name in index else np.full((trial.n_frames, 3), np.nan)
    gh_a = carry(fits["acromion"], valid["acromion"], cal.gh_acromion)
    gh_b = carry(fits["humerus"], valid["humerus"], cal.gh_humerus)
    gh = np.where(np.isfinite(gh_a) & np.isfinite(gh_b), 0.5 * (gh_a + gh_b), np.fmax(gh_a, gh_b))
    ms = cal.markerset
    points = {
        "sternum": carry(
            fits["thorax"], valid["thorax"], _centroid(cal, references, (ms.landmarks["sternum"],))
        ),
        "shoulder": gh,
        "shoulder_acromion": gh_a,
        "shoulder_humerus": gh_b,
        "acromion": carry(
            fits["acromion"], valid["acromion"], _centroid(cal, references, ms.acromion)
        ),
        "contralateral_acromion": carry(
            fits["thorax"], valid["thorax"], _centroid(cal, references, ms.contralateral_acromion)
        ),
        "elbow": carry(fits["humerus"], valid["humerus"], cal.elbow),
        "wrist": carry(fits["forearm"], valid["forearm"], cal.wrist),
        "elbow_forearm": carry(fits["forearm"], valid["forearm"], cal.elbow),
        "wrist_hand": carry(fits["hand"], valid["hand"], cal.wrist),
        "fingertip": tip,
    }
    flags = ~np.logical_and.reduce([v for v in valid.values()])
    for arr in (*rotations.values(), *points.values()):
        arr.setflags(write=False)
    return SegmentKinematics(
        time=np.asarray(trial.time, dtype=float).copy(),
        rotations=MappingProxyType(rotations),
        points=MappingProxyType(points),
        valid=MappingProxyType(valid),
        cluster_rms=MappingProxyType({seg: f.rms for seg, f in fits.items()}),
        quality=MappingProxyType(quality),
        filled=gaps.filled,
        unfilled=gaps.missing,
        marker_names=tuple(names),
        flags=flags,
        max_gap=gaps.max_gap,
        source=str(trial.source),
        thorax_shape=thorax,
    )
