"""The ``rhubm-qp`` command line: ``demo``, ``evaluate``, ``track``, ``crossval``, ``analyse``.

Exit status: 0 on success, 2 on bad input (a clear message on stderr), 1 when some trials of
an evaluation failed (they are listed in the summary; the others still ran).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rhubm_qp.exceptions import RhubmError

if TYPE_CHECKING:
    from rhubm_qp.analysis.schedule_learning import DominanceSettings
    from rhubm_qp.analysis.trial_phases import PhaseTrial


def _csv_list(text: str | None) -> list[str] | None:
    return None if text is None else [t.strip() for t in text.split(",") if t.strip()]


def _check_writable(folder: Path) -> None:
    """Fail before the work, not after it, when the report cannot be written."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".rhubm-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise RhubmError(f"--out {folder}: cannot write there ({exc.strerror or exc})") from None


def _cmd_demo(args: argparse.Namespace) -> int:
    from rhubm_qp.demo import run_demo

    _check_writable(Path(args.out))
    run_demo(Path(args.out), methods=args.methods)
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.report import write_report

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    _check_writable(Path(args.out))
    evaluation = evaluate(
        folder,
        args.methods,
        participants=_csv_list(args.participants),
        tasks=_csv_list(args.tasks),
        jobs=args.jobs,
        scheduler=args.scheduler,
        progress=not args.quiet,
        tol_mm=args.tol_mm,
        tol_deg=args.tol_deg,
        limits=args.limits,
        schedules=args.schedules,
    )
    summary = write_report(
        evaluation,
        Path(args.out),
        figures=not args.no_figures,
        trajectory_figures=args.trajectory_figures,
        title=f"rhubm-qp evaluation of {folder.name} (limits: {args.limits})",
    )
    print(
        f"{len(evaluation.outcomes) - len(evaluation.failed)} trials evaluated in "
        f"{evaluation.seconds:.1f} s; summary: {summary}"
    )
    for outcome in evaluation.failed:
        first = (outcome.error or "").splitlines()[0]
        print(f"rhubm-qp: trial {outcome.key} failed: {first}", file=sys.stderr)
    return 1 if evaluation.failed else 0


def _settings(args: argparse.Namespace, rule: str) -> DominanceSettings:
    from rhubm_qp.analysis.schedule_learning import DominanceSettings

    return DominanceSettings(alpha=args.alpha, rule=rule)  # type: ignore[arg-type]


def _rules(text: str) -> list[str]:
    rules = _csv_list(text) or []
    for rule in rules:
        if rule not in ("all_others", "mean_pairwise"):
            raise RhubmError(f"--rule: expected all_others or mean_pairwise, got {rule!r}")
    if not rules:
        raise RhubmError("--rule: expected all_others or mean_pairwise")
    return rules


def _phase_trials(args: argparse.Namespace, cache: str | None = None) -> list[PhaseTrial]:
    from rhubm_qp.analysis.trial_phases import collect_phase_trials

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

    from rhubm_qp.analysis.schedule_learning import task_dominance
    from rhubm_qp.exceptions import AnalysisError
    from rhubm_qp.report.dominance_report import write_dominance_report

    t0 = time.perf_counter()
    out = Path(args.out)
    _check_writable(out)
    trials = _phase_trials(args)
    settings = _settings(args, _rules(args.rule)[0])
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

    from rhubm_qp.analysis import criterion_series, null_space_configurations
    from rhubm_qp.analysis.trial_phases import task_payload
    from rhubm_qp.criteria import CriterionContext
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.report.nullspace_report import write_nullspace_report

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

    from rhubm_qp._parallel import run_in_parallel
    from rhubm_qp.analysis.self_motion_survey import SurveyJob, run_survey_job
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.report.nullspace_report import write_extrema_report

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


def _cmd_crossval(args: argparse.Namespace) -> int:
    import tempfile

    with tempfile.TemporaryDirectory(prefix="rhubm-trials-") as cache:
        return _crossval(args, cache)


