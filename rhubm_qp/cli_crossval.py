"""The ``rhubm-qp crossval`` command: leave-one-participant-out cross-validation
(:mod:`rhubm_qp.evaluate.crossval`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rhubm_qp.cli_analyses import parse_rules, phase_trials_from_args, settings_from_args
from rhubm_qp.cli_common import check_writable as _check_writable
from rhubm_qp.cli_common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError


def _cmd_crossval(args: argparse.Namespace) -> int:
    import tempfile

    from rhubm_qp._trial_cache import resolve_cache

    cache = resolve_cache(None)  # the user's measured-trial cache, unless it is off
    if cache is not None:
        return _crossval(args, cache)
    with tempfile.TemporaryDirectory(prefix="rhubm-trials-") as folder:  # both passes share it
        return _crossval(args, folder)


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
        rules = parse_rules(args.rule)
        learner = ScheduleLearner(
            phase_trials_from_args(args, cache),
            out / "folds",
            args.methods,
            {rule: settings_from_args(args, rule) for rule in rules},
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


def add_crossval_command(sub: Any) -> None:
    """Add ``crossval`` to the sub-command parsers ``sub``."""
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
