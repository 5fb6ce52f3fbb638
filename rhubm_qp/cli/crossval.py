"""The ``rhubm-qp crossval`` command: leave-one-participant-out cross-validation
(:mod:`rhubm_qp.evaluate.crossval`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rhubm_qp.cli.analyses import parse_rules, phase_trials_from_args, settings_from_args
from rhubm_qp.cli.common import (
    PROTOCOL_HELP,
    add_cache_options,
    add_report_folder_options,
    add_trial_options,
    cache_from_args,
)
from rhubm_qp.cli.common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError


def _cmd_crossval(args: argparse.Namespace) -> int:
    import tempfile

    from rhubm_qp.datasets.trial_cache import resolve_cache

    cache = resolve_cache(cache_from_args(args))  # the measured-trial cache, unless it is off
    if cache is not None:
        return _crossval(args, cache)
    with tempfile.TemporaryDirectory(prefix="rhubm-trials-") as folder:  # both passes share it
        return _crossval(args, folder)


def _crossval(args: argparse.Namespace, cache: str) -> int:
    """Check everything, then learn and track into a folder beside ``--out`` that is moved into
    place when the report is complete (:func:`rhubm_qp.evaluate.report.atomic_folder`)."""
    from rhubm_qp.evaluate.learned_priors import DEFAULT_METHODS
    from rhubm_qp.evaluate.priors import with_prior
    from rhubm_qp.evaluate.protocols import parse_protocols
    from rhubm_qp.evaluate.report import check_report_target
    from rhubm_qp.evaluate.report.atomic import atomic_folder
    from rhubm_qp.evaluate.run import check_methods

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    if args.fold_priors is not None and (args.learn != "none" or args.prior is not None):
        raise RhubmError("--fold-priors DIR: only with --learn none and without --prior")
    out = Path(args.out).absolute()
    if args.methods is None:
        args.methods = "wln_cwm" if args.learn == "schedules" else DEFAULT_METHODS
    # fail on a bad method, option, tolerance, prior file or schedules folder before
    # collecting anything (the folds' priors replace the shipped one the check builds with)
    checked = with_prior(args.methods, args.prior if args.learn == "none" else None)
    check_methods(checked, args.tol_mm, args.tol_deg, jobs=args.jobs, schedules=args.schedules)
    parse_protocols(args.protocol)  # a bad protocol fails before the training
    check_report_target(out, overwrite=args.overwrite)  # creates nothing
    from rhubm_qp._plumbing.parallel import Workers

    # one start of the workers for reading the training data and tracking the folds
    with Workers(args.jobs) as workers, atomic_folder(out, overwrite=args.overwrite) as staging:
        line, failed, summary = _learn_and_track(args, cache, folder, staging, checked, workers)
    print(f"{line}; summary: {out / summary}")
    return 1 if failed else 0


def _learn_and_track(
    args: argparse.Namespace,
    cache: str,
    folder: Path,
    out: Path,
    checked: list[Any],
    workers: Any,
) -> tuple[str, bool, str]:
    """Learn per fold and track into ``out``: (the line to print, whether a trial failed, the
    summary's path relative to ``out``)."""
    from rhubm_qp.evaluate.crossval import crossval
    from rhubm_qp.evaluate.learned_schedules import ScheduleLearner
    from rhubm_qp.evaluate.report.crossval_report import write_crossval_report

    learner: Any = None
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
    elif args.learn == "prior":
        import sys

        from rhubm_qp.cli.fit import fit_settings_from_args, training_trials_from_args
        from rhubm_qp.evaluate.learned_priors import PriorLearner

        trials, _ = training_trials_from_args(args, folder, cache, workers)

        def say(message: str) -> None:
            if not args.quiet:
                print(message, file=sys.stderr)

        learner = PriorLearner(
            trials, out / "folds", args.methods, fit_settings_from_args(args), progress=say
        )
        train = learner
    elif args.fold_priors is not None:
        train = _fold_priors(Path(args.fold_priors), args.methods)
    else:

        def train(fold: Any) -> list[Any]:
            return checked

    result = crossval(
        folder,
        train,
        participants=_csv_list(args.participants),
        tasks=_csv_list(args.tasks),
        sides=args.sides,
        jobs=args.jobs,
        progress=not args.quiet,
        tol_mm=args.tol_mm,
        tol_deg=args.tol_deg,
        limits=args.limits,
        schedules=args.schedules,
        cache=cache,
        workers=workers,
        protocol=args.protocol,
        personalise=args.personalise,
        personal_dir=out / "personal" if args.personalise else None,
    )
    notes = [n for fold in (learner.notes.values() if learner else []) for n in fold]
    notes += [f"personal prior {n}" for n in result.evaluation.personal_notes]
    if args.learn == "prior":
        (out / "folds.json").write_text(_folds_json(learner, result), encoding="utf-8")
    path = write_crossval_report(
        result, out, f"rhubm-qp cross-validation of {folder.name} (learn: {args.learn})", notes
    )
    ev = result.evaluation
    line = (
        f"{len(ev.outcomes) - len(ev.failed)} held-out trials in {len(result.folds)} folds "
        f"(training {result.seconds_training:.1f} s, tracking {ev.seconds:.1f} s)"
    )
    return line, bool(ev.failed), str(path.relative_to(out))


def _fold_priors(folder: Path, methods: Any) -> Callable[[Any], Any]:
    """``--fold-priors DIR``: each fold's methods that read a prior get
    ``DIR/<fold>_<held out>/prior.npz`` (the layout of ``OUT/folds`` of ``--learn prior``),
    their labels kept; a missing file is an error naming it."""
    from rhubm_qp.evaluate.priors import PRIOR_OPTION, takes_prior
    from rhubm_qp.evaluate.specs import MethodSpec, parse_methods

    def train(fold: Any) -> list[Any]:
        path = folder.absolute() / f"{fold.number}_{fold.held_out}" / "prior.npz"
        if not path.is_file():
            raise RhubmError(f"--fold-priors: no prior of fold {fold.number} at {path}")
        out = []
        for spec in parse_methods(methods):
            if takes_prior(spec):
                options = tuple(o for o in spec.options if o[0] != PRIOR_OPTION)
                spec = MethodSpec(spec.label, spec.method, (*options, (PRIOR_OPTION, str(path))))
            out.append(spec)
        return out

    return train


def _folds_json(learner: Any, result: Any) -> str:
    """What each fold fitted (its prior file's IK section and hyper-parameters), as JSON."""
    import json

    from rhubm_qp.prior import load_prior

    folds = {}
    for fold in result.folds:
        path = Path(learner.out) / f"{fold.number}_{fold.held_out}" / "prior.npz"
        if not path.is_file():
            continue
        prior = load_prior(path)
        folds[fold.held_out] = {
            "fold": fold.number,
            "training": list(fold.training),
            "file": str(path.relative_to(Path(learner.out).parent)),  # in the report folder
            "hyperparameters": prior.metadata.get("hyperparameters", {}),
            "ik": dict(prior.ik),
        }
    return json.dumps(folds, indent=1, sort_keys=True)


def add_crossval_command(sub: Any) -> None:
    """Add ``crossval`` to the sub-command parsers ``sub``."""
    cv = sub.add_parser(
        "crossval",
        help="leave-one-participant-out cross-validation of what is learned from data",
        description="Leave-one-participant-out: for each participant, learn on the others "
        "(--learn prior: rhubm-qp fit on the others' trials, both arms, gives qp_human, "
        "wln_human and lookup the fold's prior; --learn schedules: the chapter-5 analysis "
        "gives each fold its phase schedules), track the held-out participant, and write "
        "OUT/rms.csv (the evaluate columns plus fold), OUT/measures.csv (elbow and swivel "
        "errors, largest per-frame joint change, per trial, plus fold) and OUT/crossval.md "
        "(per task, both arms and each arm: 7-arm-joint mean RMS per method, paired "
        "differences over participants, elbow and swivel errors, the winner).",
    )
    cv.add_argument("data_dir", metavar="DATA_DIR")
    add_report_folder_options(cv)
    cv.add_argument(
        "--methods",
        help="as evaluate (default: ln,wln_cwm,qp_human,wln_human,lookup; with --learn "
        "schedules: wln_cwm)",
    )
    cv.add_argument(
        "--learn",
        choices=("prior", "schedules", "none"),
        default="prior",
        help="what each fold learns: prior (the methods that read a prior get the fold's, "
        "fitted on the training participants: prior, gains, velocity limits, lookup table), "
        "schedules (each method also runs as <method>+learned with the fold's learned "
        "schedules, learned from the right arms) or none (default: %(default)s)",
    )
    cv.add_argument(
        "--prior",
        metavar="PRIOR",
        help="with --learn none: a prior file for the methods that read one (refused when it "
        "was trained on a held-out participant)",
    )
    cv.add_argument("--protocol", default="measured", help=PROTOCOL_HELP)
    cv.add_argument(
        "--fold-priors",
        metavar="DIR",
        help="with --learn none: each fold's methods that read a prior get DIR/<fold>_<held "
        "out>/prior.npz (the OUT/folds of an earlier --learn prior run): the same folds, "
        "tracked again without fitting",
    )
    from rhubm_qp.cli.common import add_personalise_option
    from rhubm_qp.cli.fit import add_fit_options

    add_personalise_option(cv)
    add_fit_options(cv)
    cv.add_argument(
        "--rule",
        default="mean_pairwise",
        help="dominance rule(s) of the learned schedules, comma-separated: mean_pairwise, "
        "all_others (several: one +learned[rule] variant each; default: %(default)s)",
    )
    cv.add_argument("--alpha", type=float, default=0.05, help="SPM alpha per test")
    add_trial_options(cv)
    cv.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    cv.add_argument("--tol-mm", type=float, default=1.0)
    cv.add_argument("--tol-deg", type=float, default=1.0)
    cv.add_argument("--limits", choices=("table", "subject"), default="table")
    cv.add_argument("--schedules", metavar="DIR", help="as evaluate --schedules")
    add_cache_options(cv)
    cv.add_argument("--quiet", action="store_true", help="no progress bar")
    cv.set_defaults(func=_cmd_crossval)
