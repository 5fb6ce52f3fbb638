"""Figures of an evaluation (matplotlib, imported here only, with the Agg backend).

- ``rms_<task>.png``: RMS error per joint, a bar per method at the mean over the trials and a
  dot per trial (no spread below 0),
- ``trajectories_<participant>_<task>_<n>_<side>.png``: measured vs predicted joint angles over
  time, like the dissertation's Figures 6.2-6.9.

Both over the trials included in the means (:mod:`rhubm_qp.evaluate.results`), both arms.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation, TrialOutcome

SHORT_NAMES = {
    "torso_lateral_flexion": "torso lat. flex.",
    "torso_flexion": "torso flex.",
    "torso_rotation": "torso rot.",
    "shoulder_horizontal_flexion": "sh. plane (horiz. flex.)",
    "shoulder_abduction": "sh. elevation (abd.)",
    "shoulder_rotation": "sh. axial rot.",
    "elbow_flexion": "elbow flex.",
    "forearm_pronation": "pronation",
    "wrist_flexion": "wrist flex.",
    "wrist_deviation": "wrist dev.",
}
#: The colours and line styles of the methods: :mod:`rhubm_qp.evaluate.report.styles` (one colour
#: per
#: method in every report).
MEASURED_LABEL = "measured (markers)"
#: Per-trial RMS values of two methods closer than this [deg] on every joint and trial are
#: called identical in a figure's caption (the summary's tie threshold).
IDENTICAL_DEG = 0.005
#: Trajectories closer than this [deg] on every frame and joint are called identical.
IDENTICAL_TRAJECTORY_DEG = 1e-4


def series_label(outcome: Any, method: Any) -> str:
    """A method's label in a figure of one trial, with `` (training data)`` when the trial's
    participant is one it learned from (the one rule of
    :mod:`rhubm_qp.evaluate.report.measures_summary`)."""
    from rhubm_qp.evaluate.report.measures_summary import TRAINING_DATA

    learned = method.learned_from(outcome.key)
    return f"{method.label} ({TRAINING_DATA})" if learned else method.label


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def rms_figure(evaluation: Evaluation, task: str, path: Path) -> Path:
    """``rms_<task>.png`` of an evaluation: RMS error per joint, a bar per method at the mean
    over the trials and a dot per trial."""
    table, per_trial, marks = rms_figure_data(evaluation, task)
    return rms_table_figure(
        table,
        evaluation.joint_names,
        task,
        "+".join(evaluation.sides),
        path,
        per_trial=per_trial,
        marks=marks,
    )


def rms_figure_data(
    evaluation: Evaluation, task: str
) -> tuple[dict[str, Any], dict[str, Any], dict[str, str]]:
    """What the RMS figure of a task draws: the table (:meth:`Evaluation.table`), each
    method's per-trial RMS (T, 10) [deg] over the included trials, and its training-data mark
    (`` (training data)``, `` (held out)`` or ``""``:
    :mod:`rhubm_qp.evaluate.report.measures_summary`)."""
    from rhubm_qp.evaluate.report.measures_summary import status_mark, training_status

    table = evaluation.table(task)
    chosen = evaluation.included_outcomes(task)
    per_trial = {lab: np.array([o.method(lab).rms_deg for o in chosen]) for lab in table}
    marks = {lab: status_mark(training_status(lab, chosen), markdown=False) for lab in table}
    return table, per_trial, marks


def rms_table_figure(
    table: dict[str, Any],
    joint_names: tuple[str, ...],
    task: str,
    sides: str,
    path: Path,
    per_trial: dict[str, Any] | None = None,
    marks: dict[str, str] | None = None,
) -> Path:
    """RMS error per joint of one task: a bar per method at the mean over the trials and a
    dot per trial (an RMS is never negative: no spread below 0 is drawn, and the axis starts
    at 0).

    The legend gives each method's mean over the 7 arm joints, the summary table's last row,
    and its training-data mark; the caption says what the bars and dots are and names methods
    whose numbers are identical (within :data:`IDENTICAL_DEG` on every joint and trial). Each
    method has its colour in every report (:func:`rhubm_qp.evaluate.report.styles.method_colour`)
    and a
    marker of its own in the figure.

    Args:
        table: Method label -> :class:`~rhubm_qp.evaluate.results.MeanRMS`
            (:meth:`Evaluation.table <rhubm_qp.evaluate.Evaluation.table>`).
        joint_names: The joints, in the table's order.
        task, sides: For the title (``"R+L"``).
        path: The PNG to write.
        per_trial: Label -> (T, 10) per-trial RMS [deg]; None: the bars only.
        marks: Label -> its training-data mark.
    """
    from rhubm_qp.evaluate.report.styles import (
        identical_caption,
        identical_groups,
        method_colour,
        series_style,
    )

    plt = _pyplot()
    labels = list(table)
    per_trial = per_trial or {}
    marks = marks or {}
    joints = [SHORT_NAMES.get(j, j) for j in joint_names]
    y = np.arange(1, len(joints) + 1, dtype=float)  # positions from 1: no axis below 0
    height = 0.8 / max(len(labels), 1)
    # a fixed layout: constrained layout measures every text once more (most of the cost)
    fig, ax = plt.subplots(figsize=(8, 7.2))
    fig.subplots_adjust(left=0.22, right=0.97, top=0.94, bottom=0.25)
    top = 1.0
    for k, label in enumerate(labels):
        mean = np.asarray(table[label].mean, float)
        colour = method_colour(label)
        _, marker = series_style(k)
        centre = y + (k - (len(labels) - 1) / 2) * height
        arm = float(np.nanmean(mean[3:]))
        ax.barh(
            centre,
            np.nan_to_num(mean, nan=0.0),
            height,
            color=colour,
            alpha=0.45,
            edgecolor=colour,
            label=f"{label}{marks.get(label, '')}: mean of 7 arm joints {arm:.2f}°",
        )
        values = np.asarray(per_trial.get(label, np.zeros((0, len(joints)))), float)
        if values.size:
            offsets = (
                np.linspace(-0.3, 0.3, values.shape[0]) * height if values.shape[0] > 1 else [0.0]
            )
            for t, row in enumerate(values):
                ax.plot(
                    row,
                    centre + offsets[t],
                    linestyle="none",
                    marker=marker,
                    markersize=4,
                    markerfacecolor=colour,
                    markeredgecolor="black",
                    markeredgewidth=0.5,
                    gid=f"trials:{label}",
                )
            top = max(top, float(np.nanmax(values)) if np.isfinite(values).any() else top)
        if np.isfinite(mean).any():
            top = max(top, float(np.nanmax(mean)))
    ax.set_yticks(y, joints)
    ax.set_ylim(len(joints) + 0.6, 0.4)  # the first joint on top
    ax.set_xlim(0.0, 1.08 * top)
    ax.set_xlabel("RMS error vs measured angles [deg]")
    n_trials = max((v.trials for v in table.values()), default=0)
    trials = "1 trial" if n_trials == 1 else f"{n_trials} trials"
    ax.set_title(f"{task}: RMS error per joint ({trials}, {sides})", y=1.0)
    ax.grid(axis="x", alpha=0.3)
    fig.legend(loc="lower center", bbox_to_anchor=(0.5, 0.075), ncols=2, fontsize=8, frameon=False)
    same = identical_groups(per_trial, IDENTICAL_DEG) if per_trial else []
    caption = "Bars: mean over the trials; dots: each trial's RMS. " + identical_caption(
        same, f"numbers (within {IDENTICAL_DEG} deg)"
    )
    fig.text(0.5, 0.012, caption.strip(), ha="center", va="bottom", fontsize=7.5, wrap=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trajectory_figure(outcome: TrialOutcome, joint_names: tuple[str, ...], path: Path) -> Path:
    """Measured (grey) vs each method's joint angles [deg] over time [s] of one trial; each
    method in its colour (:mod:`rhubm_qp.evaluate.report.styles`) and its own line style and
    marker, so
    methods with identical angles stay visible; the caption names them."""
    from rhubm_qp.evaluate.report.styles import (
        MEASURED_COLOUR,
        identical_caption,
        identical_groups,
        method_colour,
        series_style,
    )

    plt = _pyplot()
    fig, axes = plt.subplots(5, 2, figsize=(11, 12), sharex=True)
    # a fixed layout (constrained layout cost most of the figure's time, for the same look)
    fig.subplots_adjust(left=0.06, right=0.985, top=0.935, bottom=0.09, hspace=0.3, wspace=0.14)
    t = outcome.time - outcome.time[0]
    measured = np.rad2deg(outcome.q_measured)
    every = max(1, t.size // 12)  # about a dozen markers per line
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(t, measured[:, j], color=MEASURED_COLOUR, lw=2.6, label=MEASURED_LABEL)
        rms = []
        for k, m in enumerate(outcome.methods):
            style, marker = series_style(k)
            ax.plot(
                t,
                np.rad2deg(m.q[:, j]),
                color=method_colour(m.label),
                lw=1.5,
                ls=style,
                marker=marker,
                markevery=(k % every, every),
                markersize=3.5,
                label=series_label(outcome, m),
            )
            rms.append(f"{m.label} {m.rms_deg[j]:.1f}°")
        name = SHORT_NAMES.get(joint_names[j], joint_names[j])
        # y given: the title is not re-placed above the tick labels (a layout pass per draw)
        ax.set_title(f"{name}   (RMS: {', '.join(rms)})", fontsize=9, y=1.0)
        ax.set_ylabel("deg")
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.018),
        ncols=len(labels),
        frameon=False,
    )
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    same = identical_groups(
        {m.label: np.rad2deg(m.q) for m in outcome.methods}, IDENTICAL_TRAJECTORY_DEG
    )
    caption = identical_caption(
        same,
        f"angles (within {IDENTICAL_TRAJECTORY_DEG:g} deg)",
        "drawn on top of each other; their line styles and markers differ",
    )
    if caption:
        fig.text(0.5, 0.003, caption, ha="center", va="bottom", fontsize=8)
    key = outcome.key
    side = {"R": "right arm", "L": "left arm"}.get(key.side, key.side)
    fig.suptitle(
        f"{key.participant} {key.task} trial {key.number} ({side}): measured vs predicted "
        "joint angles"
    )
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_figures(evaluation: Evaluation, folder: Path, trajectories: str = "first") -> list[Path]:
    """All figures of the report; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    tasks = [t for t in evaluation.tasks if evaluation.table(t)]  # tasks with a successful trial
    paths = [rms_figure(evaluation, task, folder / f"rms_{task}.png") for task in tasks]
    if trajectories != "none":
        seen: set[str] = set()
        for o in evaluation.outcomes:
            if not evaluation.included(o) or (trajectories == "first" and o.key.task in seen):
                continue
            seen.add(o.key.task)
            name = f"trajectories_{o.key.stem}.png"
            paths.append(trajectory_figure(o, evaluation.joint_names, folder / name))
    return paths
