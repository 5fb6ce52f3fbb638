"""Markers to joint angles in one call: track the segments, place the base, fit the model.

``measure_motion(trial, calibration, model)`` runs
:func:`~rhubm_qp.datasets.mocap.segments.track_segments` (gap filling, cluster fits,
calibrated frames and joint centres), :func:`~rhubm_qp.datasets.mocap.base.trial_base` (base
frame, measured torso angles) and :func:`~rhubm_qp.datasets.mocap.fit.fit_model`, and returns
everything in a :class:`MeasuredMotion`.

**A misfit trial is no measurement** (:func:`misfit_reason`). When the fitted chain misses the
measured shoulder, elbow *and* wrist centres by more than :data:`MISFIT_MEDIAN_M` = 30 mm in
the median over the trial's frames, each of the three at once, the angles fitted are not the
person's: the trial's frames that miss all three by more than that are flagged, with the
reason (the three medians), and the evaluation keeps the trial out of every mean as it does a
trial under ``--min-reliable`` (``included = 0``, the reason in the summary:
:data:`rhubm_qp.evaluate.results.MISFIT_MEDIAN_MM`, the same 30 mm, read from the trial's fit
summary so that a measured ``.mot`` folder's trial is judged alike). The
threshold comes from the 128 shipped trials (both arms): their per-trial medians reach at most
15 / 23 / 26 mm (shoulder / elbow / wrist; the median trial 4 / 6 / 9 mm), and the smallest of
the three medians at most 14 mm (ADL006 drink 2, right); a fit that misses all three by 30 mm
in half of its frames is twice as far off as any shipped trial. Frames, not trials, of the
shipped data do reach it: at the top of ``comb_hair`` 7.7 % of all shipped frames miss all
three by more than 30 mm (up to 63 mm; 41 % of ADL005's second right comb-hair trial); those
frames are not flagged (the criterion is the trial's median), which is stated here rather than
hidden.

**Which cause** (:func:`misfit_cause`, named in the reason). In those shipped frames the
measured shoulder centre moves 50-69 mm against the thorax cluster's frame (5-14 mm in the
trials' other frames), the thorax cluster keeps its shape (2-3 mm RMS) and turns by 3-7 deg,
and the model's shoulder sits 48-59 mm *below* the measured one (ADL005 R comb hair 2, ADL006 R
comb hair 1, ADL003 L comb hair 1): the shoulder girdle rises (elevation, with protraction),
which the 10-joint chain, its shoulder fixed on the torso, has no joint for; not a thorax frame
gone wrong. A misfit trial's reason says which of the two its own frames show: the shoulder
centre's median displacement against the thorax frame over :data:`MISFIT_MEDIAN_M` (the
girdle), else a thorax cluster fitting worse than 5 mm RMS or turned by more than 20 deg (the
thorax frame), else neither.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.body.model import UpperBodyModel
from rhubm_qp.datasets.io import MarkerTrial
from rhubm_qp.exceptions import DataFormatError, FitError

from .base import BaseFrame, fit_targets, trial_base, untracked_error
from .calibration import Calibration
from .fit import ModelFit, TorsoMode, fit_model
from .gaps import MAX_GAP_FRAMES
from .residuals import FitWeights
from .segments import SegmentKinematics, track_segments
from .targets import FitTargets
from .thorax import ThoraxShape

Array = NDArray[np.float64]

#: The median marker-fit miss [m] above which, at the shoulder, the elbow and the wrist at once,
#: a trial is a misfit (module docstring).
MISFIT_MEDIAN_M = 0.030


def misfit_frames(fit: ModelFit) -> NDArray[np.bool_]:
    """(N,) frames whose fit misses the shoulder, elbow and wrist by more than
    :data:`MISFIT_MEDIAN_M` at once."""
    with np.errstate(invalid="ignore"):
        return np.asarray(
            (fit.shoulder_error > MISFIT_MEDIAN_M)
            & (fit.elbow_error > MISFIT_MEDIAN_M)
            & (fit.wrist_error > MISFIT_MEDIAN_M)
        )


def misfit_cause(kinematics: SegmentKinematics, frames: NDArray[np.bool_]) -> str:
    """What the misfit ``frames`` show (module docstring): the shoulder girdle, the thorax
    frame, or neither."""
    rotation = kinematics.rotations["thorax"]
    relative = np.einsum(
        "nji,nj->ni", rotation, kinematics.points["shoulder"] - kinematics.points["sternum"]
    )  # the shoulder centre in the thorax frame
    calm = ~frames if (~frames).sum() >= 10 else np.arange(frames.size) < 30
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames without a thorax
        rest = np.nanmedian(relative[calm], axis=0)
        moved = float(np.nanmedian(np.linalg.norm(relative[frames] - rest, axis=1)))
        thorax_rms = float(np.nanmedian(kinematics.cluster_rms["thorax"][frames]))
        start = np.nanmean(rotation[calm], axis=0)
        cos = (np.einsum("nij,ij->n", rotation[frames], start) - 1.0) / 2.0
        turned = float(np.degrees(np.nanmedian(np.arccos(np.clip(cos, -1.0, 1.0)))))
    if moved > MISFIT_MEDIAN_M:
        return (
            f"the shoulder centre moves {moved * 1e3:.0f} mm against the thorax (the shoulder "
            "girdle, which the chain has no joint for)"
        )
    if thorax_rms > 0.005 or turned > 20.0:
        return (
            f"the thorax frame (its cluster fits to {thorax_rms * 1e3:.0f} mm RMS, turned by "
            f"{turned:.0f} deg)"
        )
    return "neither the shoulder girdle nor the thorax frame (cause not found)"


def misfit_reason(fit: ModelFit, kinematics: SegmentKinematics | None = None) -> str | None:
    """Why the trial's fit is a misfit (module docstring), with its cause when
    ``kinematics`` are given, or None."""
    with np.errstate(invalid="ignore"):
        medians = [
            float(np.nanmedian(e)) if np.isfinite(e).any() else float("nan")
            for e in (fit.shoulder_error, fit.elbow_error, fit.wrist_error)
        ]
    if not all(m > MISFIT_MEDIAN_M for m in medians):
        return None
    sh, el, wr = (m * 1e3 for m in medians)
    frames = misfit_frames(fit)
    cause = "" if kinematics is None else f"; cause: {misfit_cause(kinematics, frames)}"
    return (
        f"marker fit misses the shoulder, elbow and wrist centres by a median {sh:.0f} / "
        f"{el:.0f} / {wr:.0f} mm (over {MISFIT_MEDIAN_M * 1e3:.0f} mm at all three){cause}: "
        f"{int(frames.sum())} frames missing all three by more flagged, the trial kept out of "
        "the means"
    )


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
        misfit: Why the trial is a misfit (:func:`misfit_reason`; its misfit frames flagged),
            or None.
    """

    time: Array
    q: Array
    flags: NDArray[np.bool_]
    fit: ModelFit
    kinematics: SegmentKinematics
    base: BaseFrame
    targets: FitTargets
    torso_measured: Array
    misfit: str | None = None

    def flag_reasons(self) -> list[str]:
        """Why frames are flagged (or repaired): cluster dropouts and outliers by name, and the
        frames the model fit did not converge on."""
        lines = self.kinematics.flag_reasons()
        stuck = ~self.fit.converged & self.kinematics.valid["humerus"]
        if stuck.any():
            lines.append(f"model fit: {int(stuck.sum())} frames did not converge")
        if self.misfit is not None:
            lines.append(self.misfit)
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
        DataFormatError: The model cannot be fitted (its reason, naming the trial's file).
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
    try:
        fit = fit_model(model, targets, weights=weights, torso=torso, flags=kin.flags)
    except FitError as exc:  # named with the trial's file
        raise DataFormatError(trial.source, f"cannot fit the model: {exc}") from None
    misfit = misfit_reason(fit, kin)
    return MeasuredMotion(
        time=kin.time,
        q=fit.q,
        flags=fit.flags if misfit is None else fit.flags | misfit_frames(fit),
        fit=fit,
        kinematics=kin,
        base=base,
        targets=targets,
        torso_measured=q_torso,
        misfit=misfit,
    )
