"""The ``rhubm-qp evaluate`` command: every trial of a data set with each method, and the
report folder (exit status 0; 1 when some trials failed; 2 on bad input)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rhubm_qp.cli.common import (
    PRIOR_HELP,
    PROTOCOL_HELP,
    add_cache_options,
    add_personalise_option,
    add_report_folder_options,
    add_trial_options,
    angle_folder,
    cache_from_args,
    measurement_modules,
)
from rhubm_qp.cli.common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError

#: The report title's words for ``--limits``.
LIMITS_TITLE = {
    "table": "joint limits of the baselines: Table 3.8 of Trivedi's dissertation",
    "subject": "joint limits of the baselines: Table 3.8 widened to each participant's trials",
}


def _cmd_evaluate(args: argparse.Namespace) -> int:
    """Validate everything, then evaluate, then write the report atomically.

    Exit status: 0 every trial evaluated; 1 some trials failed (the report is written and lists
    them); 2 bad input (nothing written: the message says what is wrong).
    """
    import time

    from rhubm_qp._plumbing.parallel import Workers
    from rhubm_qp.body.validation import check_scheduler_address
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.evaluate.report import check_report_target, write_report_atomically
    from rhubm_qp.evaluate.report.writers import figure_policy
    from rhubm_qp.evaluate.run import check_methods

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
        cache = cache_from_args(args)
        workers.warm(measurement_modules(folder, cache), measured=not angle_folder(folder))
        from rhubm_qp.evaluate.priors import with_prior
        from rhubm_qp.evaluate.protocols import with_protocols

        specs = with_prior(args.methods, args.prior)  # the options first, then the folder:
        prior = None if args.prior is None else str(Path(args.prior).expanduser().absolute())
        specs = with_protocols(specs, args.protocol, prior=prior)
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
            personalise=args.personalise,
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
            title=f"rhubm-qp evaluation of {folder.name} ({LIMITS_TITLE[args.limits]})",
            workers=workers,
            started=getattr(args, "started", None),
            progress=not args.quiet,
            **policy,
        )
    done = len(evaluation.outcomes) - len(evaluation.failed)
    wall = time.perf_counter() - getattr(args, "started", t0)
    print(
        f"{done} {'trial' if done == 1 else 'trials'} evaluated ({','.join(evaluation.sides)}) "
        f"in {wall:.1f} s wall from the command's start (tracking {evaluation.seconds:.1f} s, "
        f"report {time.perf_counter() - t0:.1f} s), {len(evaluation.excluded)} left out of "
        f"the means; summary: {Path(args.out) / summary.name}"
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


def add_evaluate_command(sub: Any) -> None:
    """Add ``rhubm-qp evaluate`` to the subcommands ``sub``."""
    ev = sub.add_parser(
        "evaluate",
        help="evaluate methods against the measured motion of a data set",
        description="Track every trial of DATA_DIR (a UE-ADL-style folder, a lab folder: "
        "markerset.toml, participants.csv, <p>/<p>_<task>_<side>_<n>.trc|.c3d, or a folder of .mot "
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
    ev.add_argument("--protocol", default="measured", help=PROTOCOL_HELP)
    add_personalise_option(ev)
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
