"""The ``rhubm-qp`` command line: ``demo``, ``evaluate``, ``track``, ``animate``, ``measure``,
``crossval``, ``analyse``, ``fit``, ``predict``.

Exit status: 0 on success; 1 when some trials of an evaluation failed (they are listed in the
summary and on stderr; the others still ran and the report is written); 2 on bad input (a
clear message on stderr, and nothing written: every option, method and the report folder are
checked before any work).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rhubm_qp.cli_common import (
    PRIOR_HELP,
    add_cache_options,
    add_report_folder_options,
    add_trial_options,
    cache_from_args,
    measurement_modules,
)
from rhubm_qp.cli_common import check_writable as _check_writable
from rhubm_qp.cli_common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError


def _cmd_demo(args: argparse.Namespace) -> int:
    from rhubm_qp.demo import run_demo
    from rhubm_qp.evaluate import parse_methods
    from rhubm_qp.evaluate.run import check_methods
    from rhubm_qp.report import check_report_target

    check_methods(parse_methods(args.methods))  # before the sample is loaded
    check_report_target(Path(args.out), overwrite=args.overwrite)
    run_demo(Path(args.out), methods=args.methods, overwrite=args.overwrite)
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    """Validate everything, then evaluate, then write the report atomically.

    Exit status: 0 every trial evaluated; 1 some trials failed (the report is written and lists
    them); 2 bad input (nothing written: the message says what is wrong).
    """
    import time

    from rhubm_qp._parallel import Workers
    from rhubm_qp._validation import check_scheduler_address
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.evaluate.run import check_methods
    from rhubm_qp.report import check_report_target, write_report_atomically
    from rhubm_qp.report.writers import figure_policy

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    out = Path(args.out).absolute()
    if out.resolve() == folder.resolve() or folder.resolve().is_relative_to(out.resolve()):
        raise RhubmError(f"--out {args.out}: is DATA_DIR or holds it; choose a folder of its own")
    if args.scheduler is not None:
        check_scheduler_address(args.scheduler, RhubmError)
    # one start of the workers for the evaluation and the report, begun now: their imports
    # overlap this process's checks of the input
    with Workers(args.jobs, args.scheduler) as workers:
        workers.warm(measurement_modules(folder, cache_from_args(args)))
        from rhubm_qp.evaluate.priors import with_prior

        specs = with_prior(args.methods, args.prior)  # the options first, then the folder:
        check_methods(specs, args.tol_mm, args.tol_deg)  # nothing is written for a refused option
        figures: str | bool = args.figures
        if args.no_figures:  # the former flag keeps its meaning: no PNG figures, the rest as before
            print(
                "rhubm-qp: --no-figures is deprecated (it skips the PNG figures only); --figures "
                "none skips the figures, animations and OpenSim files",
                file=sys.stderr,
            )
            figures = False
        policy = dict(trajectory_figures=args.trajectory_figures, animations=args.animations)
        figure_policy(figures, **policy)  # a bad choice fails before the work
        check_report_target(out, overwrite=args.overwrite)  # before any work; creates nothing
        evaluation = evaluate(  # checks methods, tolerances, scheduler... before any trial
            folder,
            specs,
            participants=_csv_list(args.participants),
            tasks=_csv_list(args.tasks),
            sides=args.sides,
            workers=workers,
            jobs=args.jobs,
            progress=not args.quiet,
            tol_mm=args.tol_mm,
            tol_deg=args.tol_deg,
            limits=args.limits,
            min_reliable=args.min_reliable,
            schedules=args.schedules,
            cache=cache_from_args(args),
        )
        _print_notes(evaluation.outcomes)
        for outcome in evaluation.failed:
            first = (outcome.error or "").splitlines()[0]
            print(f"rhubm-qp: trial {outcome.key} failed: {first}", file=sys.stderr)
        if evaluation.failed and len(evaluation.failed) == len(evaluation.outcomes):
            if out.exists() and any(out.iterdir()):
                print(
                    f"rhubm-qp: every trial failed; the previous report in {args.out} is kept "
                    "unchanged",
                    file=sys.stderr,
                )
                return 1
        t0 = time.perf_counter()
        summary = write_report_atomically(
            evaluation,
            out,
            overwrite=args.overwrite,
            figures=figures,
            title=f"rhubm-qp evaluation of {folder.name} (limits: {args.limits})",
            workers=workers,
            progress=not args.quiet,
            **policy,
        )
    print(
        f"{len(evaluation.outcomes) - len(evaluation.failed)} trials evaluated "
        f"({','.join(evaluation.sides)}) in {evaluation.seconds:.1f} s, report in "
        f"{time.perf_counter() - t0:.1f} s, {len(evaluation.excluded)} left out of the means; "
        f"summary: {summary}"
    )
    return 1 if evaluation.failed else 0


def _print_notes(outcomes: Sequence[object]) -> None:
    """Each trial's notes on stderr, a note shared by several trials (a participant's) once."""
    trials: dict[str, list[str]] = {}
    for outcome in outcomes:
        for note in getattr(outcome, "notes", ()):
            trials.setdefault(note, []).append(str(getattr(outcome, "key", "")))
    for note, keys in trials.items():
        more = f" and {len(keys) - 1} more" if len(keys) > 1 else ""
        print(f"rhubm-qp: warning: trial {keys[0]}{more}: {note}", file=sys.stderr)


def _cmd_track(args: argparse.Namespace) -> int:
    import numpy as np

    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate import MethodSpec, evaluate_trial
    from rhubm_qp.evaluate.run import check_methods

    out = Path(args.out)  # checked before any work
    if out.is_dir():
        raise RhubmError(f"--out {out}: is a folder; expected a .mot or .csv file name")
    if out.exists() and not args.overwrite:
        raise RhubmError(f"--out {out}: the file exists; pass --overwrite to replace it")
    if out.suffix.lower() not in (".mot", ".csv"):
        raise RhubmError(f"--out {out}: expected a .mot or .csv file name")
    from rhubm_qp.evaluate.priors import with_prior

    spec = with_prior([MethodSpec.parse(args.method)], args.prior)[0]
    check_methods([spec], args.tol_mm, args.tol_deg)
    _check_writable_parent(out)
    dataset = open_dataset(Path(args.data_dir))
    trial = dataset.load(args.participant, args.task, args.trial, side=args.side)
    outcome = evaluate_trial(trial, [spec], tol_mm=args.tol_mm, tol_deg=args.tol_deg)
    result = outcome.methods[0]
    for note in outcome.notes:
        print(f"rhubm-qp: warning: {note}", file=sys.stderr)
    ok = np.all(np.isfinite(result.q), axis=1)
    partial = out.with_name(f".{out.name}.partial")
    if out.suffix.lower() == ".mot":  # Rajagopal coordinates, what they cannot show in the header
        from rhubm_qp.report.opensim_files import write_rajagopal_mot

        write_rajagopal_mot(partial, outcome.time[ok], result.q[ok], out.stem)
        unit = "Rajagopal coordinates [deg] (.mot, inDegrees=yes)"
    else:
        header = "time," + ",".join(trial.model.joint_names)
        data = np.column_stack([outcome.time[ok], result.q[ok]])
        np.savetxt(partial, data, delimiter=",", header=header, comments="", fmt="%.9g")
        unit = "model angles [rad] (.csv)"
    partial.replace(out)
    print(
        f"{trial.participant} {trial.task} #{trial.number} ({trial.side}) with {spec.label}: "
        f"{int(np.count_nonzero(~result.converged))} frames not converged; "
        f"mean RMS {np.nanmean(result.rms_deg):.2f} deg; {unit} written to {out}"
    )
    return 0


def _check_writable_parent(out: Path) -> None:
    import tempfile

    parent = out.absolute().parent
    try:
        if not parent.is_dir():
            raise NotADirectoryError(0, "not a folder")
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise RhubmError(f"--out {out}: cannot write there ({parent}: {exc.strerror})") from None


def _cmd_animate(args: argparse.Namespace) -> int:
    import numpy as np

    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate import evaluate_trial
    from rhubm_qp.evaluate.priors import with_prior
    from rhubm_qp.evaluate.run import check_methods
    from rhubm_qp.report.animation import VIEW_TITLES, check_video_options, render_animation

    out = Path(args.out)  # every option checked before any work
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise RhubmError(f"--out {out}: expected a .mp4 or .gif file name")
    if out.is_dir():
        raise RhubmError(f"--out {out}: is a folder; expected a .mp4 or .gif file name")
    if out.exists() and not args.overwrite:
        raise RhubmError(f"--out {out}: the file exists; pass --overwrite to replace it")
    _check_writable(out.parent)
    specs = with_prior(args.methods, args.prior)
    check_methods(specs, args.tol_mm, args.tol_deg)
    check_video_options(args.fps, args.dpi)
    views = tuple(_csv_list(args.views) or ("front", "side"))
    if len(views) != 2 or any(v not in VIEW_TITLES for v in views):
        raise RhubmError(f"--views: expected two of {sorted(VIEW_TITLES)}, got {list(views)}")
    dataset = open_dataset(Path(args.data_dir))
    trial = dataset.load(args.participant, args.task, args.trial, side=args.side)
    outcome = evaluate_trial(trial, specs, tol_mm=args.tol_mm, tol_deg=args.tol_deg)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")  # a whole video or none
    try:
        render_animation(outcome, partial, fps=args.fps, dpi=args.dpi, views=views)
        partial.replace(out)
    finally:
        partial.unlink(missing_ok=True)
    errors = ", ".join(f"{m.label} {np.nanmean(m.rms_deg):.2f}" for m in outcome.methods)
    print(
        f"{trial.participant} {trial.task} #{trial.number}: mean RMS per joint [deg] {errors}; "
        f"animation written to {out}"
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
    demo.add_argument("--overwrite", action="store_true", help="replace a previous report in --out")
    demo.set_defaults(func=_cmd_demo)

    ev = sub.add_parser(
        "evaluate",
        help="evaluate methods against the measured motion of a data set",
        description="Track every trial of DATA_DIR (a UE-ADL-style folder, or a folder of .mot "
        "files with subjects.csv), both arms unless --sides says otherwise, with each method "
        "and write rms.csv, frames.csv, fit.csv, summary.md, .mot files and figures to OUT.",
    )
    ev.add_argument("data_dir", metavar="DATA_DIR")
    add_report_folder_options(ev)
    ev.add_argument(
        "--methods",
        default="ln,wln_cwm,qp_cwm",
        help="comma-separated: ln, wln, wln_cwm, qp, qp_wln, qp_cwm, qp_human, wln_human, "
        "lookup, or a recipe of yours as module.path:function (importable: on PYTHONPATH); "
        "options after a colon, semicolon-separated, e.g. qp_cwm:solver=osqp;A=2 or "
        "mypkg.mod:recipe:clearance=0.1 (default: %(default)s)",
    )
    ev.add_argument("--prior", metavar="PRIOR", help=PRIOR_HELP)
    add_trial_options(ev)
    ev.add_argument(
        "--min-reliable",
        type=float,
        default=0.8,
        help="least share of reliable measured frames for a trial to count in the means "
        "(default: %(default)s); the others are kept in rms.csv with included=0",
    )
    ev.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    ev.add_argument("--scheduler", help="dask.distributed scheduler address (overrides --jobs)")
    ev.add_argument("--tol-mm", type=float, default=1.0, help="position tolerance [mm], in (0, 50]")
    ev.add_argument(
        "--tol-deg", type=float, default=1.0, help="orientation tolerance [deg], in (0, 45]"
    )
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
    ev.add_argument(
        "--figures",
        choices=("none", "summary", "all"),
        default="summary",
        help="what the report draws besides its tables: none; summary (default): the RMS "
        "figure of each task, the measured-vs-predicted figure of its first trial and the "
        "OpenSim files (model_*.osim, mot/) of every trial; all: also the figure and the "
        "stick-figure animation of every trial (about 2 s per trial)",
    )
    ev.add_argument(
        "--no-figures",
        action="store_true",
        help="deprecated: skip the PNG figures only (use --figures none)",
    )
    ev.add_argument(
        "--trajectory-figures",
        choices=("first", "all", "none"),
        default=None,
        help="measured-vs-predicted figures: first trial per task, all, none (default: as "
        "--figures says)",
    )
    ev.add_argument(
        "--animations",
        choices=("first", "all", "none"),
        default=None,
        help="stick-figure videos: first trial per task, all, none (default: as --figures "
        "says: none at summary, all at all)",
    )
    add_cache_options(ev)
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
    tr.add_argument("--side", choices=("R", "L"), default="R", help="arm (default: %(default)s)")
    tr.add_argument(
        "--method",
        default="wln_cwm",
        help="a method name or module.path:function, with options after a colon "
        "(default: %(default)s)",
    )
    tr.add_argument("--out", required=True, help="output file (.mot or .csv)")
    tr.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    tr.add_argument("--prior", metavar="PRIOR", help=PRIOR_HELP)
    tr.add_argument("--tol-mm", type=float, default=1.0)
    tr.add_argument("--tol-deg", type=float, default=1.0)
    tr.set_defaults(func=_cmd_track)

    an = sub.add_parser(
        "animate",
        help="a video (MP4 or GIF) of one trial: measured and predicted arms as stick figures",
        description="Track one trial of DATA_DIR with each method and write a short video of "
        "the measured arm (black) and each method's arm (colours) as stick figures from two "
        "views, with the time and each method's per-frame joint error. MP4 (H.264, plays in "
        "a browser) or GIF by the suffix of --out.",
    )
    an.add_argument("data_dir", metavar="DATA_DIR")
    an.add_argument("--participant", required=True)
    an.add_argument("--task", required=True)
    an.add_argument("--trial", type=int, default=1)
    an.add_argument("--side", choices=("R", "L"), default="R", help="arm (default: R)")
    an.add_argument("--methods", default="ln,wln_cwm,qp_cwm", help="default: %(default)s")
    an.add_argument("--out", required=True, help="output file (.mp4 or .gif)")
    an.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    an.add_argument("--prior", metavar="PRIOR", help=PRIOR_HELP)
    an.add_argument("--fps", type=float, default=20.0, help="video frame rate (default 20)")
    an.add_argument("--dpi", type=float, default=100.0, help="100: 960x544 pixels (default)")
    an.add_argument(
        "--views", default="front,side", help="two of front, side, top (default: %(default)s)"
    )
    an.add_argument("--tol-mm", type=float, default=1.0)
    an.add_argument("--tol-deg", type=float, default=1.0)
    an.set_defaults(func=_cmd_animate)

    from rhubm_qp.cli_analyses import add_analysis_commands
    from rhubm_qp.cli_crossval import add_crossval_command
    from rhubm_qp.cli_fit import add_fit_command
    from rhubm_qp.cli_measure import add_measure_command
    from rhubm_qp.cli_predict import add_predict_command

    add_measure_command(sub)
    add_analysis_commands(sub)
    add_crossval_command(sub)
    add_fit_command(sub)
    add_predict_command(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rhubm-qp`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # recorded by fit in its file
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
