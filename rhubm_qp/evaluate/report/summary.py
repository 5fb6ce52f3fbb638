"""The Markdown summary: RMS tables per task (like Tables 6.2/6.6/6.10/6.14 of Trivedi's
dissertation) for both arms together and for each arm, the published numbers beside ours where
the task matches, plain answers to the comparison questions, and what every mean is over
(trials, frames, the trials left out and why).

Every equation or table number names the dissertation (:data:`DISSERTATION`); every cell scored
on a participant a method learned from says *(training data)*, and the column of a learned
method scored only on others says *(held out)*
(:mod:`rhubm_qp.evaluate.report.measures_summary`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rhubm_qp.evaluate.report.published import PUBLISHED_RMS_DEG, TASK_MATCH

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation

#: Mean-RMS differences below this [deg] are reported as a tie (the QP equals its closed-form
#: twin to ~1e-9 where no inequality binds).
TIE_DEG = 0.005

SIDE_NAMES = {"R": "right arm", "L": "left arm"}

#: How the summary cites the dissertation at an equation or table number.
DISSERTATION = "Trivedi's dissertation"
#: Its full reference, given once in the summary's introduction.
DISSERTATION_REFERENCE = (
    "U. Trivedi, *Human Motion-Inspired Inverse Kinematics Algorithm for a Robotics-Based Human "
    "Upper Body Model*, PhD dissertation, University of South Florida"
)


def plural(n: int, noun: str) -> str:
    """``1 trial``, ``2 trials``, ``0 trials``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


#: Comparisons answered in the summary: (challenger, baseline).
QUESTIONS: tuple[tuple[str, str], ...] = (
    ("wln_cwm", "ln"),
    ("qp_cwm", "wln_cwm"),
    ("qp", "ln"),
    ("qp_wln", "wln"),
    ("wln", "ln"),
    ("qp_human", "wln_cwm"),
    ("qp_human", "lookup"),
    ("qp_human", "wln_human"),
    ("wln_human", "wln_cwm"),
)


def _trial_means(
    evaluation: Evaluation, task: str, label: str
) -> dict[tuple[str, int, str], float]:
    out = {}
    for o in evaluation.outcomes:
        if evaluation.included(o) and o.key.task == task:
            key = (o.key.participant, o.key.number, o.key.side)
            out[key] = float(np.nanmean(o.method(label).rms_deg))
    return out


def _labels_by_method(evaluation: Evaluation) -> dict[str, str]:
    """Base method name -> its label, for methods that appear once (``qp_cwm[A=2]`` counts
    as ``qp_cwm`` when it is the only ``qp_cwm``)."""
    seen: dict[str, list[str]] = {}
    for spec in evaluation.methods:
        seen.setdefault(spec.method, []).append(spec.label)
    return {m: labels[0] for m, labels in seen.items() if len(labels) == 1}


#: A method flagged on more than this fraction of its frames gets a warning in the summary.
FLAGGED_WARNING = 0.05


