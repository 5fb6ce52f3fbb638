"""Figures of an evaluation (matplotlib, imported here only, with the Agg backend).

- ``rms_<task>.png``: RMS error per joint, one bar per method (mean ± st.d. over trials),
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
COLORS = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02"]
#: Later methods dashed, so that methods that coincide (WLN_CWM and its QP twin where no limit
#: binds) stay visible on top of each other.
STYLES = ["-", "--", ":", "-.", (0, (5, 1)), (0, (1, 1))]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def rms_figure(evaluation: Evaluation, task: str, path: Path) -> Path:
    """``rms_<task>.png`` of an evaluation: RMS error per joint, one bar per method."""
    return rms_table_figure(
        evaluation.table(task), evaluation.joint_names, task, "+".join(evaluation.sides), path
    )


def rms_table_figure(
    table: dict[str, Any], joint_names: tuple[str, ...], task: str, sides: str, path: Path
) -> Path:
    """RMS error per joint of one task, one bar per method (mean ± st.d. over trials).

    Args:
        table: Method label -> :class:`~rhubm_qp.evaluate.results.MeanRMS`
            (:meth:`Evaluation.table <rhubm_qp.evaluate.Evaluation.table>`).
        joint_names: The joints, in the table's order.
        task, sides: For the title (``"R+L"``).
        path: The PNG to write.
    """
    plt = _pyplot()
    labels = list(table)
    joints = [SHORT_NAMES.get(j, j) for j in joint_names]
    y = np.arange(len(joints))
    height = 0.8 / max(len(labels), 1)
    # a fixed layout: constrained layout measures every text once more (most of the cost)
    fig, ax = plt.subplots(figsize=(8, 6))
    fig.subplots_adjust(left=0.22, right=0.97, top=0.93, bottom=0.09)
    for k, label in enumerate(labels):
        mean, std, n, _ = table[label]
        ax.barh(
            y + (k - (len(labels) - 1) / 2) * height,
            mean,
            height,
            xerr=std if n > 1 else None,
            color=COLORS[k % len(COLORS)],
            label=f"{label} (mean {np.nanmean(mean):.1f}°)",
            capsize=2,
            error_kw={"elinewidth": 0.8},
        )
    ax.set_yticks(y, joints)
    ax.invert_yaxis()
    ax.set_xlabel("RMS error vs measured angles [deg]")
    n_trials = max((v.trials for v in table.values()), default=0)
    ax.set_title(f"{task}: RMS error per joint ({n_trials} trials, {sides})", y=1.0)
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower right")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trajectory_figure(outcome: TrialOutcome, joint_names: tuple[str, ...], path: Path) -> Path:
    plt = _pyplot()
    fig, axes = plt.subplots(5, 2, figsize=(11, 12), sharex=True)
    # a fixed layout (constrained layout cost most of the figure's time, for the same look)
    fig.subplots_adjust(left=0.06, right=0.985, top=0.935, bottom=0.075, hspace=0.3, wspace=0.14)
    t = outcome.time - outcome.time[0]
    measured = np.rad2deg(outcome.q_measured)
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(t, measured[:, j], color="black", lw=2.4, label="measured (markers)")
        rms = []
        for k, m in enumerate(outcome.methods):
            ax.plot(
                t,
                np.rad2deg(m.q[:, j]),
                color=COLORS[k % len(COLORS)],
                lw=1.5,
                ls=STYLES[k % len(STYLES)],
                label=m.label,
            )
            rms.append(f"{m.label} {m.rms_deg[j]:.1f}°")
        name = SHORT_NAMES.get(joint_names[j], joint_names[j])
        # y given: the title is not re-placed above the tick labels (a layout pass per draw)
        ax.set_title(f"{name}   (RMS: {', '.join(rms)})", fontsize=9, y=1.0)
        ax.set_ylabel("deg")
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncols=len(labels), frameon=False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    key = outcome.key
    fig.suptitle(
        f"{key.participant} {key.task} trial {key.number} ({key.side}): measured vs predicted "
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
