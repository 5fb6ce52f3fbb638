"""The summary's sections on the convention-free posture errors, the motion's smoothness and
training data (:mod:`rhubm_qp.evaluate.measures`): added to ``summary.md`` by
:mod:`rhubm_qp.evaluate.report.summary`."""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation

SIDE_NAMES = {"R": "right arm", "L": "left arm", None: "both arms"}


#: The one wording of the training-data rule: a table cell, figure entry or CSV row scored on a
#: participant the method learned from says :data:`TRAINING_DATA`; a learned method scored only
#: on people it never saw says :data:`HELD_OUT`; a method that learns nothing says neither.
TRAINING_DATA = "training data"
HELD_OUT = "held out"


def training_status(label: str, outcomes: Iterable[Any]) -> str:
    """:data:`TRAINING_DATA` if any of ``outcomes`` (trials) is of a participant the method
    ``label`` learned from, :data:`HELD_OUT` if the method learned from others only, ``""``
    for a method that learns nothing (or no trial that ran)."""
    learned = False
    for o in outcomes:
        if not o.ok:
            continue
        m = o.method(label)
        learned = learned or bool(m.training_participants) or bool(m.personal_trials)
        if m.learned_from(o.key):
            return TRAINING_DATA
    return HELD_OUT if learned else ""


def status_mark(status: str, markdown: bool = True) -> str:
    """The mark of a :func:`training_status`: `` *(training data)*`` (`` (training data)``
    outside Markdown), `` (held out)``, or ``""``."""
    if status == TRAINING_DATA:
        return f" *({TRAINING_DATA})*" if markdown else f" ({TRAINING_DATA})"
    return f" ({HELD_OUT})" if status == HELD_OUT else ""


def cell_mark(label: str, outcomes: Iterable[Any]) -> str:
    """The mark of a table cell over ``outcomes``: only :data:`TRAINING_DATA` (a held-out cell
    is told by its column's header, :func:`header_mark`)."""
    status = training_status(label, outcomes)
    return status_mark(status) if status == TRAINING_DATA else ""


def header_mark(label: str, outcomes: Iterable[Any]) -> str:
    """The mark of a method's column over ``outcomes``: `` (held out)`` when none of them is
    of a participant the method learned from, else ``""`` (its cells say *training data*)."""
    status = training_status(label, outcomes)
    return status_mark(status) if status == HELD_OUT else ""


def training_note(evaluation: Evaluation) -> list[str]:
    """Per method that learned from data (a posture prior): whom it learned from, and whether
    this report's numbers are training error (*training data*) or scored on people it never
    saw (*held out*)."""
    lines = []
    for spec in evaluation.methods:
        learned = _learned_from(evaluation, spec.label)
        if not learned:
            continue
        people = evaluation.trained_on(spec.label)
        who = f"{', '.join(learned)} ({_count(len(learned), 'participant')})"
        if spec.label.endswith("+personal"):
            who += (
                ", then adapted per scored trial to the same person and arm on their other tasks "
                "only"
            )
        if not people:
            lines.append(
                f"**`{spec.label}` is {HELD_OUT}.** Its prior was trained on {who}; none of "
                "this report's participants is among them, so its numbers are scored on "
                "people it never saw. Its columns are marked *(held out)*."
            )
            continue
        trials = sum(
            1 for o in evaluation.outcomes if evaluation.included(o) and o.key.participant in people
        )
        lines.append(
            f"**Training data, not accuracy: `{spec.label}`.** Its prior was trained on {who} "
            f"(the prior file lists them), and {_count(trials, 'included trial')} of this "
            f"report are of {', '.join(people)}: those numbers are training error and say "
            "nothing about people it has not seen. Use `rhubm-qp crossval` "
            "(leave-one-participant-out) for its accuracy. Every table cell, figure entry and "
            "CSV row (`training_data = 1`) scored on those people is marked "
            f"*({TRAINING_DATA})*."
        )
    return [*lines, ""] if lines else []


def _learned_from(evaluation: Evaluation, label: str) -> tuple[str, ...]:
    """Everyone the method ``label`` learned from (its prior's participants), () for none."""
    for o in evaluation.outcomes:
        if o.ok:
            return tuple(o.method(label).training_participants)
    return ()