def answers(evaluation: Evaluation, task: str) -> list[str]:
    """Sentences answering "does A beat B on this task?" for the methods present."""
    table = evaluation.table(task)
    by_method = _labels_by_method(evaluation)
    lines = []
    for challenger_name, baseline_name in QUESTIONS:
        challenger = by_method.get(challenger_name, challenger_name)
        baseline = by_method.get(baseline_name, baseline_name)
        if challenger not in table or baseline not in table:
            continue
        mean_c, _, n, _ = table[challenger]
        mean_b = table[baseline].mean
        a, b = float(np.nanmean(mean_c)), float(np.nanmean(mean_b))
        # a joint or trial counts as lower only by more than TIE_DEG: a QP twin equal to its
        # closed form there would otherwise be "lower" or not by the last bits
        joints, joints_equal = lower_and_equal(np.asarray(mean_c) - np.asarray(mean_b))
        per_trial_c = _trial_means(evaluation, task, challenger)
        per_trial_b = _trial_means(evaluation, task, baseline)
        wins, trials_equal = lower_and_equal(
            np.array([per_trial_c[k] - per_trial_b[k] for k in per_trial_c if k in per_trial_b])
        )
        from rhubm_qp.evaluate.report.measures_summary import training_mark

        mark = training_mark(evaluation, challenger, task) or training_mark(
            evaluation, baseline, task
        )
        if abs(a - b) < TIE_DEG:
            lines.append(
                f"- Does {challenger} beat {baseline}? **tie**: mean RMS per joint {a:.3f} vs "
                f"{b:.3f} deg (equal within {TIE_DEG} deg: no limit or constraint made them "
                f"differ){mark}."
            )
            continue
        verdict = "**yes**" if a < b else "**no**"
        lines.append(
            f"- Does {challenger} beat {baseline}? {verdict}: mean RMS per joint {a:.2f} vs "
            f"{b:.2f} deg; lower on {joints}/10 joints{equal_note(joints_equal)} and on "
            f"{wins}/{plural(n, 'trial')}{equal_note(trials_equal)}{mark}."
        )
    return lines


def lower_and_equal(diff: Any) -> tuple[int, int]:
    """How many differences (challenger minus baseline, deg) are lower by more than
    :data:`TIE_DEG`, and how many are equal within it (NaN: neither)."""
    diff = np.asarray(diff, dtype=float)
    return int(np.sum(diff <= -TIE_DEG)), int(np.sum(np.abs(diff) < TIE_DEG))


def equal_note(count: int) -> str:
    """ " (k equal within 0.005 deg)" after a "lower on" count; "" when none are."""
    return f" ({count} equal within {TIE_DEG} deg)" if count else ""


def schedules_used(evaluation: Evaluation, task: str) -> str:
    """ "Schedules: ..." per method: the schedule (``shipped:<task>`` for one shipped with the
    package, a user's file by the path as given), and on how many trials the phases came from
    the motion (and fell back); "" when no method used a schedule."""
    parts = []
    for spec in evaluation.methods:
        used = [o.method(spec.label) for o in evaluation.outcomes if o.ok and o.key.task == task]
        files = sorted({m.schedule for m in used if m.schedule})
        if not files:
            continue
        found = [m.segmentation for m in used if m.segmentation is not None]
        note = ""
        if found:
            fell = sum(1 for s in found if s.fallback)
            note = f" (phases from the motion on {plural(len(found), 'trial')}, {fell} fell back)"
        parts.append(f"{spec.label}: {', '.join(files)}{note}")
    return "Schedules: " + "; ".join(parts) + "." if parts else ""


def _cell(mean: float, std: float, n: int) -> str:
    if not np.isfinite(mean):
        return "n/a"
    return f"{mean:.2f} ± {std:.2f}" if n > 1 else f"{mean:.2f}"


def task_table(evaluation: Evaluation, task: str, side: str | None = None) -> list[str]:
    """The RMS table of one task, one side (None: both), with the published numbers when
    both sides are pooled and the task has a counterpart. A learned method's column says
    *(held out)* in its header, or each of its cells *(training data)*."""
    from rhubm_qp.evaluate.report.measures_summary import cell_mark, header_mark

    table = evaluation.table(task, side)
    chosen = evaluation.included_outcomes(task, side)
    labels = list(table)
    marks = {lab: cell_mark(lab, chosen) for lab in labels}
    match = TASK_MATCH.get(task) if side is None else None
    published = PUBLISHED_RMS_DEG[match[0]] if match else {}
    header = ["joint"] + [
        f"{lab}{header_mark(lab, chosen)} (n={table[lab].trials})" for lab in labels
    ]
    header += [f"{m.upper()}, {match[1]} of {DISSERTATION}" for m in published] if match else []
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for j, joint in enumerate(evaluation.joint_names):
        cells = [joint] + [
            _cell(table[lab].mean[j], table[lab].std[j], table[lab].trials) + marks[lab]
            for lab in labels
        ]
        cells += [f"{published[m][j][0]:.2f} ± {published[m][j][1]:.2f}" for m in published]
        lines.append("| " + " | ".join(cells) + " |")
    sums = ["**sum of 10 joints**"] + [
        f"{np.nansum(table[lab].mean):.1f}{marks[lab]}" for lab in labels
    ]
    sums += [f"{sum(v[0] for v in published[m]):.1f}" for m in published]
    arm = ["**mean of 7 arm joints**"] + [
        f"{np.nanmean(table[lab].mean[3:]):.2f}" + marks[lab] for lab in labels
    ]
    arm += [f"{np.mean([v[0] for v in published[m][3:]]):.2f}" for m in published]
    lines += ["| " + " | ".join(sums) + " |", "| " + " | ".join(arm) + " |"]
    return lines


