"""Writing the chapter-5 analysis of a data set (``rhubm-qp analyse dominance``) to a folder.

Files:

- ``dominance.csv``: ``task,phase,criterion,score,dominant``, one row per task, phase and
  criterion: the criterion's score (fraction 0..1 of the phase, by the analysis rule) and
  whether it is the phase's dominant criterion (``true``/``false``; a tie or no significance
  leaves every criterion of the phase ``false``).
- ``phases.csv``: every trial's phases from the motion: one row per trial and phase with its
  first frame and time, the movement's onset and offset, and the fallback flag and reason.
- ``dominance.md``: per task the table of dominant criteria with the significant clusters, the
  participants, the trials left out, and the settings.
- ``schedules/<task>.toml``: the learned schedules (:func:`learned_schedule`).
- ``figures/``: ``phases_<task>.png`` (the first trial), ``phases_<task>_all.png`` (every
  trial), ``criteria_<task>.png`` (Figure 5.1-style), ``spm_<task>.png`` (Figure 5.2-style,
  the two criteria with the largest scores).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rhubm_qp.evaluate.report.writers import _write_csv

if TYPE_CHECKING:
    from rhubm_qp.evaluate.analysis.schedule_learning import TaskDominance
    from rhubm_qp.evaluate.analysis.trial_phases import PhaseTrial


def write_dominance_csv(results: Mapping[str, TaskDominance], path: Path) -> None:
    rows = []
    for task, result in results.items():
        for summary in result.dominance.summaries:
            for criterion in result.dominance.criteria:
                rows.append(
                    [
                        task,
                        summary.phase,
                        criterion,
                        f"{summary.scores[criterion]:.4f}",
                        "true" if summary.dominant == criterion else "false",
                    ]
                )
    _write_csv(path, ["task", "phase", "criterion", "score", "dominant"], rows)


def write_phases_csv(trials: Sequence[PhaseTrial], path: Path) -> None:
    header = [
        "participant",
        "task",
        "trial",
        "side",
        "phase",
        "start_frame",
        "start_s",
        "onset_frame",
        "offset_frame",
        "fallback",
        "reason",
    ]
    rows = []
    for t in trials:
        seg = t.segmentation
        if seg is None:
            rows.append([t.participant, t.task, t.number, t.side, "", "", "", "", "", "", t.error])
            continue
        for name, start in zip(seg.phases, seg.starts, strict=True):
            rows.append(
                [
                    t.participant,
                    t.task,
                    t.number,
                    t.side,
                    name,
                    start,
                    f"{t.time[start] - t.time[0]:.3f}",
                    seg.onset,
                    seg.offset,
                    "true" if seg.fallback else "false",
                    seg.reason,
                ]
            )
    _write_csv(path, header, rows)


def top_pair(result: TaskDominance) -> tuple[str, str]:
    """The two criteria with the largest scores summed over the phases."""
    names = result.dominance.criteria
    total = {n: sum(s.scores[n] for s in result.dominance.summaries) for n in names}
    ranked = sorted(names, key=lambda n: (-total[n], names.index(n)))
    return ranked[0], ranked[1]


def _score_table(result: TaskDominance) -> list[str]:
    """Per phase: the dominant criterion, every criterion's score [% of the phase], and the
    dominant criterion's significant clusters against the others."""
    dominance = result.dominance
    header = ["phase", "dominant", *dominance.criteria]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    clusters = []
    for summary in dominance.summaries:
        name = summary.dominant or ("tie: " + ", ".join(summary.tied) if summary.tied else "none")
        cells = [f"{100 * summary.scores[c]:.0f}" for c in dominance.criteria]
        if summary.dominant:
            cells[dominance.criteria.index(summary.dominant)] = (
                f"**{cells[dominance.criteria.index(summary.dominant)]}**"
            )
        lines.append("| " + " | ".join([summary.phase, name, *cells]) + " |")
        if summary.dominant:
            found = [
                f"{c.higher}>{c.lower} {c.start:.0f}-{c.end:.0f}%"
                for comparison in dominance.comparisons
                if comparison.phase == summary.phase
                for c in comparison.significant
                if summary.dominant in (c.higher, c.lower)
            ]
            clusters.append(f"- {summary.phase}: {'; '.join(found) or 'none'}")
    return [
        *lines,
        "",
        "Scores: % of the phase (rule above). Significant clusters of each dominant criterion "
        f"against the others (SPM, p <= {dominance.alpha:g}):",
        "",
        *clusters,
        "",
    ]


