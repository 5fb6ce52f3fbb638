"""One trial: track it with each method and score it against the measured angles."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.protocols import protocol_key, protocol_setup
from rhubm_qp.evaluate.results import (
    FitSummary,
    MethodOutcome,
    TrialKey,
    TrialOutcome,
    rms_per_joint,
)
from rhubm_qp.evaluate.schedules import (
    method_options,
    schedule_for,
    schedule_label,
    trial_schedule,
)
from rhubm_qp.evaluate.specs import MethodSpec
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.ik.phases import load_schedule

Array = NDArray[np.float64]


def evaluate_trial(
    trial: Any,
    methods: Sequence[MethodSpec],
    *,
    tol_mm: float = 1.0,
    tol_deg: float = 1.0,
    schedule: Any = "auto",
    model: Any = None,
    schedules: str | Path | None = None,
) -> TrialOutcome:
    """Track one loaded trial with each method and score it against the measured angles.

    Args:
        trial: A loaded trial (``.participant``, ``.task``, ``.number``, ``.model``, ``.q``,
            ``.hand``, ``.time``, ``.flags``, ``.fit``), e.g. from ``rhubm_qp.datasets``.
        methods: What to run; a spec with a cold protocol (:mod:`rhubm_qp.evaluate.protocols`)
            is tracked with the model from the height, from the prior's start posture (and
            under ``position-only`` with the estimated hand orientation), and scored the same.
        tol_mm, tol_deg: Tracking tolerances.
        schedule: A phase schedule, None, or ``"auto"`` (the shipped schedule of the trial's
            task when there is one).
        model: The model to track with (default ``trial.model``), e.g. with other limits.
        schedules: A folder of ``<task>.toml`` schedules that replaces ``schedule`` for the
            trial's task when it has a file for it; a method's own ``schedules`` option
            overrides it (:mod:`rhubm_qp.evaluate.schedules`). A schedule with a segmentation
            rule gets the trial's phases from its motion.
    """
    from rhubm_qp.evaluate.measures import KinematicsMemo
    from rhubm_qp.ik import get_method, track
    from rhubm_qp.ik.cold_start import position_only_method, prior_start

    key = TrialKey(trial.participant, trial.task, int(trial.number), getattr(trial, "side", "R"))
    auto = isinstance(schedule, str) and schedule == "auto"
    if auto:
        schedule = _schedule_for(trial.task)
    defaults: dict[str | None, list[str]] = {}  # the methods tracked without a schedule
    q_meas = np.asarray(trial.q, float)
    valid = ~np.asarray(trial.flags, bool)
    kinematics = KinematicsMemo(trial.model)  # the measures' kinematics, shared by the methods
    if not valid.any():
        reasons = tuple((getattr(trial, "metadata", None) or {}).get("flag_reasons", ()) or ())
        why = f": {'; '.join(str(r) for r in reasons[-2:])}" if reasons else ""
        source = getattr(trial, "path", None)
        named = f" ({Path(source).name})" if source else ""
        raise RhubmError(
            f"{key}{named}: no reliable measured frame (all {valid.size} flagged by the marker "
            f"pipeline{why}), nothing to start from or score against"
        )
    start = int(np.argmax(valid))
    outcomes = []
    protocol_notes: dict[str, list[str]] = {}  # what a cold protocol changed: its methods
    setups: dict[tuple[str, str], Any] = {}
    n = q_meas.shape[0]
    # per schedules folder (None: the ``schedule`` argument): the schedule, and it on this trial
    placed: dict[str | None, tuple[Any, Any, Any]] = {}
    for spec in methods:
        options, own = method_options(spec)
        folder = own if own is not None else None if schedules is None else str(schedules)
        if folder not in placed:
            chosen = schedule_for(trial.task, folder) if folder is not None else schedule
            if isinstance(chosen, str | Path):
                chosen = load_schedule(chosen)
            placed[folder] = (
                chosen,
                *trial_schedule(chosen, trial.hand[start:], trial.time[start:]),
            )
        chosen, tracked, segmentation = placed[folder]
        if chosen is None and (auto or folder is not None):  # a task of its own (issue 24)
            defaults.setdefault(folder, []).append(spec.label)
        t0 = time.perf_counter()
        # The method is built from its spec here, so its options never meet track's own
        # arguments (a recipe option may be called "hand" or "schedule").
        method = get_method(spec.method, **options)
        tracked_model = trial.model if model is None else model
        hand = trial.hand[start:]
        q_start = q_meas[start]
        cold = protocol_key(spec)  # one setup per protocol and prior, whatever the methods
        if cold not in setups:
            setups[cold] = protocol_setup(
                spec, trial, hand, trial.time[start:], tracked_model.ranges
            )
        setup = setups[cold]
        if setup is not None:  # a cold protocol: nothing of the arm measured
            if setup.position_only:
                method = position_only_method(method)
            tracked_model, hand = setup.model, setup.targets
            q_start = prior_start(
                tracked_model,
                hand,
                method,
                setup.prior,
                tol_mm=tol_mm,
                tol_deg=tol_deg,
                task=trial.task,
            )
            protocol_notes.setdefault(setup.note, []).append(spec.label)
        result = track(
            tracked_model,
            hand,
            q_start,
            method=method,
            schedule=tracked,
            tol_mm=tol_mm,
            tol_deg=tol_deg,
            time=np.asarray(trial.time, float)[start:],
            task=trial.task,
        )
        seconds = time.perf_counter() - t0
        q_sim = np.full_like(q_meas, np.nan)
        q_sim[start:] = result.q
        rms = np.rad2deg(rms_per_joint(q_sim[start:], q_meas[start:], valid[start:]))
        extra = _measures(trial, method, result, q_sim, q_meas, valid, start, n, model, kinematics)
        if setup is not None and setup.training_participants:
            seen = (*extra["training_participants"], *setup.training_participants)
            extra["training_participants"] = tuple(dict.fromkeys(seen))
        outcomes.append(
            MethodOutcome(
                label=spec.label,
                rms_deg=rms,
                q=q_sim,
                converged=_pad(result.converged, n, start, False, bool),
                flags=_pad(result.flags, n, start, True, bool),
                position_error=_pad(result.position_error, n, start, np.nan),
                angle_error=_pad(result.angle_error, n, start, np.nan),
                iterations=_pad(result.iterations, n, start, 0, int),
                weights=_pad(result.weights, n, start, np.nan),
                seconds=seconds,
                start_violations=tuple(getattr(result, "start_violations", ()) or ()),
                schedule=schedule_label(chosen),
                segmentation=_shift(segmentation, start),
                **extra,
            )
        )
    fit = trial.fit
    fit_summary = FitSummary(
        elbow_median_mm=_median(fit.elbow_error) * 1e3,
        wrist_median_mm=_median(fit.wrist_error) * 1e3,
        hand_angle_median_deg=float(np.rad2deg(_median(fit.hand_angle_error))),
        flagged_frames=int(np.count_nonzero(trial.flags)),
        frames=int(q_meas.shape[0]),
        shoulder_median_mm=_median(getattr(fit, "shoulder_error", np.nan)) * 1e3,
    )
    metadata = getattr(trial, "metadata", {})
    reasons = metadata.get("flag_reasons", ())
    notes = [str(n) for n in metadata.get("notes", ())]
    notes += [f"{', '.join(labels)}: {note}" for note, labels in protocol_notes.items()]
    for folder, labels in defaults.items():
        where = "none shipped" + ("" if folder is None else f", none in {folder}")
        notes.append(
            f"task {trial.task!r} has no phase schedule ({where}): {', '.join(labels)} tracked "
            "with the defaults (one phase, the method's own criterion; --schedules DIR with a "
            f"{trial.task}.toml gives it one)"
        )
    for m in outcomes:  # the start posture: reported, and moved for methods with hard limits
        if m.start_violations:
            notes.append(
                f"{m.label}: start posture (frame {start}) outside the joint limits: "
                + "; ".join(m.start_violations)
            )
    return TrialOutcome(
        key=key,
        time=np.asarray(trial.time, float),
        q_measured=q_meas,
        measured_flags=~valid,
        fit=fit_summary,
        methods=tuple(outcomes),
        model=trial.model if model is None else model,
        scored_frames=int(np.count_nonzero(valid[start:])),
        flag_reasons=tuple(reasons),
        notes=tuple(dict.fromkeys(notes)),
    )


def _measures(
    trial: Any,
    method: Any,
    result: Any,
    q_sim: Array,
    q_meas: Array,
    valid: NDArray[np.bool_],
    start: int,
    n: int,
    model: Any = None,
    kinematics: Any = None,
) -> dict[str, Any]:
    """The :class:`MethodOutcome` fields of :mod:`rhubm_qp.evaluate.measures` (``model``: the
    one tracked with, None: the trial's; ``kinematics``: the trial model's
    :class:`~rhubm_qp.evaluate.measures.KinematicsMemo`, shared by the trial's methods)."""
    from rhubm_qp.body.joint_speeds import human_speed_limits
    from rhubm_qp.evaluate.measures import (
        KinematicsMemo,
        joint_changes,
        median_and_max,
        posture_errors,
        rajagopal_clamp_errors,
        segment_errors,
    )

    kinematics = KinematicsMemo(trial.model) if kinematics is None else kinematics
    elbow_mm, swivel_deg = posture_errors(kinematics, q_sim, q_meas, valid)
    segments = segment_errors(kinematics, q_sim, q_meas, valid)
    own = getattr(method, "velocity_limits", None)
    limits = human_speed_limits() if own is None else np.asarray(own, dtype=float)
    change, ratio = joint_changes(q_sim, np.asarray(trial.time, float), limits)
    hand_deg, forearm_deg = rajagopal_clamp_errors(kinematics, q_sim)
    ranges = getattr(method, "joint_ranges", None)
    if ranges is None:
        ranges = (trial.model if model is None else model).ranges
    return {
        "elbow_rms_mm": elbow_mm,
        "swivel_rms_deg": swivel_deg,
        **segments,
        "joint_change_deg": change,
        "speed_ratio": ratio,
        "velocity_limits_deg_s": tuple(np.round(np.rad2deg(limits), 6).tolist()),
        "outside_limits": _pad(result.outside_limits, n, start, False, bool),
        "training_participants": tuple(getattr(method, "training_participants", ()) or ()),
        "personal_trials": tuple(tuple(t) for t in (getattr(method, "personal_trials", ()) or ())),
        "tracks_hand": bool(getattr(method, "tracks_hand", True)),
        "limits": LIMIT_NAMES.get(ranges.source, ranges.source),
        "limit_ranges": ranges,
        "rajagopal_hand_deg": median_and_max(hand_deg),
        "rajagopal_forearm_deg": median_and_max(forearm_deg),
    }


#: The names of joint-limit sets in the reports (:attr:`JointRanges.source
#: <rhubm_qp.body.joint_ranges.JointRanges.source>`): Table 3.8 of Trivedi's dissertation, the
#: anatomical ranges of :mod:`rhubm_qp.body.anatomical_ranges`, and Table 3.8 widened to the
#: person's own extremes in their other trials (``--limits subject``).
LIMIT_NAMES = {"table-3.8": "Table 3.8", "anatomical": "anatomical", "table+subject": "subject"}


def _shift(segmentation: Any, start: int) -> Any:
    """A segmentation of the tracked frames ``start..`` in the trial's own frame numbers."""
    if segmentation is None or start == 0:
        return segmentation
    from dataclasses import replace

    return replace(
        segmentation,
        starts=(0, *(s + start for s in segmentation.starts[1:])),
        n_frames=segmentation.n_frames + start,
        onset=segmentation.onset + start,
        offset=segmentation.offset + start,
    )


def _median(values: Any) -> float:
    arr = np.atleast_1d(np.asarray(values, float))
    return float(np.median(arr[np.isfinite(arr)])) if np.isfinite(arr).any() else math.nan


def _pad(values: Any, n: int, start: int, fill: Any, dtype: Any = float) -> Any:
    """Values of frames ``start..n-1`` placed in an (n, ...) array filled with ``fill``."""
    out = np.full((n, *np.shape(values)[1:]), fill, dtype=dtype)
    out[start:] = values
    return out


def _schedule_for(task: str) -> Any:
    from rhubm_qp.ik.phases import available_schedules, load_schedule

    return load_schedule(task) if task in available_schedules() else None


def subject_ranges(model: Any, others: Sequence[Array], margin_rad: float) -> Any:
    """Table limits widened to what the person did in their other trials (leave-one-out).

    ``lower = min(table lower, observed min - margin)``, likewise the upper limit: the trials
    are activities, not range-of-motion trials, so they can only widen the table, never
    narrow it. Without other trials the table is returned unchanged.
    """
    from rhubm_qp.body.joint_ranges import JointRanges

    frames = [o for o in others if o.shape[0]]
    if not frames:
        return model.ranges
    seen = JointRanges.from_trials(frames, margin_rad)
    return JointRanges(
        np.minimum(model.lower, seen.lower), np.maximum(model.upper, seen.upper), "table+subject"
    )


#: Margin added outside a person's observed extremes for ``limits="subject"`` [deg].
SUBJECT_LIMIT_MARGIN_DEG = 5.0