def _over(evaluation: Evaluation, task: str | None, side: str | None) -> str:
    table = evaluation.table(task, side)
    first = next(iter(table.values()), None)
    if first is None:
        return "no trial included"
    return f"{plural(first.trials, 'trial')}, {plural(first.frames, 'frame')}"


def _sides_label(side: str | None) -> str:
    return "both arms" if side is None else SIDE_NAMES.get(side, side)


def overview_table(evaluation: Evaluation) -> list[str]:
    """Mean RMS of the 7 arm joints per task and side, with what each mean is over; a learned
    method's header says *(held out)*, or each of its cells *(training data)*."""
    from rhubm_qp.evaluate.report.measures_summary import cell_mark, header_mark

    labels = [spec.label for spec in evaluation.methods]
    sides: list[str | None] = [*evaluation.sides]
    if len(sides) > 1:
        sides.append(None)
    every = evaluation.included_outcomes()
    heads = [f"{lab}{header_mark(lab, every)}" for lab in labels]
    lines = [
        "| task | arm | trials | frames | " + " | ".join(heads) + " |",
        "|" + "---|" * (4 + len(labels)),
    ]
    for task in evaluation.tasks:
        for side in sides:
            table = evaluation.table(task, side)
            first = next(iter(table.values()), None)
            if first is None:
                continue
            chosen = evaluation.included_outcomes(task, side)
            cells = [
                f"{np.nanmean(table[lab].mean[3:]):.2f}{cell_mark(lab, chosen)}"
                if lab in table
                else "n/a"
                for lab in labels
            ]
            lines.append(
                f"| {task} | {_sides_label(side)} | {first.trials} | {first.frames} | "
                + " | ".join(cells)
                + " |"
            )
    return lines


def _tracking(evaluation: Evaluation, task: str) -> list[str]:
    """Non-converged and flagged frames per method over the included trials of a task."""
    tracking = []
    warnings = []
    chosen = [o for o in evaluation.outcomes if evaluation.included(o) and o.key.task == task]
    for spec in evaluation.methods:
        # only the frames the method tracked (from the first reliable measured frame on)
        tracked = [
            (m.converged[np.isfinite(m.position_error)], m.flags[np.isfinite(m.position_error)])
            for o in chosen
            for m in [o.method(spec.label)]
        ]
        if not tracked:
            continue
        conv_all = np.concatenate([c for c, _ in tracked])
        flag_all = np.concatenate([f for _, f in tracked])
        share = np.count_nonzero(flag_all) / max(flag_all.size, 1)
        if not all(o.method(spec.label).tracks_hand for o in chosen):
            tracking.append(f"{spec.label}: no IK (direct prediction) on {conv_all.size} frames")
            errors = np.concatenate([o.method(spec.label).position_error for o in chosen])
            warnings.append(
                f"{spec.label} does not track the hand (no IK): its postures put the palm "
                f"{np.nanmedian(errors) * 1e3:.0f} mm (median) from the target."
            )
            continue
        tracking.append(
            f"{spec.label}: {np.count_nonzero(~conv_all)} of {conv_all.size} frames not "
            f"converged, {np.count_nonzero(flag_all)} flagged"
        )
        if share > FLAGGED_WARNING:
            warnings.append(
                f"**Warning:** {spec.label} was flagged on {share:.0%} of its frames "
                "(not converged or a fallback step): its RMS describes a trajectory that "
                "does not follow the hand."
            )
    lines = (
        [
            "Tracking (not converged: the hand missed the target by more than the tolerance "
            "after the method's iterations; flagged: not converged, or a fallback or failed "
            "step): " + "; ".join(tracking) + ".",
            "",
        ]
        if tracking
        else []
    )
    return lines + ([*warnings, ""] if warnings else [])


