"""The ``rhubm-qp`` commands of the analyses: ``analyse dominance | nullspace | extrema``;
:func:`add_analysis_commands` adds them to the parser of :mod:`rhubm_qp.cli` (``crossval`` is
:mod:`rhubm_qp.cli.crossval`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rhubm_qp.cli.common import add_trial_options
from rhubm_qp.cli.common import check_writable as _check_writable
from rhubm_qp.cli.common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError

if TYPE_CHECKING:
    from rhubm_qp.evaluate.analysis.schedule_learning import DominanceSettings
    from rhubm_qp.evaluate.analysis.trial_phases import PhaseTrial


def settings_from_args(args: argparse.Namespace, rule: str) -> DominanceSettings:
    from rhubm_qp.evaluate.analysis.schedule_learning import DominanceSettings

    return DominanceSettings(alpha=args.alpha, rule=rule)  # type: ignore[arg-type]


def parse_rules(text: str) -> list[str]:
    rules = _csv_list(text) or []
    for rule in rules:
        if rule not in ("all_others", "mean_pairwise"):
            raise RhubmError(f"--rule: expected all_others or mean_pairwise, got {rule!r}")
    if not rules:
        raise RhubmError("--rule: expected all_others or mean_pairwise")
    return rules


def phase_trials_from_args(args: argparse.Namespace, cache: str | None = None) -> list[PhaseTrial]:
    from rhubm_qp.evaluate.analysis.trial_phases import collect_phase_trials

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    return collect_phase_trials(
        folder,
        participants=_csv_list(args.participants),
        tasks=_csv_list(args.tasks),
        jobs=args.jobs,
        progress=not args.quiet,
        cache=cache,
    )


def _cmd_analyse_dominance(args: argparse.Namespace) -> int:
    import time

    from rhubm_qp.evaluate.analysis.schedule_learning import task_dominance
    from rhubm_qp.evaluate.report.dominance_report import write_dominance_report
    from rhubm_qp.exceptions import AnalysisError

    t0 = time.perf_counter()
    out = Path(args.out)
    _check_writable(out)
    settings = settings_from_args(
        args, parse_rules(args.rule)[0]
    )  # bad options fail before the work
    trials = phase_trials_from_args(args)
    results, errors = {}, {}
    for task in dict.fromkeys(t.task for t in trials):
        try:
            results[task] = task_dominance(trials, task, settings=settings)
        except AnalysisError as exc:
            errors[task] = str(exc)
    summary = write_dominance_report(
        trials,
        results,
        out,
        errors=errors,
        figures=not args.no_figures,
    )
    fell = sum(1 for t in trials if t.segmentation is not None and t.segmentation.fallback)
    failed = sum(1 for t in trials if not t.ok)
    print(
        f"{len(trials)} trials ({fell} with fallback phases, {failed} failed), "
        f"{len(results)} tasks analysed in {time.perf_counter() - t0:.1f} s; "
        f"summary: {summary}; schedules: {out / 'schedules'}"
    )
    for task, message in errors.items():
        print(f"rhubm-qp: task {task} not analysed: {message}", file=sys.stderr)
    return 1 if errors or failed else 0


def _cmd_analyse_nullspace(args: argparse.Namespace) -> int:
    import numpy as np

    from rhubm_qp.criteria import CriterionContext
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate.analysis import criterion_series, null_space_configurations
    from rhubm_qp.evaluate.analysis.trial_phases import task_payload
    from rhubm_qp.evaluate.report.nullspace_report import write_nullspace_report

    out = Path(args.out)
    _check_writable(out)
    trial = open_dataset(Path(args.data_dir)).load(args.participant, args.task, args.trial)
    n = len(trial.q)
    if not 0 <= args.frame < n:
        raise RhubmError(
            f"--frame {args.frame}: {trial.participant} {trial.task} #{trial.number} has frames "
            f"0..{n - 1}"
        )
    if trial.flags[args.frame]:
        raise RhubmError(
            f"--frame {args.frame}: the marker pipeline flagged this frame of "
            f"{trial.participant} {trial.task} #{trial.number} as unreliable; pick another"
        )
    payload = task_payload(trial.task)
    rate = 1.0 / float(np.median(np.diff(trial.time)))
    series = criterion_series(trial.model, trial.q, (), payload=payload, rate=rate)
    k = args.frame
    direction = np.hstack([series.linear_velocity[k], series.angular_velocity[k]])
    configs = null_space_configurations(
        trial.model,
        trial.q[k],
        CriterionContext(direction=direction, payload=payload),
        direction=args.direction,
        before=args.before,
        after=args.after,
        spacing=args.spacing,
    )
    title = (
        f"{trial.participant} {trial.task} #{trial.number}, frame {k} "
        f"(t = {trial.time[k] - trial.time[0]:.2f} s): criteria along the self-motion"
    )
    path = write_nullspace_report(configs, trial.model, out, title, figures=not args.no_figures)
    print(f"{len(configs.labels)} configurations; table: {path}")
    for message in configs.messages:
        print(f"rhubm-qp: {message}", file=sys.stderr)
    return 0


def _cmd_analyse_extrema(args: argparse.Namespace) -> int:
    import time

    from rhubm_qp._plumbing.parallel import run_in_parallel
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate.analysis.self_motion_survey import SurveyJob, run_survey_job
    from rhubm_qp.evaluate.report.nullspace_report import write_extrema_report

    t0 = time.perf_counter()
    folder = Path(args.data_dir)
    out = Path(args.out)
    _check_writable(out)
    if args.jobs < 1:
        raise RhubmError(f"--jobs: expected an integer >= 1, got {args.jobs}")
    tasks = _csv_list(args.tasks)
    dataset = open_dataset(folder)
    files = dataset.trial_files(_csv_list(args.participants), tasks)
    people = list(dict.fromkeys(f.participant for f in files))
    if not people:
        raise RhubmError(f"no trial in {folder} matches")
    jobs = [
        SurveyJob(
            str(folder),
            p,
            None if tasks is None else tuple(tasks),
            args.samples,
            args.spacing,
            args.steps,
        )
        for p in people
    ]
    results = run_in_parallel(
        run_survey_job, jobs, len(files), args.jobs, None, not args.quiet, "extrema"
    )
    paths = [p for r in results for p in r.paths]
    errors = [f"{r.key}: {r.error}" for r in results if r.error]
    path = write_extrema_report(
        paths, out, f"Measured postures along their self-motion ({folder.name})", errors
    )
    print(f"{len(paths)} frames surveyed in {time.perf_counter() - t0:.1f} s; summary: {path}")
    return 1 if errors else 0


def add_analysis_commands(sub: Any) -> None:
    """Add ``analyse`` to the sub-command parsers ``sub``."""
    an = sub.add_parser(
        "analyse",
        help="the dissertation's analyses on measured data (chapters 4 and 5)",
        description="dominance: criteria dominance per phase by SPM (chapter 5) and learned "
        "schedules; nullspace: the criteria along the self-motion of a measured posture "
        "(chapter 4).",
    )
    asub = an.add_subparsers(dest="analysis", required=True)
    dom = asub.add_parser(
        "dominance",
        help="phases from the motion, SPM dominance per phase, learned schedules",
        description="Find every trial's phases in its hand motion, compute the seven criteria "
        "along the measured angles, normalise them, time-normalise each phase and compare them "
        "with SPM paired t-tests over participants (spm1d). Writes OUT/dominance.csv "
        "(task,phase,criterion,score,dominant), OUT/phases.csv, OUT/dominance.md, "
        "OUT/schedules/<task>.toml and OUT/figures/.",
    )
    dom.add_argument("data_dir", metavar="DATA_DIR")
    dom.add_argument("--out", required=True, help="output folder")
    add_trial_options(dom, sides=False)
    dom.add_argument("--alpha", type=float, default=0.05, help="SPM alpha per test")
    dom.add_argument(
        "--rule",
        default="mean_pairwise",
        help="dominance rule: mean_pairwise (mean over the other criteria of the fraction of "
        "the phase where it is significantly higher) or all_others (the fraction where it is "
        "significantly higher than every other) (default: %(default)s)",
    )
    dom.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    dom.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    dom.add_argument("--quiet", action="store_true", help="no progress bar")
    dom.set_defaults(func=_cmd_analyse_dominance)

    ns = asub.add_parser(
        "nullspace",
        help="the criteria along the self-motion of one measured posture (Tables 4.1-4.4)",
        description="Hold the measured hand pose of one frame and move the arm through its null "
        "space to either side (A, B | N | C, D, E); write OUT/nullspace.csv and .md (the seven "
        "criteria at each configuration), OUT/configurations.csv and "
        "OUT/arm_configurations.png (stick figures, two views).",
    )
    ns.add_argument("data_dir", metavar="DATA_DIR")
    ns.add_argument("--participant", required=True)
    ns.add_argument("--task", required=True)
    ns.add_argument("--trial", type=int, default=1)
    ns.add_argument("--frame", type=int, required=True, help="0-based frame of the trial")
    ns.add_argument("--out", required=True, help="output folder")
    ns.add_argument(
        "--direction",
        choices=("swivel", "null"),
        default="swivel",
        help="swivel: the arm turns about the shoulder-wrist line, torso held; null: the "
        "10-joint null space (default: %(default)s)",
    )
    ns.add_argument("--before", type=int, default=2, help="configurations on the A, B side")
    ns.add_argument("--after", type=int, default=3, help="configurations on the C, D, E side")
    ns.add_argument(
        "--spacing", type=float, default=0.15, help="joint-space path between them [rad]"
    )
    ns.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    ns.set_defaults(func=_cmd_analyse_nullspace)

    ex = asub.add_parser(
        "extrema",
        help="is the measured posture at an extremum of a criterion along its self-motion?",
        description="For frames sampled over every trial's movement, hold the hand pose, swivel "
        "the arm to either side and test whether the measured posture is a local maximum or "
        "minimum of each criterion, against the other configurations of the same paths. "
        "Writes OUT/extrema.csv and OUT/extrema.md.",
    )
    ex.add_argument("data_dir", metavar="DATA_DIR")
    ex.add_argument("--out", required=True, help="output folder")
    add_trial_options(ex, sides=False)
    ex.add_argument("--samples", type=int, default=10, help="frames per trial (default: 10)")
    ex.add_argument("--steps", type=int, default=8, help="configurations each side (default: 8)")
    ex.add_argument("--spacing", type=float, default=0.05, help="path between configurations [rad]")
    ex.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    ex.add_argument("--quiet", action="store_true", help="no progress bar")
    ex.set_defaults(func=_cmd_analyse_extrema)
