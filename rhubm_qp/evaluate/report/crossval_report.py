"""Writing a cross-validation (``rhubm-qp crossval``) to a folder.

Files: ``rms.csv`` (the columns of ``evaluate``'s ``rms.csv`` plus ``fold``), ``measures.csv``
(``evaluate``'s per-trial measures plus ``fold``: elbow- and wrist-position and swivel-angle RMS,
the segments' orientation errors relative to the thorax, the
largest per-frame joint change, frames over the speed limits or outside the limits) and
``crossval.md``: per task, both arms pooled and then each arm, per method the mean RMS over the
7 arm joints (joints 4-10; the torso is not measured in the UE ADL data, only fitted with a
prior), mean and st.d. over the held-out participants (each participant's trials averaged
first, over the trials that count in the means: :mod:`rhubm_qp.evaluate.results`), the
paired difference to the first method (mean and median over participants: one participant's
tracking failure can move the mean alone), on how many participants it is lower, the Wilcoxon
signed-rank p over participants, the elbow- and wrist-position [mm], swivel-angle [deg] and
humerus / forearm / hand orientation [deg] RMS, and the RMS per joint; then which method wins
per task.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.evaluate.report.summary import equal_note, lower_and_equal
from rhubm_qp.evaluate.report.writers import (
    MEASURE_COLUMNS,
    RMS_COLUMNS,
    _fmt,
    _write_csv,
    measure_cells,
)

if TYPE_CHECKING:
    from rhubm_qp.evaluate.crossval import CrossValidation

#: Arm joints (0-based columns 3..9 of the 10 model joints).
ARM = slice(3, 10)


def write_crossval_csv(result: CrossValidation, path: Path) -> None:
    header = [*RMS_COLUMNS, "fold"]
    rows = (
        [
            *(r[c] for c in RMS_COLUMNS[:6]),
            _fmt(r["rms_deg"]),
            r["training_data"],
            r["included"],
            r["fold"],
        ]
        for r in result.rms_rows()
    )
    _write_csv(path, header, rows)


def write_crossval_measures(result: CrossValidation, path: Path) -> None:
    header = [*MEASURE_COLUMNS, "fold"]
    _write_csv(path, header, (measure_cells(r, header) for r in result.measure_rows()))


def per_participant(
    result: CrossValidation, task: str, label: str, side: str | None = None
) -> dict[str, np.ndarray]:
    """Held-out participant -> RMS per joint [deg] (10,), the mean over their trials (of one
    side; None: both) that count in the means (:meth:`~rhubm_qp.evaluate.Evaluation.included`:
    a trial with too few reliable frames is left out, as in every other mean)."""
    rows: dict[str, list[np.ndarray]] = {}
    for o in result.evaluation.included_outcomes(task, side):
        rows.setdefault(o.key.participant, []).append(o.method(label).rms_deg)
    return {p: np.nanmean(np.vstack(v), axis=0) for p, v in rows.items()}


#: The per-trial posture errors of the tables, in their order: elbow, swivel, wrist, and the
#: orientation errors relative to the thorax (:mod:`rhubm_qp.evaluate.measures`).
POSTURE_FIELDS: tuple[str, ...] = (
    "elbow_rms_mm",
    "swivel_rms_deg",
    "wrist_rms_mm",
    "humerus_orientation_deg",
    "forearm_orientation_deg",
    "hand_orientation_deg",
)


def _posture(result: CrossValidation, task: str, label: str, side: str | None) -> dict[str, float]:
    """Mean over participants (each their trials' mean) of each of :data:`POSTURE_FIELDS`."""
    by: dict[str, list[list[float]]] = {}
    for o in result.evaluation.included_outcomes(task, side):
        m = o.method(label)
        by.setdefault(o.key.participant, []).append([getattr(m, f) for f in POSTURE_FIELDS])
    if not by:
        return dict.fromkeys(POSTURE_FIELDS, float("nan"))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a measure NaN on every trial
        means = np.array([np.nanmean(np.array(v, dtype=float), axis=0) for v in by.values()])
        return dict(zip(POSTURE_FIELDS, np.nanmean(means, axis=0).tolist(), strict=True))


def _wilcoxon(diff: np.ndarray) -> float:
    from scipy.stats import wilcoxon

    if diff.size < 2 or np.allclose(diff, 0.0):
        return float("nan")
    return float(wilcoxon(diff).pvalue)


SIDE_NAMES = {"R": "right arm", "L": "left arm", None: "both arms"}


def task_comparison(result: CrossValidation, task: str, side: str | None = None) -> list[str]:
    """The Markdown lines of one task, one side (None: both arms pooled; module docstring)."""
    labels = [s.label for s in result.evaluation.methods]
    per = {label: per_participant(result, task, label, side) for label in labels}
    people = sorted(per[labels[0]])
    heading = f"## {task}" if side is None else f"### {task}: {SIDE_NAMES[side]}"
    if not people:
        return [heading, "", "No successful held-out trial.", ""]
    arm = {lab: np.array([np.nanmean(per[lab][p][ARM]) for p in people]) for lab in labels}
    base = labels[0]
    lines = [
        heading,
        "",
        f"{SIDE_NAMES[side]}, {len(people)} held-out participants. Mean RMS over the 7 arm "
        f"joints [deg], per participant averaged over their trials; differences paired against "
        f"`{base}`. Elbow- and wrist-position RMS [mm], swivel-angle RMS [deg] and the "
        "orientation errors of the humerus / forearm / hand relative to the thorax [deg] "
        "(RMS of the geodesic angle: no angle convention) likewise.",
        "",
        "| method | 7-arm-joint mean RMS | difference: mean (median) | lower on | Wilcoxon p "
        "| elbow [mm] | swivel [deg] | wrist [mm] | humerus / forearm / hand [deg] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for lab in labels:
        diff = arm[lab] - arm[base]
        better = lower_and_equal(diff)[0]
        posture = _posture(result, task, lab, side)
        cells = [
            f"`{lab}`",
            f"{np.mean(arm[lab]):.2f} ± {np.std(arm[lab], ddof=1) if len(people) > 1 else 0:.2f}",
            "-" if lab == base else f"{np.mean(diff):+.2f} ({np.median(diff):+.2f})",
            "-" if lab == base else f"{better}/{len(people)}",
            "-" if lab == base else f"{_wilcoxon(diff):.3f}",
            f"{posture['elbow_rms_mm']:.0f}",
            f"{posture['swivel_rms_deg']:.1f}",
            f"{posture['wrist_rms_mm']:.0f}",
            " / ".join(
                f"{posture[f'{seg}_orientation_deg']:.1f}" for seg in ("humerus", "forearm", "hand")
            ),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    best = min(labels, key=lambda lab: float(np.mean(arm[lab])))
    where = task if side is None else f"{task} ({SIDE_NAMES[side]})"
    lines += ["", f"**Lowest on {where}: `{best}`** ({np.mean(arm[best]):.2f} deg).", ""]
    lines += _human_answer(labels, arm, where)
    lines += _personal_answer(labels, arm, where)
    joints = result.evaluation.joint_names[ARM]
    lines += ["| joint | " + " | ".join(f"`{lab}`" for lab in labels) + " |"]
    lines += ["|" + "---|" * (len(labels) + 1)]
    for j, joint in enumerate(joints, start=3):
        cells = [f"{np.mean([per[lab][p][j] for p in people]):.2f}" for lab in labels]
        lines.append(f"| {joint} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def write_crossval_report(
    result: CrossValidation, out: Path, title: str, notes: list[str] | None = None
) -> Path:
    """Write ``rms.csv``, ``measures.csv`` and ``crossval.md`` to ``out``; returns the Markdown
    file's path."""
    out.mkdir(parents=True, exist_ok=True)
    write_crossval_csv(result, out / "rms.csv")
    write_crossval_measures(result, out / "measures.csv")
    ev = result.evaluation
    lines = [
        f"# {title}",
        "",
        f"Leave-one-participant-out: {len(result.folds)} folds "
        f"({', '.join(f.held_out for f in result.folds)}); training {result.seconds_training:.1f}"
        f" s, tracking {ev.seconds:.1f} s. Methods: "
        + ", ".join(f"`{s.label}`" for s in ev.methods)
        + ".",
        "",
    ]
    failed = ev.failed
    if failed:
        lines += [f"{len(failed)} trials failed:", ""]
        lines += [f"- {o.key}: {(o.error or '').splitlines()[0]}" for o in failed]
        lines.append("")
    if notes:
        lines += ["Notes:", "", *[f"- {n}" for n in notes], ""]
    for task in ev.tasks:
        lines += task_comparison(result, task)
    sides = ev.sides
    if len(sides) > 1:
        lines += ["# Per arm", ""]
        for task in ev.tasks:
            for side in sides:
                lines += task_comparison(result, task, side)
    path = out / "crossval.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _human_answer(labels: list[str], arm: dict[str, np.ndarray], where: str) -> list[str]:
    """ "Does qp_human beat wln_cwm (and lookup)?" on the held-out participants."""
    if "qp_human" not in arm or "wln_cwm" not in arm:
        return []
    lines = []
    for other in ("wln_cwm", "lookup", "wln_human"):
        if other not in arm:
            continue
        diff = arm["qp_human"] - arm[other]
        a, b = float(np.mean(arm["qp_human"])), float(np.mean(arm[other]))
        verdict = "tie" if abs(a - b) < 0.005 else ("yes" if a < b else "no")
        lines.append(
            f"- Does qp_human beat {other} on {where}? **{verdict}**: {a:.2f} vs {b:.2f} deg, "
            f"lower on {_lower_on(diff)} held-out participants."
        )
    return [*lines, ""]


def _lower_on(diff: np.ndarray) -> str:
    """ "k/N", lower by more than the summary's tie (0.005 deg), and how many are equal within
    it (two methods that agree on a person are not "lower" or not by the last bits)."""
    lower, equal = lower_and_equal(diff)
    return f"{lower}/{diff.size}{equal_note(equal)}"


def _personal_answer(labels: list[str], arm: dict[str, np.ndarray], where: str) -> list[str]:
    """ "Does personalising help?": each method against its ``+personal`` twin, over the
    held-out participants."""
    from rhubm_qp.evaluate.personal import PERSONAL_SUFFIX

    lines = []
    for lab in labels:
        twin = lab + PERSONAL_SUFFIX
        if twin not in arm:
            continue
        diff = arm[twin] - arm[lab]
        a, b = float(np.mean(arm[lab])), float(np.mean(arm[twin]))
        verdict = "tie" if abs(a - b) < 0.005 else ("yes" if b < a else "no")
        lines.append(
            f"- Does personalising help {lab} on {where}? **{verdict}**: {a:.2f} -> {b:.2f} deg "
            f"({b - a:+.2f}; median over participants {np.median(diff):+.2f}), lower on "
            f"{_lower_on(diff)} held-out participants, the prior adapted on "
            "their other tasks only."
        )
    return [*lines, ""] if lines else []


__all__ = [
    "per_participant",
    "task_comparison",
    "write_crossval_csv",
    "write_crossval_measures",
    "write_crossval_report",
]