def _task_section(evaluation: Evaluation, task: str) -> list[str]:
    lines = [f"## {task}", ""]
    if not any(evaluation.included(o) and o.key.task == task for o in evaluation.outcomes):
        return [
            *lines,
            "No trial of this task counts in the means; see *Trials left out of the means* and "
            "*Failed trials* below.",
            "",
        ]
    sides = evaluation.sides
    lines += [
        f"### {_sides_label(None if len(sides) > 1 else sides[0])}: "
        f"{_over(evaluation, task, None)}",
        "",
    ]
    lines += [*answers(evaluation, task), ""]
    from rhubm_qp.evaluate.report.measures_summary import motion_lines, why_qp_human

    lines += why_qp_human(evaluation, task, _labels_by_method(evaluation))
    lines += [*task_table(evaluation, task), ""]
    match = TASK_MATCH.get(task)
    if match:
        lines += [
            f"The numbers of {DISSERTATION} ({match[1]}, its task '{match[0]}') come from "
            "other people, other data and OpenSim-derived angles; they are shown for scale, not "
            "as a target.",
            "",
        ]
    lines += _tracking(evaluation, task)
    lines += motion_lines(evaluation, task)
    used = schedules_used(evaluation, task)
    if used:
        lines += [used, ""]
    if len(sides) > 1:
        for side in sides:
            lines += [f"### {_sides_label(side)}: {_over(evaluation, task, side)}", ""]
            if evaluation.table(task, side):
                lines += [*task_table(evaluation, task, side), ""]
    return lines


def _intro(evaluation: Evaluation, timing: Mapping[str, float] | None = None) -> list[str]:
    ok = [o for o in evaluation.outcomes if o.ok]
    participants = sorted({o.key.participant for o in ok})
    per_side = ", ".join(
        plural(sum(o.key.side == s for o in ok), f"{_sides_label(s)} trial")
        for s in evaluation.sides
    )
    included = [o for o in ok if evaluation.included(o)]
    frames = sum(o.scored_frames for o in included)
    tol = f"{evaluation.tol_mm:g} mm / {evaluation.tol_deg:g} deg"
    return [
        f"{plural(len(ok), 'trial')} of {plural(len(participants), 'participant')} evaluated "
        f"({per_side}; {len(evaluation.failed)} failed), methods: "
        + ", ".join(s.label for s in evaluation.methods)
        + ".",
        "",
        *wall_time_lines(evaluation, timing),
        f"**What the means are over.** {plural(len(included), 'trial')} "
        f"({plural(frames, 'scored frame')}) {'counts' if len(included) == 1 else 'count'} in "
        "the means: those with at least "
        f"{evaluation.min_reliable:.0%} of their measured frames reliable. "
        f"{plural(len(evaluation.excluded), 'trial')} "
        f"{'has fewer and is' if len(evaluation.excluded) == 1 else 'have fewer and are'} left "
        "out of every mean (listed below with the reason; in `rms.csv` with `included = 0`). "
        "Each table states its trials and frames.",
        "",
        f"Equation and table numbers refer to {DISSERTATION_REFERENCE}.",
        "",
        f"RMS error per joint (eq. 6.21 of {DISSERTATION}) between each method's angles and the "
        "measured angles, in degrees: mean ± st.d. over trials. Every method starts at the "
        "first reliable measured frame and tracks the hand trajectory given by the forward "
        f"kinematics of the measured angles, to a tolerance of {tol} (a frame converges when "
        f"the palm is within {evaluation.tol_mm:g} mm of its target position and the hand "
        f"within {evaluation.tol_deg:g} deg of its target orientation). Measured frames "
        "*flagged* by the marker pipeline (a marker cluster missing or an outlier, listed under "
        "*Marker fit*) are left out of the RMS; frames a method did not converge on stay in it. "
        "A left arm is measured mirrored into the right-arm model, so its angles have the same "
        "anatomical sense (its Rajagopal `.mot` files are un-mirrored onto that model's left "
        "arm).",
        "",
        *limits_lines(evaluation),
    ]


