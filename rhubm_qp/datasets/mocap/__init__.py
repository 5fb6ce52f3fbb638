"""Motion capture to the model's joint angles: segments, joint centres, calibration, the fit.

Pipeline (CAST: calibrated anatomical systems technique):

1. :func:`calibrate` a marker set (:func:`ue_adl_markerset`) on the static trial: cluster
   reference geometries, anatomical landmarks, anatomical frames, the vertical;
2. :func:`functional_shoulder`: the SCoRE glenohumeral centre from movement trials
   (:meth:`Calibration.with_score`);
3. :func:`measure_motion` per movement trial: gaps filled (:func:`fill_gaps`, cap
   :data:`MAX_GAP_FRAMES`), the thorax cluster's shape taken from the trial's start
   (:func:`trial_shape`), clusters fitted and judged against their own fit noise
   (:func:`checked_fit`, :class:`ClusterQuality`), segment frames and joint centres tracked
   (:func:`track_segments`), the base frame placed (:func:`trial_base`), the model fitted
   (:func:`fit_model` to :class:`FitTargets`, residuals :class:`FitResiduals`) ->
   :class:`MeasuredMotion` with ``q`` (N, 10), residuals, flags and why
   (:meth:`MeasuredMotion.flag_reasons`).

Marker sets with anatomical markers in every frame (the pyomeca box-lifting c3d) skip the
calibration: see :mod:`rhubm_qp.datasets.mocap.anatomical`.
"""

from __future__ import annotations

from .base import BaseFrame, fit_targets, trial_base
from .calibration import (
    Calibration,
    calibrate,
    cluster_fits,
    functional_shoulder,
    implausible_for_pooling,
)
from .fit import FitError, ModelFit, TorsoMode, fit_model, rotation_angle
from .gaps import MAX_GAP_FRAMES, GapFill, fill_gaps
from .joint_centres import ScoreResult, score_centre
from .markersets import BOX_LIFTING, AnatomicalMarkerSet, MarkerSet, ue_adl_markerset
from .pipeline import MeasuredMotion, measure_motion
from .quality import MAX_CLUSTER_RMS, ClusterQuality, checked_fit, noise_threshold
from .residuals import FitResiduals, FitWeights
from .rigid import RigidFit, rigid_fit
from .segments import SegmentKinematics, track_segments
from .targets import FitTargets
from .thorax import ThoraxShape, trial_shape

__all__ = [
    "BOX_LIFTING",
    "MAX_CLUSTER_RMS",
    "MAX_GAP_FRAMES",
    "AnatomicalMarkerSet",
    "BaseFrame",
    "Calibration",
    "ClusterQuality",
    "FitError",
    "FitResiduals",
    "FitTargets",
    "FitWeights",
    "GapFill",
    "MarkerSet",
    "MeasuredMotion",
    "ModelFit",
    "RigidFit",
    "ScoreResult",
    "SegmentKinematics",
    "ThoraxShape",
    "TorsoMode",
    "calibrate",
    "checked_fit",
    "cluster_fits",
    "fill_gaps",
    "fit_model",
    "fit_targets",
    "functional_shoulder",
    "implausible_for_pooling",
    "measure_motion",
    "noise_threshold",
    "rigid_fit",
    "rotation_angle",
    "score_centre",
    "track_segments",
    "trial_base",
    "trial_shape",
    "ue_adl_markerset",
]
