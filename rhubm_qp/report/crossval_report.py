"""Writing a cross-validation (``rhubm-qp crossval``) to a folder.

Files: ``rms.csv`` (the evaluation's columns ``participant,task,trial,method,joint,rms_deg``
plus ``fold``) and ``crossval.md``: per task and method the mean RMS over the 7 arm joints
(joints 4-10; the torso is not measured in the UE ADL data, only fitted with a prior), mean
and st.d. over the held-out participants (each participant's trials averaged first, over the
trials that count in the means: :mod:`rhubm_qp.evaluate.results`), the
paired difference to the first method (mean and median over participants: one participant's
tracking failure can move the mean alone), on how many participants it is lower, the Wilcoxon
signed-rank p over participants, and the RMS per joint; then which method wins per task.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rhubm_qp.report.writers import _fmt, _write_csv

if TYPE_CHECKING:
    from rhubm_qp.evaluate.crossval import CrossValidation

#: Arm joints (0-based columns 3..9 of the 10 model joints).
ARM = slice(3, 10)


def write_crossval_csv(result: CrossValidation, path: Path) -> None:
    header = ["participant", "task", "trial", "method", "joint", "rms_deg", "fold"]
    rows = (
        [
            r["participant"],
            r["task"],
            r["trial"],
            r["method"],
            r["joint"],
            _fmt(r["rms_deg"]),
            r["fold"],
        ]
        for r in result.rms_rows()
    )
    _write_csv(path, header, rows)


def per_participant(result: CrossValidation, task: str, label: str) -> dict[str, np.ndarray]:
    """Held-out participant -> RMS per joint [deg] (10,), the mean over their trials that
    count in the means (:meth:`~rhubm_qp.evaluate.Evaluation.included`: a trial with too few
    reliable frames is left out, as in every other mean)."""
    rows: dict[str, list[np.ndarray]] = {}
    for o in result.evaluation.outcomes:
        if result.evaluation.included(o) and o.key.task == task:
            rows.setdefault(o.key.participant, []).append(o.method(label).rms_deg)
    return {p: np.nanmean(np.vstack(v), axis=0) for p, v in rows.items()}


def _wilcoxon(diff: np.ndarray) -> float:
    from scipy.stats import wilcoxon

    if diff.size < 2 or np.allclose(diff, 0.0):
        return float("nan")
    return float(wilcoxon(diff).pvalue)


def task_comparison(result: CrossValidation, task: str) -> list[str]:
    """The Markdown lines of one task (module docstring)."""
    labels = [s.label for s in result.evaluation.methods]
    per = {label: per_participant(result, task, label) for label in labels}
    people = sorted(per[labels[0]])
    if not people:
        return [f"## {task}", "", "No successful held-out trial.", ""]
    arm = {lab: np.array([np.nanmean(per[lab][p][ARM]) for p in people]) for lab in labels}
    base = labels[0]
    lines = [
        f"## {task}",
        "",
        f"{len(people)} held-out participants. Mean RMS over the 7 arm joints [deg], per "
        f"participant averaged over their trials; differences paired against `{base}`.",
        "",
        "| method | 7-arm-joint mean RMS | difference: mean (median) | lower on | Wilcoxon p |",
        "|---|---|---|---|---|",
    ]
    for lab in labels:
        diff = arm[lab] - arm[base]
        better = int(np.sum(diff < 0.0))
        cells = [
            f"`{lab}`",
            f"{np.mean(arm[lab]):.2f} ± {np.std(arm[lab], ddof=1) if len(people) > 1 else 0:.2f}",
            "-" if lab == base else f"{np.mean(diff):+.2f} ({np.median(diff):+.2f})",
            "-" if lab == base else f"{better}/{len(people)}",
            "-" if lab == base else f"{_wilcoxon(diff):.3f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    best = min(labels, key=lambda lab: float(np.mean(arm[lab])))
    lines += ["", f"**Lowest on {task}: `{best}`** ({np.mean(arm[best]):.2f} deg).", ""]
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
    """Write ``rms.csv`` and ``crossval.md`` to ``out``; returns the Markdown file's path."""
    out.mkdir(parents=True, exist_ok=True)
    write_crossval_csv(result, out / "rms.csv")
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
    path = out / "crossval.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


__all__ = ["per_participant", "task_comparison", "write_crossval_csv", "write_crossval_report"]
