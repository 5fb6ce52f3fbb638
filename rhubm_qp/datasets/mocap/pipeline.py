"""Markers to joint angles in one call: track the segments, place the base, fit the model.

``measure_motion(trial, calibration, model)`` runs
:func:`~rhubm_qp.datasets.mocap.segments.track_segments` (gap filling, cluster fits, calibrated
frames and joint centres), :func:`~rhubm_qp.datasets.mocap.base.trial_base` (base frame, measured
torso angles) and :func:`~rhubm_qp.datasets.mocap.fit.fit_model`, and returns everything in a
:class:`MeasuredMotion`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.datasets.io import MarkerTrial

from .base import BaseFrame, fit_targets, trial_base, untracked_error
from .calibration import Calibration
from .fit import ModelFit, TorsoMode, fit_model
from .gaps import MAX_GAP_FRAMES
from .residuals import FitWeights
from .segments import SegmentKinematics, track_segments
from .targets import FitTargets
from .thorax import ThoraxShape

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MeasuredMotion:
    """Measured joint angles of one trial and how they were obtained.

    Attributes:
        time: (N,) [s].
        q: (N, 10) joint angles [rad] (= ``fit.q``).
        flags: (N,) True where the frame is unreliable (untracked segment, no convergence).
        fit: Residuals per frame.
        kinematics: The tracked segments (lab frame).
        base: The model's base frame in the lab.
        targets: What the model was fitted to (base frame).
        torso_measured: (N, 3) torso angles from the thorax markers [rad] (the fit's prior).
    """

    time: Array
    q: Array
    flags: NDArray[np.bool_]
    fit: ModelFit
    kinematics: SegmentKinematics
    base: BaseFrame
    targets: FitTargets
    torso_measured: Array

    def flag_reasons(self) -> list[str]:
        """Why frames are flagged (or repaired): cluster dropouts and outliers by name, and the
        frames the model fit did not converge on."""
        lines = self.kinematics.flag_reasons()
        stuck = ~self.fit.converged & self.kinematics.valid["humerus"]
        if stuck.any():
            lines.append(f"model fit: {int(stuck.sum())} frames did not converge")
        return lines


def measure_motion(
    trial: MarkerTrial,
    calibration: Calibration,
    model: UpperBodyModel,
    weights: FitWeights | None = None,
    torso: TorsoMode = "prior",
    max_gap: int = MAX_GAP_FRAMES,
    positions: Array | None = None,
    lowpass_hz: float | None = None,
    thorax: ThoraxShape = "trial",
) -> MeasuredMotion:
    """Joint angles of a movement trial in the model's convention.

    Args:
        trial: The movement trial.
        calibration: The participant's calibration (with its SCoRE GH centre).
        model: The participant's model (lengths from the same calibration).
        weights: Fit weights (default :class:`~rhubm_qp.datasets.mocap.fit.FitWeights`).
        torso: ``"prior"`` (default) or ``"fixed"`` torso joints.
        max_gap: Gap-filling cap [frames].
        positions: Replacement marker positions (e.g. mirrored for a left arm).
        lowpass_hz: Low-pass cut-off for the markers [Hz], or None (no filtering).
        thorax: The thorax cluster's shape, ``"trial"`` (default) or ``"static"``
            (:mod:`~rhubm_qp.datasets.mocap.thorax`).

    Raises:
        MissingMarkerError: A marker of the set is missing from the trial.
        ClusterTrackingError: The thorax and acromion clusters are never tracked together (no
            base frame), or the upper-arm cluster never is; names the trial and the cluster.
    """
    kin = track_segments(
        trial,
        calibration,
        max_gap=max_gap,
        positions=positions,
        lowpass_hz=lowpass_hz,
        thorax=thorax,
    )
    if not kin.valid["humerus"].any():
        raise untracked_error(kin, ("humerus",), "fit the model")
    base, q_torso = trial_base(kin, calibration, model)
    targets = fit_targets(kin, base, q_torso)
    fit = fit_model(model, targets, weights=weights, torso=torso, flags=kin.flags)
    return MeasuredMotion(
        time=kin.time,
        q=fit.q,
        flags=fit.flags,
        fit=fit,
        kinematics=kin,
        base=base,
        targets=targets,
        torso_measured=q_torso,
    )
