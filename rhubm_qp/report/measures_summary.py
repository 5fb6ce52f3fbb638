"""The summary's sections on the convention-free posture errors, the motion's smoothness and
training data (:mod:`rhubm_qp.evaluate.measures`): added to ``summary.md`` by
:mod:`rhubm_qp.report.summary`."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation

SIDE_NAMES = {"R": "right arm", "L": "left arm", None: "both arms"}


def training_note(evaluation: Evaluation) -> list[str]:
    """A plain statement of which methods are scored on people they learned from."""
    lines = []
    for spec in evaluation.methods:
        people = evaluation.trained_on(spec.label)
        if not people:
            continue
        trials = sum(
            1 for o in evaluation.outcomes if evaluation.included(o) and o.key.participant in people
        )
        lines.append(
            f"**Training data, not accuracy: `{spec.label}`.** It learned from "
            f"{', '.join(people)} (its prior file lists them), and {trials} of the included "
            "trials are of those people: its numbers here are training error and say nothing "
            "about people it has not seen. Use `rhubm-qp crossval` (leave-one-participant-out) "
            "for its accuracy; its cells below are marked *(training data)*."
        )
    return [*lines, ""] if lines else []


def training_mark(evaluation: Evaluation, label: str) -> str:
    """`` (training data)`` for a method scored on people it learned from, else ``""``."""
    return " *(training data)*" if evaluation.trained_on(label) else ""


def posture_table(evaluation: Evaluation) -> list[str]:
    """Per task and side: elbow-position RMS [mm] / swivel-angle RMS [deg] per method, the
    mean over the included trials."""
    labels = [spec.label for spec in evaluation.methods]
    sides: list[str | None] = [*evaluation.sides]
    if len(sides) > 1:
        sides.append(None)
    header = " | ".join(f"{lab}{training_mark(evaluation, lab)}" for lab in labels)
    lines = [
        "Elbow-position RMS error [mm] / swivel-angle RMS error [deg] (the rotation of the arm "
        "plane about the shoulder-wrist axis), mean over the included trials: measures that do "
        "not depend on the joint-angle convention and are defined at the shoulder's "
        "hanging-arm singularity.",
        "",
        f"| task | arm | {header} |",
        "|" + "---|" * (2 + len(labels)),
    ]
    for task in evaluation.tasks:
        for side in sides:
            chosen = evaluation.included_outcomes(task, side)
            if not chosen:
                continue
            cells = []
            for lab in labels:
                ms = [o.method(lab) for o in chosen]
                elbow = np.nanmean([m.elbow_rms_mm for m in ms])
                swivel = np.nanmean([m.swivel_rms_deg for m in ms])
                cells.append(f"{elbow:.0f} / {swivel:.1f}")
            lines.append(f"| {task} | {SIDE_NAMES[side]} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def motion_lines(evaluation: Evaluation, task: str) -> list[str]:
    """Per method over the included trials of a task: the largest per-frame joint change
    (joint, trial, frame), frames faster than the velocity limits, frames outside the limits."""
    from rhubm_qp.evaluate.measures import largest_change, over_speed

    chosen = evaluation.included_outcomes(task)
    parts = []
    for spec in evaluation.methods:
        best: tuple[float, str, int, str] = (-1.0, "", -1, "")
        fast = outside = frames = 0
        for o in chosen:
            m = o.method(spec.label)
            change, joint, frame = largest_change(m.q)
            if np.isfinite(change) and change > best[0]:
                best = (change, evaluation.joint_names[joint], frame, str(o.key))
            if m.speed_ratio is not None:
                fast += over_speed(m.speed_ratio)
            tracked = np.isfinite(m.position_error)
            frames += int(np.count_nonzero(tracked))
            if m.outside_limits is not None:
                outside += int(np.count_nonzero(m.outside_limits[tracked]))
        if best[0] < 0:
            continue
        parts.append(
            f"{spec.label}: {best[0]:.1f} deg ({best[1]}, {best[3]} frame {best[2]}); "
            f"{fast} frames faster than its velocity limits, {outside} of {frames} outside "
            "its joint limits"
        )
    if not parts:
        return []
    return [
        "Largest per-frame joint change (velocity limits: the method's own, else the human "
        "limits of `rhubm_qp.body.joint_speeds`; joint limits: the method's own, else the "
        "model's): " + "; ".join(parts) + ".",
        "",
    ]


def why_qp_human(evaluation: Evaluation, task: str, labels: dict[str, str]) -> list[str]:
    """Why ``qp_human`` does (not) beat ``wln_cwm``, told by its closed-form twin and the
    lookup where they were run."""
    table = evaluation.table(task)
    qp, cf = labels.get("qp_human"), labels.get("wln_cwm")
    if qp not in table or cf not in table:
        return []
    a = float(np.nanmean(table[qp].mean[3:]))
    b = float(np.nanmean(table[cf].mean[3:]))
    twin = labels.get("wln_human")
    look = labels.get("lookup")
    words = [
        f"- qp_human vs wln_cwm on the 7 arm joints: {a:.2f} vs {b:.2f} deg "
        f"({'lower' if a < b else 'not lower'}){training_mark(evaluation, qp)}."
    ]
    if twin in table:
        t = float(np.nanmean(table[twin].mean[3:]))
        why = (
            "what qp_human gains over wln_cwm comes from the learned prior, not from being a QP"
            if t < b
            else "the learned prior itself does not beat wln_cwm here, limits or not"
        )
        words.append(
            f"  Its closed-form twin wln_human (the same prior and costs, no inequality): "
            f"{t:.2f} deg, so the limits change it by {a - t:+.2f} deg: {why}."
        )
    if look in table:
        k = float(np.nanmean(table[look].mean[3:]))
        words.append(f"  The lookup (no IK) scores {k:.2f} deg.")
    return [*words, ""]


__all__ = ["motion_lines", "posture_table", "training_mark", "training_note", "why_qp_human"]
