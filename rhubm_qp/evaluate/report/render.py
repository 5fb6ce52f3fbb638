"""A report's figures, animations and OpenSim ``.mot`` files, as jobs for the workers.

:func:`~rhubm_qp.evaluate.report.writers.write_report` plans one :class:`RenderJob` per file group
(an
RMS figure per task, a trajectory figure or an animation per trial, a trial's ``.mot`` files)
and hands them to the workers of the evaluation (:mod:`rhubm_qp._plumbing.parallel`) while it writes
the tables itself. Each job is picklable and carries only what it draws (an outcome without its
per-frame weight components). Workers on this machine write into the report folder they are
given; dask workers, which may run on other machines, render into a folder of their own and
return the files' bytes, which are written here. The files are the same bytes either way.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

Kind = Literal["rms", "trajectory", "animation", "mot"]

#: The order jobs are handed out: the longest first, so that no worker is left with a long
#: one at the end (animations ~1.5 s, trajectory figures ~0.4 s, .mot ~0.02 s, RMS ~0.1 s).
COST_ORDER: tuple[Kind, ...] = ("animation", "trajectory", "rms", "mot")


@dataclass(frozen=True)
class RenderJob:
    """One group of report files to render (a picklable unit of work).

    Attributes:
        kind: What to render.
        key: Shown on the progress bar (the trial or the task).
        path: The file (``rms``, ``trajectory``, ``animation``) or folder (``mot``), relative
            to the report folder.
        folder: The report folder to write into, or None to return the files' bytes.
        outcome: The trial (``trajectory``, ``animation``, ``mot``).
        table, task, sides: The task's RMS table (``rms``).
        per_trial, marks: Its per-trial RMS and training-data marks per method (``rms``:
            :func:`rhubm_qp.evaluate.report.figures.rms_figure_data`).
        joint_names: The joints.
        options: Keyword arguments of the renderer (``animation``: fps, dpi, ...).
    """

    kind: Kind
    key: str
    path: str
    folder: str | None
    outcome: Any = None
    table: Any = None
    task: str = ""
    sides: str = ""
    joint_names: tuple[str, ...] = ()
    options: tuple[tuple[str, Any], ...] = ()
    per_trial: Any = None
    marks: Any = None


@dataclass(frozen=True)
class Rendered:
    """What a job wrote: paths relative to the report folder, their bytes when the job had no
    folder, and for ``mot`` the trial's series and Rajagopal counts
    (:class:`~rhubm_qp.evaluate.report.opensim_files.TrialMot`)."""

    key: str
    kind: Kind
    paths: tuple[str, ...]
    data: tuple[bytes, ...] | None = None
    series: tuple[str, ...] = ()
    counts: tuple[tuple[str, str, int, int], ...] = ()


def slim(outcome: Any) -> Any:
    """The outcome without what no figure or file draws (the per-frame weight components,
    most of its size), to send to a worker."""
    empty = np.zeros((0, 3, 10))
    return replace(outcome, methods=tuple(replace(m, weights=empty) for m in outcome.methods))


def run_render_job(job: RenderJob) -> list[Rendered]:
    """Render one job (module docstring)."""
    if job.folder is not None:
        return [_render(job, Path(job.folder))]
    with tempfile.TemporaryDirectory(prefix="rhubm-render-") as scratch:
        done = _render(job, Path(scratch))
        data = tuple((Path(scratch) / p).read_bytes() for p in done.paths)
    return [replace(done, data=data)]


def _render(job: RenderJob, root: Path) -> Rendered:
    target = root / job.path
    if job.kind == "mot":
        from rhubm_qp.evaluate.report.opensim_files import write_trial_mot

        written = write_trial_mot(job.outcome, target)
        paths = tuple(p.relative_to(root).as_posix() for p in written.paths)
        return Rendered(job.key, job.kind, paths, series=written.series, counts=written.counts)
    target.parent.mkdir(parents=True, exist_ok=True)
    if job.kind == "rms":
        from rhubm_qp.evaluate.report.figures import rms_table_figure

        rms_table_figure(
            job.table,
            job.joint_names,
            job.task,
            job.sides,
            target,
            per_trial=job.per_trial,
            marks=job.marks,
        )
    elif job.kind == "trajectory":
        from rhubm_qp.evaluate.report.figures import trajectory_figure

        trajectory_figure(job.outcome, job.joint_names, target)
    elif job.kind == "animation":
        from rhubm_qp.evaluate.report.animation import render_animation

        render_animation(job.outcome, target, **dict(job.options))
    else:  # pragma: no cover - the kinds are planned in this package
        raise ValueError(f"unknown render job {job.kind!r}")
    return Rendered(job.key, job.kind, (job.path,))


__all__ = ["COST_ORDER", "Kind", "RenderJob", "Rendered", "run_render_job", "slim"]
