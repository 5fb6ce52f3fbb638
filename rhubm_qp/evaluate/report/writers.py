"""Writing an :class:`~rhubm_qp.evaluate.Evaluation` to a report folder.

Files: ``rms.csv`` (one row per participant, side, task, trial, method, joint; ``training_data``
1/0: the participant is one the method learned from; ``included`` 1/0: whether the trial counts
in the means, :mod:`rhubm_qp.evaluate.results`), ``frames.csv``
(per-frame flags and tracking errors, the largest joint change from the previous frame, the
speed ratio to the velocity limits, outside the method's limits), ``measures.csv`` (per trial
and method: arm RMS, elbow-position and swivel-angle RMS, the largest per-frame joint change,
frames over the speed limits or outside the limits: :mod:`rhubm_qp.evaluate.measures`),
``fit.csv`` (the marker fit of the measured angles, one
row per trial), ``summary.md``, ``mot/<participant>_<task>_<n>_<side>_<method>.mot`` (predicted
angles as OpenSim Rajagopal coordinates, plus ``..._measured.mot``), the same in the chain's
own coordinates (``..._rhubm.mot``) with ``model_<participant>.osim`` to play them
(:mod:`rhubm_qp.evaluate.report.opensim_files`), and ``model_<participant>.xml`` (MJCF) beside each
``.osim`` in every report, ``figures/*.png`` and ``animations/*.mp4``
(:mod:`rhubm_qp.evaluate.report.animation`). ``summary.md`` ends with a *Files* section listing
every
file with its columns and units (:mod:`rhubm_qp.evaluate.report.files`).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rhubm_qp.evaluate import Evaluation


def _write_csv(path: Path, header: list[str], rows: Iterable[Iterable[Any]]) -> None:
    """A table; every text cell that a spreadsheet would run is escaped
    (:mod:`rhubm_qp.datasets.io.csv_cells`), numbers stay numbers."""
    from rhubm_qp.datasets.io.csv_cells import write_csv

    write_csv(path, header, rows)


def _fmt(value: float, digits: int = 6) -> str:
    return "nan" if not np.isfinite(value) else f"{value:.{digits}f}"


RMS_COLUMNS = [
    "participant",
    "side",
    "task",
    "trial",
    "method",
    "joint",
    "rms_deg",
    "training_data",
    "included",
]


def write_rms_csv(evaluation: Evaluation, path: Path) -> None:
    rows = (
        [*(r[c] for c in RMS_COLUMNS[:6]), _fmt(r["rms_deg"]), r["training_data"], r["included"]]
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
        "training_data",
    ]

    with path.open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerow(header)
        for o in evaluation.outcomes:
            for m in o.methods:
                handle.write(_frame_lines(o, m))


#: The per-frame cells of ``frames.csv`` after the trial and method: frame, time_s,
#: measured_flag, converged, flagged, position_error_mm, angle_error_deg, iterations,
#: joint_change_deg, speed_ratio, outside_limits, training_data.
_FRAME_CELLS = ",%d,%.3f,%d,%d,%d,%.4f,%.4f,%d,%.4f,%.4f,%d,%d\n"


def _frame_lines(outcome: Any, method: Any) -> str:
    """``frames.csv``'s lines of one trial and method: the trial's cells as the csv module
    writes them (quoted if need be), then one ``%`` formatting of every frame's numbers (the
    text of formatting each value, many times faster); a value that is not finite is ``nan``."""
    import io

    key, n = outcome.key, outcome.time.shape[0]
    if n == 0:
        return ""
    from rhubm_qp.datasets.io.csv_cells import safe_row

    head = io.StringIO()  # the terminator of the table: a field holding it is quoted
    csv.writer(head, lineterminator="\n").writerow(
        safe_row([key.participant, key.side, key.task, key.number, method.label])
    )

    def finite(values: Any) -> Any:
        values = np.asarray(values, dtype=float)
        return np.where(np.isfinite(values), values, np.nan)

    nan = np.full(n, np.nan)
    change = method.joint_change_deg if method.joint_change_deg is not None else nan
    ratio = method.speed_ratio if method.speed_ratio is not None else nan
    outside = method.outside_limits if method.outside_limits is not None else np.zeros(n, bool)
    table = np.column_stack(
        [
            np.arange(n),
            outcome.time,
            outcome.measured_flags,
            method.converged,
            method.flags,
            finite(method.position_error * 1e3),
            finite(np.rad2deg(method.angle_error)),
            method.iterations,
            finite(change),
            finite(ratio),
            outside,
            np.full(n, int(method.learned_from(key))),
        ]
    ).astype(float)
    row = head.getvalue()[:-1].replace("%", "%%") + _FRAME_CELLS
    return (row * n) % tuple(table.ravel().tolist())


MEASURE_COLUMNS = [
    "participant",
    "side",
    "task",
    "trial",
    "method",
    "arm_rms_deg",
    "elbow_rms_mm",
    "swivel_rms_deg",
    "wrist_rms_mm",
    "humerus_orientation_deg",
    "forearm_orientation_deg",
    "hand_orientation_deg",
    "largest_joint_change_deg",
    "largest_change_joint",
    "largest_change_frame",
    "frames_over_speed",
    "frames_outside_limits",
    "frames_not_converged",
    "frames",
    "rajagopal_hand_median_deg",
    "rajagopal_hand_max_deg",
    "rajagopal_forearm_median_deg",
    "rajagopal_forearm_max_deg",
    "limits",
    "training_data",
    "included",
]
_MEASURE_DIGITS = {
    "arm_rms_deg": 6,
    "elbow_rms_mm": 3,
    "swivel_rms_deg": 4,
    "wrist_rms_mm": 3,
    "humerus_orientation_deg": 4,
    "forearm_orientation_deg": 4,
    "hand_orientation_deg": 4,
    "largest_joint_change_deg": 4,
    "rajagopal_hand_median_deg": 2,
    "rajagopal_hand_max_deg": 2,
    "rajagopal_forearm_median_deg": 2,
    "rajagopal_forearm_max_deg": 2,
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


@dataclass(frozen=True)
class FigurePolicy:
    """What one ``figures`` level writes besides the tables and ``summary.md``.

    Attributes:
        rms: ``figures/rms_<task>.png`` per task.
        trajectories: ``figures/trajectories_<trial>.png``: ``"first"`` trial per task,
            ``"all"`` or ``"none"``.
        animations: ``animations/<trial>.mp4``: ``"first"``, ``"all"`` or ``"none"``.
        mot: ``model_<participant>.osim`` and ``mot/*.mot`` for every trial.
    """

    rms: bool
    trajectories: str
    animations: str
    mot: bool


#: The ``figures`` levels (``rhubm-qp evaluate --figures``). ``summary``, the default, is what
#: a first look wants: the RMS figure of each task, the measured-vs-predicted figure of its first
#: trial, and the OpenSim files of every trial (64 trials: about 3.5 s of CPU, on the workers).
#: It draws no animation: one costs about 1.5 s of CPU plus ffmpeg's, about what tracking 10
#: trials with three methods costs, so one per task would double the cost of a cached run
#: (``animations="first"`` asks for them). ``none`` leaves only the tables and the summary (for
#: sweeps); ``all`` draws every trial's figure and animation (about 2 s per trial).
FIGURE_LEVELS: Mapping[str, FigurePolicy] = MappingProxyType(
    {
        "none": FigurePolicy(False, "none", "none", False),
        "summary": FigurePolicy(True, "first", "none", True),
        "all": FigurePolicy(True, "all", "all", True),
    }
)
_WHICH = ("first", "all", "none")


def figure_policy(
    figures: str | bool = "summary",
    *,
    trajectory_figures: str | None = None,
    animations: str | None = None,
    mot: bool | None = None,
) -> FigurePolicy:
    """The policy of a ``figures`` level, with any of its parts given explicitly.

    ``figures=True``/``False`` (the former flag) mean ``"summary"`` with or without the PNG
    figures.

    Raises:
        RhubmError: An unknown level or choice.
    """
    from dataclasses import replace

    from rhubm_qp.exceptions import RhubmError

    level, pngs = ("summary", figures) if isinstance(figures, bool) else (figures, True)
    if level not in FIGURE_LEVELS:
        raise RhubmError(f"figures: expected one of {list(FIGURE_LEVELS)}, got {figures!r}")
    policy = FIGURE_LEVELS[level]
    for name, value in (("trajectory_figures", trajectory_figures), ("animations", animations)):
        if value is not None and value not in _WHICH:
            raise RhubmError(f"{name}: expected one of {list(_WHICH)}, got {value!r}")
    policy = replace(
        policy,
        trajectories=policy.trajectories if trajectory_figures is None else trajectory_figures,
        animations=policy.animations if animations is None else animations,
        mot=policy.mot if mot is None else bool(mot),
    )
    return policy if pngs else replace(policy, rms=False, trajectories="none")


def write_report(
    evaluation: Evaluation,
    out: str | Path,
    *,
    figures: str | bool = "summary",
    mot: bool | None = None,
    trajectory_figures: str | None = None,
    title: str = "rhubm-qp evaluation",
    animations: str | None = None,
    animation_options: Mapping[str, Any] | None = None,
    jobs: int = 1,
    scheduler: str | Any | None = None,
    workers: Any = None,
    progress: bool = False,
    started: float | None = None,
) -> Path:
    """Write the whole report folder; returns the path of ``summary.md``.

    The tables (``rms.csv``, ``frames.csv``, ``measures.csv``, ``fit.csv``) and ``summary.md``
    are always written; the figures, animations and OpenSim files as ``figures`` says
    (:data:`FIGURE_LEVELS`). They are rendered on the workers
    (:mod:`rhubm_qp.evaluate.report.render`)
    while this process writes the tables; every file lands in ``out``.

    Args:
        figures: ``"none"``, ``"summary"`` (default) or ``"all"`` (or True/False: the former
            flag, ``"summary"`` with or without the PNG figures).
        mot: The OpenSim files (``model_*.osim``, ``mot/``); None: as the level says.
        trajectory_figures: ``"first"`` (one measured-vs-predicted figure per task), ``"all"``
            (one per trial) or ``"none"``; None: as the level says.
        animations: Stick-figure videos in ``animations/``: ``"first"`` (the first trial of
            each task), ``"all"`` or ``"none"``; None: as the level says.
        animation_options: Passed to :func:`rhubm_qp.evaluate.report.animation.render_animation`
            (``fps``, ``dpi``, ``max_frames``, ``views``).
        jobs, scheduler: Where to render (as :func:`rhubm_qp.evaluate.evaluate`).
        workers: A :class:`rhubm_qp._plumbing.parallel.Workers` (e.g. the evaluation's); overrides
            ``jobs`` and ``scheduler``.
        progress: A progress bar of the rendering.
        started: The command's start (:func:`time.perf_counter`): the summary gives the wall
            time from there to the report, with the tracking and the report writing apart;
            None: the tracking and the report writing only.

    Raises:
        RhubmError: An unknown ``figures`` level or choice.
    """
    import contextlib

    from rhubm_qp._plumbing.parallel import Workers
    from rhubm_qp.evaluate.report.opensim_files import OpenSimFiles, summary_section, write_models
    from rhubm_qp.evaluate.report.render import run_render_job
    from rhubm_qp.evaluate.report.summary import write_summary

    policy = figure_policy(
        figures, trajectory_figures=trajectory_figures, animations=animations, mot=mot
    )
    writing = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        if workers is None:
            workers = stack.enter_context(Workers(jobs, scheduler))
        local = not workers.remote
        plan = _render_plan(evaluation, out, policy, dict(animation_options or {}), local)
        running = workers.start(run_render_job, plan)
        write_rms_csv(evaluation, out / "rms.csv")
        write_frames_csv(evaluation, out / "frames.csv")
        write_measures_csv(evaluation, out / "measures.csv")
        write_fit_csv(evaluation, out / "fit.csv")
        # the models always (a few kB): every report holds the chain it scored, .osim and MJCF
        opensim_files = OpenSimFiles(models=write_models(evaluation, out))
        rendered = running.collect(len(plan), progress, "report", "file group")
    written: dict[str, list[Path]] = {"rms": [], "trajectory": [], "animation": [], "mot": []}
    for item in rendered:  # in plan order: each kind's files in the report's order
        for k, rel in enumerate(item.paths):
            if item.data is not None:
                (out / rel).parent.mkdir(parents=True, exist_ok=True)
                (out / rel).write_bytes(item.data[k])
        written[item.kind] += [out / rel for rel in item.paths]
        if item.kind == "mot":
            from rhubm_qp.evaluate.report.opensim_files import TrialMot

            paths = tuple(out / rel for rel in item.paths)
            opensim_files.add(TrialMot(paths, item.series, item.counts))
    figure_paths = written["rms"] + written["trajectory"]
    now = time.perf_counter()
    timing = {"tracking": evaluation.seconds, "report": now - writing}
    if started is not None:
        timing["wall"] = now - started
    summary = write_summary(
        evaluation, out / "summary.md", figure_paths, title=title, timing=timing
    )
    lines = summary_section(opensim_files, written["animation"], out, evaluation)
    from rhubm_qp.evaluate.report.files import files_section

    lines += files_section(out, evaluation)
    with summary.open("a") as handle:
        handle.write("\n" + "\n".join(lines))
    return summary


def _render_plan(
    evaluation: Evaluation,
    out: Path,
    policy: FigurePolicy,
    animation_options: dict[str, Any],
    local: bool,
) -> list[Any]:
    """The render jobs of a report, in the order their files are listed, longest kind first
    (:data:`~rhubm_qp.evaluate.report.render.COST_ORDER`; the order of the report is restored when
    the files are listed)."""
    from rhubm_qp.evaluate.report.figures import rms_figure_data
    from rhubm_qp.evaluate.report.names import outcome_stem
    from rhubm_qp.evaluate.report.render import COST_ORDER, RenderJob, slim

    folder = str(out.resolve()) if local else None
    names = tuple(evaluation.joint_names)
    jobs: list[RenderJob] = []
    if policy.rms:
        sides = "+".join(evaluation.sides)
        for task in evaluation.tasks:
            table, per_trial, marks = rms_figure_data(evaluation, task)
            if table:  # tasks with a successful trial
                path = f"figures/rms_{task}.png"
                jobs.append(
                    RenderJob(
                        "rms",
                        task,
                        path,
                        folder,
                        None,
                        table,
                        task,
                        sides,
                        names,
                        per_trial=per_trial,
                        marks=marks,
                    )
                )

    def trials(which: str, included_only: bool) -> list[Any]:
        seen: set[str] = set()
        chosen = []
        for o in evaluation.outcomes:
            wanted = evaluation.included(o) if included_only else o.ok and o.model is not None
            if which == "none" or not wanted or (which == "first" and o.key.task in seen):
                continue
            seen.add(o.key.task)
            chosen.append(o)
        return chosen

    for o in trials(policy.trajectories, True):
        path = f"figures/trajectories_{o.key.stem}.png"
        jobs.append(RenderJob("trajectory", str(o.key), path, folder, slim(o), joint_names=names))
    suffix = _video_suffix()
    options = tuple(sorted(animation_options.items()))
    for o in trials(policy.animations, False):
        path = f"animations/{outcome_stem(o)}{suffix}"
        jobs.append(RenderJob("animation", str(o.key), path, folder, slim(o), options=options))
    if policy.mot:
        for o in evaluation.outcomes:
            if o.ok:
                jobs.append(RenderJob("mot", str(o.key), "mot", folder, slim(o)))
    return sorted(jobs, key=lambda j: COST_ORDER.index(j.kind))


def _video_suffix() -> str:
    """``.mp4`` with the imageio-ffmpeg package, else ``.gif``."""
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return ".gif"
    return ".mp4"
