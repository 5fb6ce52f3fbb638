"""Motion capture to the model's joint angles: segments, joint centres, calibration, the fit.

Pipeline (CAST: calibrated anatomical systems technique):

1. :func:`calibrate` a marker set (:func:`ue_adl_markerset`) on the static trial: cluster
   reference geometries, anatomical landmarks, anatomical frames, the vertical;
2. :func:`functional_shoulder`: the SCoRE glenohumeral centre from movement trials
   (:meth:`Calibration.with_score`);
3. :func:`measure_motion` per movement trial: gaps filled (:func:`fill_gaps`, cap
   :data:`MAX_GAP_FRAMES`), clusters fitted (:func:`rigid_fit`), segment frames and joint
   centres tracked (:func:`track_segments`), the base frame placed (:func:`trial_base`), the
   model fitted (:func:`fit_model`) -> :class:`MeasuredMotion` with ``q`` (N, 10), residuals
   and flags.

Marker sets with anatomical markers in every frame (the pyomeca box-lifting c3d) skip the
calibration: see :mod:`rhubm_qp.mocap.anatomical`.
"""

from __future__ import annotations

from .base import BaseFrame, fit_targets, trial_base
from .calibration import Calibration, calibrate, cluster_fits, functional_shoulder
from .fit import FitError, FitTargets, FitWeights, ModelFit, fit_model, rotation_angle
from .gaps import MAX_GAP_FRAMES, GapFill, fill_gaps
from .joint_centres import ScoreResult, score_centre
from .markersets import BOX_LIFTING, AnatomicalMarkerSet, MarkerSet, ue_adl_markerset
from .pipeline import MeasuredMotion, measure_motion
from .rigid import RigidFit, rigid_fit
from .segments import SegmentKinematics, track_segments

__all__ = [
    "BOX_LIFTING",
    "MAX_GAP_FRAMES",
    "AnatomicalMarkerSet",
    "BaseFrame",
    "Calibration",
    "FitError",
    "FitTargets",
    "FitWeights",
    "GapFill",
    "MarkerSet",
    "MeasuredMotion",
    "ModelFit",
    "RigidFit",
    "ScoreResult",
    "SegmentKinematics",
    "calibrate",
    "cluster_fits",
    "fill_gaps",
    "fit_model",
    "fit_targets",
    "functional_shoulder",
    "measure_motion",
    "rigid_fit",
    "rotation_angle",
    "score_centre",
    "track_segments",
    "trial_base",
    "ue_adl_markerset",
]