def wall_time_lines(evaluation: Evaluation, timing: Mapping[str, float] | None) -> list[str]:
    """The wall time: the command's own from its start to this summary (when known), with the
    tracking and the report writing apart."""
    parts = []
    tracking = evaluation.seconds if timing is None else timing.get("tracking", math.nan)
    if np.isfinite(tracking):
        parts.append(f"tracking {tracking:.1f} s")
    report = math.nan if timing is None else timing.get("report", math.nan)
    if np.isfinite(report):
        parts.append(f"writing the report {report:.1f} s")
    wall = math.nan if timing is None else timing.get("wall", math.nan)
    if np.isfinite(wall):
        rest = "; the rest is starting, reading the markers and checking the input" if parts else ""
        return [
            f"**Wall time:** {wall:.1f} s from the command's start to this summary "
            f"({', '.join(parts)}{rest}).",
            "",
        ]
    return [f"**Wall time:** {', '.join(parts)}.", ""] if parts else []


#: What each limit set is, in the summary's words.
LIMIT_WORDS = {
    "Table 3.8": f"Table 3.8 of {DISSERTATION} (the average ranges of motion of its 8 subjects)",
    "anatomical": (
        f"anatomical (`rhubm_qp.body.anatomical_ranges`: Table 3.8 of {DISSERTATION} reviewed "
        "against the clinical literature, with a limit on the humerus' axial rotation)"
    ),
    "subject": (
        f"subject (Table 3.8 of {DISSERTATION} widened to each person's extremes in their "
        "other trials, +5 deg)"
    ),
}


def limits_lines(evaluation: Evaluation) -> list[str]:
    """*Joint limits*: which limits each method held (the counts of "outside its joint limits"
    and of the `_rhubm.mot` headers are against those), and what the `.osim` carries."""
    held: dict[str, list[str]] = {}
    for spec in evaluation.methods:
        names = {o.method(spec.label).limits for o in evaluation.outcomes if o.ok}
        for name in sorted(n for n in names if n):
            held.setdefault(name, []).append(spec.label)
    if not held:
        return []
    parts = [f"{', '.join(labels)}: {LIMIT_WORDS.get(name, name)}" for name, labels in held.items()]
    return [
        "**Joint limits.** Each method holds its own: " + "; ".join(parts) + ". *Outside its "
        "joint limits* below, `frames_outside_limits` in `measures.csv` and the `_rhubm.mot` "
        "headers count against these. The `model_<participant>.osim` files carry the widest of "
        "them per joint, so that no method's motion is shown outside a range that is not its "
        "own; this keeps the wrist flexion maximum of Table 3.8 of Trivedi's dissertation, "
        "154.8 deg, as printed (its own range-of-motion column implies 124.8, so it is likely a "
        "typo): it is the limit the dissertation's methods ran with.",
        "",
    ]


