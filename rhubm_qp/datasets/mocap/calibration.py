"""Static-trial calibration (CAST): landmarks and anatomical frames in the technical clusters.

**Technical frames.** Each cluster's reference geometry is its marker positions in the static
trial (mean over its frames), in the static trial's lab coordinates. A movement frame's
cluster pose is the rigid map from those reference positions to the measured ones
(:func:`~rhubm_qp.datasets.mocap.rigid.rigid_fit`), so a point or a frame given in static
coordinates is carried into every movement frame by its cluster's pose. Nothing here uses the lab
axes of either trial, except the vertical described next.

**Anatomical frames at the static trial** (:mod:`rhubm_qp.datasets.mocap.frames`): humerus from the
GH centre and the epicondyles (carried by the upper-arm cluster), forearm from the elbow centre and
the styloids (forearm cluster), hand from the wrist centre, the metacarpal marker and the
styloids (hand cluster), thorax from "up" and the two acromion clusters (thorax cluster: the
sternum and the contralateral acromion cluster). The thorax cluster's static shape only starts
each movement trial's own shape (:mod:`~rhubm_qp.datasets.mocap.thorax`): the other shoulder does
not sit against the sternum in the static trial as it does in the movement trials.

**The hand's long axis.** It runs from the wrist centre toward the metacarpal marker (``RFB``,
about 0.1 m distal of the styloids); the marker's radial-ulnar placement is not documented (it
sits 0-29 mm radial of the forearm axis in the static trials, i.e. nearer the index than the
middle-finger metacarpal in some participants), so its radial-ulnar component is removed: the
static trial is taken as zero wrist deviation, while its flexion is measured.

**Lab-orientation independence and the vertical.** Which way the participant faces is never
assumed: the thorax's left-right axis comes from the acromions and its forward axis from the
sternum. The model's base frame needs the true vertical (gravity is -y), and the sternum and
acromions alone give only a rough one: the normal of the plane through the two acromions and
the sternum points 10-30 degrees behind the vertical in the UE ADL static trials (the sternum
marker sits below the acromions). So "up" is that normal *snapped* to the lab axis (+-X, +-Y
or +-Z) nearest to it when one lies within :data:`SNAP_ANGLE_DEG` (motion-capture labs have a
vertical axis: Vicon's default is +Z, others use +Y); otherwise the normal itself is used and
``up_source`` says so. The thorax frame's tilt in the static trial is *not* used as a trunk
angle: the contralateral acromion cluster moves with that arm's calibration pose, so the torso
joints are zeroed at each movement trial's start instead (:mod:`rhubm_qp.datasets.mocap.base`).

**GH centre.** The static trial has only the tubercle prior; :func:`functional_shoulder` adds
the SCoRE centre from movement trials (:mod:`rhubm_qp.datasets.mocap.joint_centres`), and
:meth:`Calibration.with_score` rebuilds the humerus frame on it.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.datasets.io import MarkerTrial
from rhubm_qp.exceptions import DataFormatError, MissingMarkerError

from . import frames as fr
from .joint_centres import ScoreResult, gh_prior, midpoint, score_centre
from .markersets import MarkerSet
from .rigid import RigidFit, rigid_fit

Array = NDArray[np.float64]

#: A lab axis within this angle of the marker-based "up" is taken as the vertical [deg].
SNAP_ANGLE_DEG = 45.0


@dataclass(frozen=True, eq=False)
class Calibration:
    """The static calibration of one participant's arm.

    Attributes:
        markerset: The marker set.
        references: Segment -> (M, 3) cluster marker positions in static coordinates [m].
        landmarks: Role -> (3,) landmark positions in static coordinates [m].
        up: (3,) unit vertical (static lab coordinates).
        up_source: ``"lab axis +Z"`` (etc.) or ``"sternum-acromion plane"``.
        elbow: (3,) epicondyle midpoint [m]; ``wrist``: styloid midpoint [m].
        gh_prior: (3,) anatomical GH prior [m] (greater tubercle, 25 mm medial).
        gh_acromion: (3,) GH centre fixed in the acromion cluster (SCoRE) or the prior.
        gh_humerus: (3,) GH centre fixed in the upper-arm cluster (SCoRE) or the prior.
        score: The SCoRE result, or None while only the prior is known.
        rotations: Segment -> (3, 3) anatomical frame at the static trial (columns x, y, z).
        source: The static trial's file.
    """

    markerset: MarkerSet
    references: Mapping[str, Array]
    landmarks: Mapping[str, Array]
    up: Array
    up_source: str
    elbow: Array
    wrist: Array
    gh_prior: Array
    gh_acromion: Array
    gh_humerus: Array
    score: ScoreResult | None
    rotations: Mapping[str, Array]
    source: str

    @property
    def gh_method(self) -> str:
        """``"SCoRE"`` once a functional estimate is in, else ``"prior"``."""
        return "SCoRE" if self.score is not None else "prior"

    @property
    def gh_static(self) -> Array:
        """(3,) GH centre at the static trial: mean of its two cluster-fixed estimates [m]."""
        return 0.5 * (self.gh_acromion + self.gh_humerus)

    @property
    def static_lengths(self) -> dict[str, float]:
        """Segment lengths at the static trial [m]: ``upper_arm`` (GH to elbow centre),
        ``forearm`` (elbow to wrist centre), ``hand`` (wrist centre to the metacarpal marker,
        i.e. the MCP head; the palm centre is taken there), ``shoulder_offset`` (GH to the
        sternum along the thorax's lateral axis)."""
        lm = self.landmarks
        z = self.rotations["thorax"][:, 2]
        return {
            "upper_arm": float(np.linalg.norm(self.gh_static - self.elbow)),
            "forearm": float(np.linalg.norm(self.elbow - self.wrist)),
            "hand": float(np.linalg.norm(lm["metacarpal"] - self.wrist)),
            "shoulder_offset": float(abs((self.gh_static - lm["sternum"]) @ z)),
        }

    def with_score(self, score: ScoreResult) -> Calibration:
        """The calibration with a functional GH centre (humerus frame rebuilt from it)."""
        rotations = dict(self.rotations)
        lm = self.landmarks
        rotations["humerus"] = fr.humerus_frame(
            0.5 * (score.centre_a + score.centre_b),
            lm["lateral_epicondyle"],
            lm["medial_epicondyle"],
        )
        return replace(
            self,
            gh_acromion=score.centre_a.copy(),
            gh_humerus=score.centre_b.copy(),
            score=score,
            rotations=MappingProxyType(rotations),
        )


def static_positions(trial: MarkerTrial, names: Sequence[str]) -> dict[str, Array]:
    """Mean position over the trial of each marker [m] (the mean, unlike a per-coordinate
    median, does not depend on the lab axes).

    Raises:
        MissingMarkerError: A marker is absent from the file or never visible.
    """
    trial.require(names)
    out: dict[str, Array] = {}
    never = []
    for name in names:
        xyz = trial.marker(name)
        ok = np.all(np.isfinite(xyz), axis=1)
        if not ok.any():
            never.append(name)
            continue
        out[name] = np.mean(xyz[ok], axis=0)
    if never:
        raise MissingMarkerError(
            trial.source, f"marker(s) {', '.join(never)} never visible in the static trial"
        )
    return out


def find_up(rough_up: Array) -> tuple[Array, str]:
    """Snap a rough vertical to the nearest lab axis within :data:`SNAP_ANGLE_DEG`."""
    u = np.asarray(rough_up, dtype=float)
    u = u / np.linalg.norm(u)
    k = int(np.argmax(np.abs(u)))
    if np.abs(u[k]) >= np.cos(np.deg2rad(SNAP_ANGLE_DEG)):
        axis = np.zeros(3)
        axis[k] = np.sign(u[k])
        return axis, f"lab axis {'+' if u[k] > 0 else '-'}{'XYZ'[k]}"
    return u, "sternum-acromion plane"


def calibrate(static: MarkerTrial, markerset: MarkerSet) -> Calibration:
    """Calibrate a marker set on a static trial (module docstring).

    Raises:
        MissingMarkerError: A cluster marker or landmark is absent or never visible.
        DataFormatError: Degenerate geometry (coincident acromions, collinear landmarks).
    """
    pos = static_positions(static, markerset.static_markers)
    refs = {seg: np.array([pos[n] for n in names]) for seg, names in markerset.clusters.items()}
    lm = {role: pos[name] for role, name in markerset.landmarks.items()}
    ipsi = np.mean([pos[n] for n in markerset.acromion], axis=0)
    contra = np.mean([pos[n] for n in markerset.contralateral_acromion], axis=0)
    lateral = ipsi - contra
    if np.linalg.norm(lateral) < 0.1:
        raise DataFormatError(
            static.source,
            f"the acromion clusters are {np.linalg.norm(lateral) * 1000:.0f} mm apart; "
            "expected a shoulder width (> 100 mm)",
        )
    lateral /= np.linalg.norm(lateral)
    forward = lm["sternum"] - 0.5 * (ipsi + contra)
    forward -= (forward @ lateral) * lateral
    if np.linalg.norm(forward) < 0.01:
        raise DataFormatError(
            static.source, "the sternum marker lies on the acromion line; cannot tell forward"
        )
    rough_up = np.cross(lateral, forward / np.linalg.norm(forward))  # y = z x x
    up, up_source = find_up(rough_up)
    thorax = fr.thorax_frame(up, contra, ipsi)
    prior = gh_prior(lm["greater_tubercle"], thorax[:, 2])
    elbow = midpoint(lm["lateral_epicondyle"], lm["medial_epicondyle"])
    wrist = midpoint(lm["radial_styloid"], lm["ulnar_styloid"])
    forearm = fr.forearm_frame(elbow, lm["radial_styloid"], lm["ulnar_styloid"])
    # Hand long axis: wrist centre -> metacarpal marker, with its radial-ulnar component (in
    # the forearm frame) removed: zero wrist deviation at the static trial (module docstring).
    to_mcp = lm["metacarpal"] - wrist
    to_mcp -= (to_mcp @ forearm[:, 2]) * forearm[:, 2]
    rotations = {
        "thorax": thorax,
        "humerus": fr.humerus_frame(prior, lm["lateral_epicondyle"], lm["medial_epicondyle"]),
        "forearm": forearm,
        "hand": fr.hand_frame(wrist, wrist + to_mcp, lm["radial_styloid"], lm["ulnar_styloid"]),
    }
    for seg, rot in rotations.items():
        if not np.all(np.isfinite(rot)):
            raise DataFormatError(static.source, f"degenerate landmarks for the {seg} frame")
    return Calibration(
        markerset=markerset,
        references=MappingProxyType(refs),
        landmarks=MappingProxyType(lm),
        up=up,
        up_source=up_source,
        elbow=elbow,
        wrist=wrist,
        gh_prior=prior,
        gh_acromion=prior.copy(),
        gh_humerus=prior.copy(),
        score=None,
        rotations=MappingProxyType(rotations),
        source=static.source,
    )


def cluster_fits(
    positions: Array,
    names: Sequence[str],
    calibration: Calibration,
    segments: Sequence[str] | None = None,
) -> dict[str, RigidFit]:
    """Rigid fits of the clusters of the calibration's marker set, to their static shapes.

    Args:
        positions: (N, M, 3) marker positions [m] (gaps NaN).
        names: The M marker names of ``positions``.
        calibration: The static calibration.
        segments: Which clusters (default: every one).

    Raises:
        MissingMarkerError: A cluster marker is not among ``names``.
    """
    index = {n: i for i, n in enumerate(names)}
    out = {}
    clusters = calibration.markerset.clusters
    for seg in clusters if segments is None else segments:
        cluster = clusters[seg]
        missing = [n for n in cluster if n not in index]
        if missing:
            raise MissingMarkerError(
                "cluster_fits", f"{seg} cluster marker(s) {', '.join(missing)} not in the trial"
            )
        out[seg] = rigid_fit(calibration.references[seg], positions[:, [index[n] for n in cluster]])
    return out


#: The size of a cluster in a movement trial over its size in the static trial beyond which the
#: trial is not pooled (:func:`implausible_for_pooling`): on the 128 shipped trials 0.986-1.016.
POOL_SCALE_LIMITS = (0.9, 1.1)
#: The rigid-fit RMS of a pooled cluster [m] that no frame of a pooled trial may exceed (the
#: quality ceiling, :data:`~rhubm_qp.datasets.mocap.quality.MAX_CLUSTER_RMS`): on the shipped trials
#: the largest is 3.8 mm (an acromion cluster); a marker spike of 500 mm gives about 250 mm.
POOL_MAX_RMS = 0.015


def implausible_for_pooling(
    positions: Array,
    names: Sequence[str],
    calibration: Calibration,
    fits: Mapping[str, RigidFit],
) -> str | None:
    """Why a movement trial's markers must not enter a calibration pooled over trials (the
    SCoRE shoulder centre), or None when they are plausible.

    A cluster whose median size (RMS distance of its markers from their centroid) is outside
    :data:`POOL_SCALE_LIMITS` of its static size is in another unit (centimetres under a
    millimetre header give 0.1); a cluster whose rigid fit exceeds :data:`POOL_MAX_RMS` in
    any frame holds a spike or a marker that left it. Either would move the pooled centre of
    every other trial of the arm, so such a trial is left out of the pool (its own
    measurement then says what is wrong with it).

    Args:
        positions: (N, M, 3) the trial's marker positions [m] as read.
        names: The M marker names.
        calibration: The static calibration.
        fits: The trial's fits of the pooled clusters (:func:`cluster_fits`).
    """
    index = {n: i for i, n in enumerate(names)}
    for seg, fit in fits.items():
        ref = np.asarray(calibration.references[seg], dtype=float)
        pts = np.asarray(positions, dtype=float)[
            :, [index[n] for n in calibration.markerset.clusters[seg]]
        ]
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # frames without markers
            centred = pts - np.nanmean(pts, axis=1, keepdims=True)
            size = np.nanmedian(np.sqrt(np.nanmean(np.sum(centred**2, axis=-1), axis=-1)))
        static = float(np.sqrt(np.mean(np.sum((ref - ref.mean(axis=0)) ** 2, axis=-1))))
        scale = float(size) / static if static > 0 else float("nan")
        lo, hi = POOL_SCALE_LIMITS
        if np.isfinite(scale) and not lo <= scale <= hi:
            return (
                f"its {seg} cluster is {scale:.2f} times its size in the static trial (another "
                "unit than the file's header says?)"
            )
        rms = np.where(fit.valid, fit.rms, np.nan)
        if np.any(rms > POOL_MAX_RMS):
            k = int(np.nanargmax(rms))
            return (
                f"its {seg} cluster fits its static shape to {rms[k] * 1e3:.0f} mm RMS in frame "
                f"{k} (over {POOL_MAX_RMS * 1e3:.0f} mm: a spike, or a marker off the cluster)"
            )
    return None


def functional_shoulder(
    calibration: Calibration, fits: Sequence[Mapping[str, RigidFit]]
) -> ScoreResult:
    """SCoRE GH centre between the acromion and upper-arm clusters, pooled over trials.

    Args:
        calibration: The static calibration (gives the prior).
        fits: Per movement trial, the cluster fits of :func:`cluster_fits`.
    """
    acro = [f["acromion"] for f in fits]
    hum = [f["humerus"] for f in fits]
    return score_centre(
        np.concatenate([f.rotation for f in acro]),
        np.concatenate([f.translation for f in acro]),
        np.concatenate([f.rotation for f in hum]),
        np.concatenate([f.translation for f in hum]),
        calibration.gh_prior,
    )