def _markdown(
    trials: Sequence[PhaseTrial], results: Mapping[str, TaskDominance], errors: Mapping[str, str]
) -> str:
    lines = ["# Criteria dominance per phase (dissertation chapter 5) on measured trials", ""]
    placed = [t for t in trials if t.ok and t.segmentation and not t.segmentation.fallback]
    fell = [t for t in trials if t.ok and t.segmentation and t.segmentation.fallback]
    failed = [t for t in trials if not t.ok]
    lines += [
        f"{len(trials)} trials: phases from the motion placed on {len(placed)}, fallback to "
        f"fractions on {len(fell)} (left out of the analysis), {len(failed)} failed to load.",
        "",
    ]
    for t in fell:
        lines.append(f"- fallback: {t.key}: {t.segmentation.reason}")  # type: ignore[union-attr]
    for t in failed:
        lines.append(f"- failed: {t.key}: {(t.error or '').splitlines()[0]}")
    if fell or failed:
        lines.append("")
    for task, result in results.items():
        s = result.settings
        lines += [
            f"## {task}",
            "",
            f"{len(result.trials)} trials of {len(result.participants)} participants "
            f"({', '.join(result.participants)}); SPM paired t-tests over participants "
            f"(alpha {s.alpha:g} per test, two-tailed), rule `{s.rule}`, criteria normalised "
            f"per trial over the movement ({s.normalisation}), phases time-normalised to "
            f"{s.n_points} points. Schedule: `schedules/{task}.toml`.",
            "",
        ]
        lines += _score_table(result)
    for task, message in errors.items():
        lines += [f"## {task}", "", f"Not analysed: {message}", ""]
    return "\n".join(lines)


def write_dominance_report(
    trials: Sequence[PhaseTrial],
    results: Mapping[str, TaskDominance],
    out: Path,
    *,
    errors: Mapping[str, str] | None = None,
    figures: bool = True,
) -> Path:
    """Write the files of the module docstring; returns the path of ``dominance.md``."""
    from rhubm_qp.evaluate.analysis.schedule_learning import learned_schedule
    from rhubm_qp.ik.phases import write_schedule

    out.mkdir(parents=True, exist_ok=True)
    write_dominance_csv(results, out / "dominance.csv")
    write_phases_csv(trials, out / "phases.csv")
    for task, result in results.items():
        schedule = learned_schedule(result)
        write_schedule(
            schedule,
            out / "schedules" / f"{task}.toml",
            comments=[
                f"Learned by rhubm-qp analyse dominance from {len(result.trials)} trials of "
                f"{', '.join(result.participants)}.",
                "Each trial's phases come from its motion (segmentation rule); the fractions "
                "are the mean over those trials and the fallback for a trial the rule cannot "
                "read.",
            ],
        )
    summary = out / "dominance.md"
    summary.write_text(_markdown(trials, results, errors or {}), encoding="utf-8")
    if figures:
        from rhubm_qp.evaluate.report.phase_figures import criteria_figure, phase_figure, spm_figure

        folder = out / "figures"
        folder.mkdir(exist_ok=True)
        tasks = dict.fromkeys(t.task for t in trials if t.ok and t.segmentation)
        for task in tasks:
            mine = [t for t in trials if t.ok and t.task == task and t.segmentation]
            phase_figure(mine[:1], folder / f"phases_{task}.png")
            phase_figure(mine, folder / f"phases_{task}_all.png")
        for task, result in results.items():
            criteria_figure(result.dominance, task, folder / f"criteria_{task}.png")
            spm_figure(result.dominance, task, top_pair(result), folder / f"spm_{task}.png")
    return summary


__all__ = ["top_pair", "write_dominance_csv", "write_dominance_report", "write_phases_csv"]
