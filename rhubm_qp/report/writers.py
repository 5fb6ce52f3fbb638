"""Writing an :class:`~rhubm_qp.evaluate.Evaluation` to a report folder.

Files: ``rms.csv`` (one row per participant, side, task, trial, method, joint; ``included``
1/0: whether the trial counts in the means, :mod:`rhubm_qp.evaluate.results`), ``frames.csv``
(per-frame flags and tracking errors, the largest joint change from the previous frame, the
speed ratio to the velocity limits, outside the method's limits), ``measures.csv`` (per trial
and method: arm RMS, elbow-position and swivel-angle RMS, the largest per-frame joint change,
frames over the speed limits or outside the limits: :mod:`rhubm_qp.evaluate.measures`),
``fit.csv`` (the marker fit of the measured angles, one
row per trial), ``summary.md``, ``mot/<participant>_<task>_<n>_<side>_<method>.mot`` (predicted
angles as OpenSim Rajagopal coordinates, plus ``..._measured.mot``), the same in the chain's
own coordinates (``..._rhubm.mot``) with ``model_<participant>.osim`` to play them
(:mod:`rhubm_qp.report.opensim_files`), ``figures/*.png`` and ``animations/*.mp4``
(:mod:`rhubm_qp.report.animation`).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation


def _write_csv(path: Path, header: list[str], rows: Iterable[Iterable[Any]]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _fmt(value: float, digits: int = 6) -> str:
    return "nan" if not np.isfinite(value) else f"{value:.{digits}f}"


RMS_COLUMNS = ["participant", "side", "task", "trial", "method", "joint", "rms_deg", "included"]


def write_rms_csv(evaluation: Evaluation, path: Path) -> None:
    rows = (
        [*(r[c] for c in RMS_COLUMNS[:6]), _fmt(r["rms_deg"]), r["included"]]
        for r in evaluation.rms_rows()
    )
    _write_csv(path, RMS_COLUMNS, rows)


def write_frames_csv(evaluation: Evaluation, path: Path) -> None:
    header = [
        "participant",
        "side",
        "task",
        "trial",
        "method",
        "frame",
        "time_s",
        "measured_flag",
        "converged",
        "flagged",
        "position_error_mm",
        "angle_error_deg",
        "iterations",
        "joint_change_deg",
        "speed_ratio",
        "outside_limits",
    ]

    def rows() -> Iterable[list[Any]]:
        for o in evaluation.outcomes:
            for m in o.methods:
                pos = m.position_error * 1e3
                ang = np.rad2deg(m.angle_error)
                n = o.time.shape[0]
                change = (
                    m.joint_change_deg if m.joint_change_deg is not None else np.full(n, np.nan)
                )
                ratio = m.speed_ratio if m.speed_ratio is not None else np.full(n, np.nan)
                outside = m.outside_limits if m.outside_limits is not None else np.zeros(n, bool)
                for k in range(n):
                    yield [
                        o.key.participant,
                        o.key.side,
                        o.key.task,
                        o.key.number,
                        m.label,
                        k,
                        f"{o.time[k]:.3f}",
                        int(o.measured_flags[k]),
                        int(m.converged[k]),
                        int(m.flags[k]),
                        _fmt(pos[k], 4),
                        _fmt(ang[k], 4),
                        int(m.iterations[k]),
                        _fmt(change[k], 4),
                        _fmt(ratio[k], 4),
                        int(outside[k]),
                    ]

    _write_csv(path, header, rows())


MEASURE_COLUMNS = [
    "participant",
    "side",
    "task",
    "trial",
    "method",
    "arm_rms_deg",
    "elbow_rms_mm",
    "swivel_rms_deg",
    "largest_joint_change_deg",
    "largest_change_joint",
    "largest_change_frame",
    "frames_over_speed",
    "frames_outside_limits",
    "frames_not_converged",
    "frames",
    "training_data",
    "included",
]
_MEASURE_DIGITS = {
    "arm_rms_deg": 6,
    "elbow_rms_mm": 3,
    "swivel_rms_deg": 4,
    "largest_joint_change_deg": 4,
}


def measure_cells(row: Mapping[str, Any], columns: list[str]) -> list[Any]:
    """A ``measures.csv`` row's cells (floats formatted)."""
    return [_fmt(row[c], _MEASURE_DIGITS[c]) if c in _MEASURE_DIGITS else row[c] for c in columns]


def write_measures_csv(evaluation: Evaluation, path: Path) -> None:
    rows = (measure_cells(r, MEASURE_COLUMNS) for r in evaluation.measure_rows())
    _write_csv(path, MEASURE_COLUMNS, rows)


def write_fit_csv(evaluation: Evaluation, path: Path) -> None:
    header = [
        "participant",
        "side",
        "task",
        "trial",
        "elbow_median_mm",
        "wrist_median_mm",
        "shoulder_median_mm",
        "hand_angle_median_deg",
        "flagged_frames",
        "frames",
        "included",
    ]
    rows = []
    for o in evaluation.outcomes:
        if o.fit is None:
            continue
        f = o.fit
        rows.append(
            [
                o.key.participant,
                o.key.side,
                o.key.task,
                o.key.number,
                _fmt(f.elbow_median_mm, 2),
                _fmt(f.wrist_median_mm, 2),
                _fmt(f.shoulder_median_mm, 2),
                _fmt(f.hand_angle_median_deg, 2),
                f.flagged_frames,
                f.frames,
                int(evaluation.included(o)),
            ]
        )
    _write_csv(path, header, rows)


def write_report(
    evaluation: Evaluation,
    out: str | Path,
    *,
    figures: bool = True,
    mot: bool = True,
    trajectory_figures: str = "first",
    title: str = "rhubm-qp evaluation",
    animations: str = "first",
    animation_options: Mapping[str, Any] | None = None,
) -> Path:
    """Write the whole report folder; returns the path of ``summary.md``.

    Args:
        trajectory_figures: ``"first"`` (one measured-vs-predicted figure per task), ``"all"``
            (one per trial) or ``"none"``.
        animations: Stick-figure videos in ``animations/``: ``"first"`` (the first trial of
            each task), ``"all"`` or ``"none"``.
        animation_options: Passed to :func:`rhubm_qp.report.animation.render_animation`
            (``fps``, ``dpi``, ``max_frames``, ``views``).
    """
    from rhubm_qp.report.summary import write_summary

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_rms_csv(evaluation, out / "rms.csv")
    write_frames_csv(evaluation, out / "frames.csv")
    write_measures_csv(evaluation, out / "measures.csv")
    write_fit_csv(evaluation, out / "fit.csv")
    from rhubm_qp.report.opensim_files import summary_section, write_opensim_files

    opensim_files = write_opensim_files(evaluation, out, mot_folder=out / "mot" if mot else None)
    figure_paths: list[Path] = []
    if figures:
        from rhubm_qp.report.figures import write_figures

        figure_paths = write_figures(evaluation, out / "figures", trajectories=trajectory_figures)
    animation_paths: list[Path] = []
    if animations != "none":
        from rhubm_qp.report.animation import write_animations

        animation_paths = write_animations(
            evaluation, out / "animations", which=animations, **dict(animation_options or {})
        )
    summary = write_summary(evaluation, out / "summary.md", figure_paths, title=title)
    with summary.open("a") as handle:
        handle.write("\n" + "\n".join(summary_section(opensim_files, animation_paths, out)))
    return summary