def _crossval(args: argparse.Namespace, cache: str) -> int:
    from rhubm_qp.evaluate.crossval import crossval
    from rhubm_qp.report.crossval_report import write_crossval_report

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    out = Path(args.out)
    _check_writable(out)
    from rhubm_qp.evaluate import parse_methods

    parse_methods(args.methods)  # fail on a bad method before collecting anything
    from rhubm_qp.evaluate.learned_schedules import ScheduleLearner

    learner = None
    train: Callable[[Any], Any]
    if args.learn == "schedules":
        rules = _rules(args.rule)
        learner = ScheduleLearner(
            _phase_trials(args, cache),
            out / "folds",
            args.methods,
            {rule: _settings(args, rule) for rule in rules},
        )
        train = learner
    else:
        methods = str(args.methods)

        def train(fold: Any) -> str:
            return methods

    result = crossval(
        folder,
        train,
        participants=_csv_list(args.participants),
        tasks=_csv_list(args.tasks),
        jobs=args.jobs,
        progress=not args.quiet,
        tol_mm=args.tol_mm,
        tol_deg=args.tol_deg,
        limits=args.limits,
        schedules=args.schedules,
        cache=cache,
    )
    notes = [n for fold in (learner.notes.values() if learner else []) for n in fold]
    path = write_crossval_report(
        result, out, f"rhubm-qp cross-validation of {folder.name} (learn: {args.learn})", notes
    )
    ev = result.evaluation
    print(
        f"{len(ev.outcomes) - len(ev.failed)} held-out trials in {len(result.folds)} folds "
        f"(training {result.seconds_training:.1f} s, tracking {ev.seconds:.1f} s); "
        f"summary: {path}"
    )
    return 1 if ev.failed else 0