def _count(n: int, noun: str) -> str:
    """``1 participant``, ``2 participants``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def training_mark(evaluation: Evaluation, label: str, task: str | None = None) -> str:
    """`` *(training data)*`` for a method scored on people it learned from (over the included
    trials of ``task``; None: all), else ``""``."""
    return cell_mark(label, evaluation.included_outcomes(task))


def posture_table(evaluation: Evaluation) -> list[str]:
    """Per task and side: the convention-free posture errors per method (elbow-position RMS
    [mm] / swivel-angle RMS [deg], then wrist RMS [mm] and the humerus / forearm / hand
    orientation errors relative to the thorax [deg]), the mean over the included trials."""
    labels = [spec.label for spec in evaluation.methods]
    sides: list[str | None] = [*evaluation.sides]
    if len(sides) > 1:
        sides.append(None)
    every = evaluation.included_outcomes()
    header = " | ".join(f"{lab}{header_mark(lab, every)}" for lab in labels)
    lines = [
        "Elbow-position RMS error [mm] / swivel-angle RMS error [deg] (the rotation of the arm "
        "plane about the shoulder-wrist axis), mean over the included trials: measures that do "
        "not depend on the joint-angle convention and are defined at the shoulder's "
        "hanging-arm singularity.",
        "",
        f"| task | arm | {header} |",
        "|" + "---|" * (2 + len(labels)),
    ]
    second = [
        "Wrist-position RMS error [mm]; geodesic orientation errors of the humerus / forearm / "
        "hand relative to the thorax, RMS [deg] (the angle of `R_meas^T R_pred`, no angle "
        "sequence), mean over the included trials.",
        "",
        f"| task | arm | {header} |",
        "|" + "---|" * (2 + len(labels)),
    ]

    def mean(ms: list[Any], name: str) -> float:
        values = np.array([getattr(m, name) for m in ms], dtype=float)
        return float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")

    for task in evaluation.tasks:
        for side in sides:
            chosen = evaluation.included_outcomes(task, side)
            if not chosen:
                continue
            cells, more = [], []
            for lab in labels:
                ms = [o.method(lab) for o in chosen]
                mark = cell_mark(lab, chosen)
                elbow, swivel = mean(ms, "elbow_rms_mm"), mean(ms, "swivel_rms_deg")
                cells.append(f"{elbow:.0f} / {swivel:.1f}{mark}")
                angles = " / ".join(
                    f"{mean(ms, f'{seg}_orientation_deg'):.1f}"
                    for seg in ("humerus", "forearm", "hand")
                )
                more.append(f"{mean(ms, 'wrist_rms_mm'):.0f}; {angles}{mark}")
            row = f"| {task} | {SIDE_NAMES[side]} | "
            lines.append(row + " | ".join(cells) + " |")
            second.append(row + " | ".join(more) + " |")
    return [*lines, "", *second, ""]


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
        f"({'lower' if a < b else 'not lower'}){training_mark(evaluation, qp, task)}."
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


def personal_answer(evaluation: Evaluation) -> list[str]:
    """With ``--personalise``: per task (and arm), for each method and its ``+personal`` twin,
    does personalising help, by how much (7-arm-joint mean RMS over the included trials, and
    the swivel error), on how many trials; then what each personal prior was adapted on."""
    from rhubm_qp.evaluate.personal import PERSONAL_SUFFIX

    labels = [spec.label for spec in evaluation.methods]
    pairs = [(lab, lab + PERSONAL_SUFFIX) for lab in labels if lab + PERSONAL_SUFFIX in labels]
    if not pairs:
        return []
    lines = [
        "## Personalised: the same person's other tasks",
        "",
        "Each `<method>+personal` ran with the method's prior adapted, per scored trial, to the "
        "same person and arm on their trials of the *other* tasks only (a residual ridge on the "
        "shared prior, `rhubm_qp.prior.personal`): nothing of the scored task was seen. 7-arm-"
        "joint mean RMS [deg] and swivel RMS [deg], mean over the included trials.",
        "",
    ]
    sides: list[str | None] = [*evaluation.sides]
    if len(sides) > 1:
        sides.insert(0, None)
    for task in evaluation.tasks:
        for side in sides:
            chosen = evaluation.included_outcomes(task, side)
            if not chosen:
                continue
            for base, twin in pairs:
                a = np.array([o.method(base).arm_rms_deg for o in chosen])
                b = np.array([o.method(twin).arm_rms_deg for o in chosen])
                sa = np.nanmean([o.method(base).swivel_rms_deg for o in chosen])
                sb = np.nanmean([o.method(twin).swivel_rms_deg for o in chosen])
                diff = float(np.nanmean(b) - np.nanmean(a))
                verdict = "tie" if abs(diff) < 0.005 else ("yes" if diff < 0 else "no")
                lower = int(np.sum(b < a))
                mark = cell_mark(twin, chosen)
                lines.append(
                    f"- Does personalising help `{base}` on {task} ({SIDE_NAMES[side]})? "
                    f"**{verdict}**: {np.nanmean(a):.2f} -> {np.nanmean(b):.2f} deg "
                    f"({diff:+.2f}), lower on {lower}/{len(chosen)} trials; swivel {sa:.1f} -> "
                    f"{sb:.1f} deg{mark}."
                )
    if evaluation.personal_notes:
        lines += ["", "The personal priors (person, arm, scored task: what was chosen, on what):"]
        lines += ["", *[f"- {n}" for n in evaluation.personal_notes]]
    return [*lines, ""]


__all__ = [
    "HELD_OUT",
    "TRAINING_DATA",
    "cell_mark",
    "header_mark",
    "motion_lines",
    "personal_answer",
    "posture_table",
    "status_mark",
    "training_mark",
    "training_note",
    "training_status",
    "why_qp_human",
]