def _fit_section(evaluation: Evaluation) -> list[str]:
    lines = ["## Marker fit of the measured angles", ""]
    lines += [
        "How far the measured angles can be trusted: the median over the trial's frames of "
        "the distance between each joint centre the markers give and where the model, posed "
        "at the measured angles, puts it (elbow, wrist, shoulder [mm]), and of the angle "
        "between the hand frame the markers give and the model's (*hand angle median* [deg]; "
        "0.0: the model reproduces the hand's measured orientation to the rounding). "
        "*Flagged frames*: measured frames the marker pipeline marks "
        "unreliable (a cluster missing or an outlier), left out of every RMS.",
        "",
    ]
    lines += [
        "| participant | arm | task | trial | elbow median [mm] | wrist median [mm] | "
        "shoulder median [mm] | hand angle median [deg] | flagged frames | included |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for o in evaluation.outcomes:
        if o.ok and o.fit is not None:
            f = o.fit
            lines.append(
                f"| {o.key.participant} | {o.key.side} | {o.key.task} | {o.key.number} | "
                f"{f.elbow_median_mm:.1f} | {f.wrist_median_mm:.1f} | "
                f"{f.shoulder_median_mm:.1f} | {f.hand_angle_median_deg:.1f} | "
                f"{f.flagged_frames}/{f.frames} | {'yes' if evaluation.included(o) else 'no'} |"
            )
    lines.append("")
    noted = [o for o in evaluation.outcomes if o.ok and o.flag_reasons]
    if noted:
        lines += [
            "Measured frames flagged or repaired by the marker pipeline (cluster dropouts and "
            "outliers by name):",
            "",
        ]
        for o in noted:
            flagged = int(o.measured_flags.sum())
            lines.append(
                f"- {o.key}: {flagged} of {o.measured_flags.size} frames flagged; "
                + "; ".join(o.flag_reasons)
            )
        lines.append("")
    return lines


def notes_section(evaluation: Evaluation) -> list[str]:
    """ "What the pipeline estimated or replaced", per trial (:attr:`TrialOutcome.notes`):
    anthropometrics estimated, gaps bridged, rows repaired, start postures moved into the
    limits, warnings. Empty when no trial has a note."""
    noted = [o for o in evaluation.outcomes if o.notes]
    if not noted:
        return []
    lines = [
        "## What the pipeline estimated or replaced",
        "",
        "Read these numbers knowing that, per trial:",
        "",
    ]
    for o in noted:
        lines.append(f"- {o.key}:")
        lines += [f"  - {note}" for note in o.notes]
    lines.append("")
    return lines


def write_summary(
    evaluation: Evaluation,
    path: Path,
    figures: list[Path],
    title: str = "rhubm-qp evaluation",
    timing: Mapping[str, float] | None = None,
) -> Path:
    """Write ``summary.md``; returns its path. ``timing``: ``tracking``, ``report`` and
    ``wall`` (from the command's start) [s], as known (:func:`wall_time_lines`)."""
    from rhubm_qp.evaluate.report.measures_summary import (
        personal_answer,
        posture_table,
        training_note,
    )

    lines = [f"# {title}", "", *_intro(evaluation, timing), *training_note(evaluation)]
    if any(evaluation.included(o) for o in evaluation.outcomes):
        lines += ["## Mean RMS of the 7 arm joints [deg]", "", *overview_table(evaluation), ""]
        lines += ["## Elbow position and swivel angle", "", *posture_table(evaluation)]
        lines += personal_answer(evaluation)
    for task in evaluation.tasks:
        lines += _task_section(evaluation, task)
    if evaluation.excluded:
        lines += ["## Trials left out of the means", ""]
        for o in evaluation.excluded:
            lines.append(f"- {o.key}: {evaluation.exclusion_reason(o)}")
        lines.append("")
    lines += _fit_section(evaluation)
    lines += notes_section(evaluation)
    if evaluation.failed:
        lines += ["## Failed trials", ""]
        for o in evaluation.failed:
            first = (o.error or "").splitlines()[0] if o.error else ""
            lines.append(f"- {o.key}: {first}")
        lines.append("")
    if figures:
        lines += ["## Figures", ""]
        for fig in figures:
            rel = fig.relative_to(path.parent) if fig.is_relative_to(path.parent) else fig
            lines.append(f"![{fig.stem}]({rel.as_posix()})")
        lines.append("")
    path.write_text("\n".join(lines))
    return path