def _cmd_track(args: argparse.Namespace) -> int:
    import numpy as np

    from rhubm_qp.conventions import OPENSIM_NAMES, to_opensim_array
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate import MethodSpec, evaluate_trial
    from rhubm_qp.io import write_mot

    dataset = open_dataset(Path(args.data_dir))
    trial = dataset.load(args.participant, args.task, args.trial)
    spec = MethodSpec.parse(args.method)
    outcome = evaluate_trial(trial, [spec], tol_mm=args.tol_mm, tol_deg=args.tol_deg)
    result = outcome.methods[0]
    out = Path(args.out)
    _check_writable(out.parent)
    ok = np.all(np.isfinite(result.q), axis=1)
    if out.suffix == ".mot":
        write_mot(out, outcome.time[ok], to_opensim_array(result.q[ok]), list(OPENSIM_NAMES))
    else:
        header = "time," + ",".join(trial.model.joint_names)
        data = np.column_stack([outcome.time[ok], result.q[ok]])
        np.savetxt(out, data, delimiter=",", header=header, comments="", fmt="%.9g")
    print(
        f"{trial.participant} {trial.task} #{trial.number} with {spec.label}: "
        f"{int(np.count_nonzero(~result.converged))} frames not converged; "
        f"mean RMS {np.nanmean(result.rms_deg):.2f} deg; angles [rad] written to {out}"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rhubm-qp",
        description="Human-like arm motion: LN, WLN and QP inverse kinematics against motion "
        "capture.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="run the bundled real sample end to end and write a report folder",
        description="Run the bundled UE ADL sample (participant ADL003: static, forward reach, "
        "drink) end to end: markers -> measured angles -> LN, WLN_CWM and QP tracking -> report.",
    )
    demo.add_argument("--out", default="rhubm_report", help="report folder (default: %(default)s)")
    demo.add_argument("--methods", default="ln,wln_cwm,qp_cwm", help="default: %(default)s")
    demo.set_defaults(func=_cmd_demo)

    ev = sub.add_parser(
        "evaluate",
        help="evaluate methods against the measured motion of a data set",
        description="Track every trial of DATA_DIR (a UE-ADL-style folder, or a folder of .mot "
        "files with subjects.csv) with each method and write rms.csv, frames.csv, fit.csv, "
        "summary.md, .mot files and figures to OUT.",
    )
    ev.add_argument("data_dir", metavar="DATA_DIR")
    ev.add_argument("--out", required=True, help="report folder")
    ev.add_argument(
        "--methods",
        default="ln,wln_cwm,qp_cwm",
        help="comma-separated: ln, wln, wln_cwm, qp, qp_wln, qp_cwm; options after "
        "a colon, e.g. qp_cwm:solver=osqp;A=2 (default: %(default)s)",
    )
    ev.add_argument("--participants", help="comma-separated participant ids (default: all)")
    ev.add_argument(
        "--tasks",
        help="comma-separated tasks: reach_across, comb_hair, drink, forward_reach (default: all)",
    )
    ev.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    ev.add_argument("--scheduler", help="dask.distributed scheduler address (overrides --jobs)")
    ev.add_argument("--tol-mm", type=float, default=1.0, help="position tolerance [mm]")
    ev.add_argument("--tol-deg", type=float, default=1.0, help="orientation tolerance [deg]")
    ev.add_argument(
        "--limits",
        choices=("table", "subject"),
        default="table",
        help="joint limits: the dissertation's Table 3.8 (default), or those widened to each "
        "person's extremes in their other trials (+5 deg)",
    )
    ev.add_argument(
        "--schedules",
        metavar="DIR",
        help="folder of <task>.toml phase schedules to use instead of the shipped ones, e.g. "
        "the learned OUT/schedules of 'analyse dominance' (a method's own schedules=DIR "
        "option overrides it)",
    )
    ev.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ev.add_argument(
        "--trajectory-figures",
        choices=("first", "all", "none"),
        default="first",
        help="measured-vs-predicted figures: first trial per task, all, none",
    )
    ev.add_argument("--quiet", action="store_true", help="no progress bar")
    ev.set_defaults(func=_cmd_evaluate)

    tr = sub.add_parser(
        "track",
        help="track one trial with one method; angles out as .mot or CSV",
        description="Track one trial of DATA_DIR with one method and write the predicted angles "
        "(.mot: OpenSim Rajagopal coordinates in degrees; otherwise CSV of model angles [rad]).",
    )
    tr.add_argument("data_dir", metavar="DATA_DIR")
    tr.add_argument("--participant", required=True)
    tr.add_argument("--task", required=True)
    tr.add_argument("--trial", type=int, default=1)
    tr.add_argument("--method", default="wln_cwm")
    tr.add_argument("--out", required=True, help="output file (.mot or .csv)")
    tr.add_argument("--tol-mm", type=float, default=1.0)
    tr.add_argument("--tol-deg", type=float, default=1.0)
    tr.set_defaults(func=_cmd_track)

    cv = sub.add_parser(
        "crossval",
        help="leave-one-participant-out cross-validation of what is learned from data",
        description="Leave-one-participant-out: for each participant, learn on the others "
        "(--learn schedules: the chapter-5 analysis gives each fold its phase schedules), "
        "track the held-out participant, and write OUT/rms.csv (the evaluate columns plus "
        "fold) and OUT/crossval.md (per task: 7-arm-joint mean RMS per method, paired "
        "differences over participants, the winner).",
    )
    cv.add_argument("data_dir", metavar="DATA_DIR")
    cv.add_argument("--out", required=True, help="report folder")
    cv.add_argument("--methods", default="wln_cwm", help="as evaluate (default: %(default)s)")
    cv.add_argument(
        "--learn",
        choices=("none", "schedules"),
        default="schedules",
        help="what each fold learns: schedules (each method also runs as <method>+learned "
        "with the fold's learned schedules) or none (default: %(default)s)",
    )
    cv.add_argument(
        "--rule",
        default="mean_pairwise",
        help="dominance rule(s) of the learned schedules, comma-separated: mean_pairwise, "
        "all_others (several: one +learned[rule] variant each; default: %(default)s)",
    )
    cv.add_argument("--alpha", type=float, default=0.05, help="SPM alpha per test")
    cv.add_argument("--participants", help="comma-separated participant ids (default: all)")
    cv.add_argument("--tasks", help="comma-separated tasks (default: all)")
    cv.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    cv.add_argument("--tol-mm", type=float, default=1.0)
    cv.add_argument("--tol-deg", type=float, default=1.0)
    cv.add_argument("--limits", choices=("table", "subject"), default="table")
    cv.add_argument("--schedules", metavar="DIR", help="as evaluate --schedules")
    cv.add_argument("--quiet", action="store_true", help="no progress bar")
    cv.set_defaults(func=_cmd_crossval)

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
    dom.add_argument("--participants", help="comma-separated participant ids (default: all)")
    dom.add_argument("--tasks", help="comma-separated tasks (default: all)")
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
    ex.add_argument("--participants", help="comma-separated participant ids (default: all)")
    ex.add_argument("--tasks", help="comma-separated tasks (default: all)")
    ex.add_argument("--samples", type=int, default=10, help="frames per trial (default: 10)")
    ex.add_argument("--steps", type=int, default=8, help="configurations each side (default: 8)")
    ex.add_argument("--spacing", type=float, default=0.05, help="path between configurations [rad]")
    ex.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    ex.add_argument("--quiet", action="store_true", help="no progress bar")
    ex.set_defaults(func=_cmd_analyse_extrema)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rhubm-qp`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except RhubmError as exc:
        print(f"rhubm-qp: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file the command reads or writes, named by the OS
        print(f"rhubm-qp: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rhubm-qp: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
