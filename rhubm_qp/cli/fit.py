"""The ``rhubm-qp fit`` command: train everything ``qp_human`` learns into one prior file
(:func:`rhubm_qp.prior.fit.fit_human_prior`)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from rhubm_qp.cli.common import (
    add_cache_options,
    add_trial_options,
    cache_from_args,
    check_writable,
)
from rhubm_qp.cli.common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError


def fit_settings_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~rhubm_qp.prior.fit.FitSettings` of the fit options (also crossval's)."""
    from rhubm_qp.prior.fit import FitSettings

    return FitSettings(
        stride=args.stride,
        n_centres=args.centres,
        gains=args.gains,
        lookup=not getattr(args, "no_lookup", False),
    )


def training_trials_from_args(
    args: argparse.Namespace, folder: Path, cache: Any, workers: Any = None
) -> tuple[list[Any], list[str]]:
    """The training trials the options select (``fit``, ``crossval --learn prior``), read
    through ``cache``; each trial that could not be read is said on stderr and returned."""
    from rhubm_qp.evaluate.training_data import collect_training_trials

    trials, errors = collect_training_trials(
        folder,
        participants=_csv_list(args.participants),
        tasks=_csv_list(args.tasks),
        sides=args.sides,
        jobs=args.jobs,
        progress=not args.quiet,
        cache=cache,
        workers=workers,
    )
    for message in errors:
        print(f"rhubm-qp: not trained on {message}", file=sys.stderr)
    return trials, errors


def _cmd_fit(args: argparse.Namespace) -> int:
    import os
    import time

    from rhubm_qp.prior.fit import fit_human_prior

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    out = Path(args.out)
    if out.suffix != ".npz":
        raise RhubmError(f"--out {out}: expected a .npz file name")
    if out.is_dir():
        raise RhubmError(f"--out {out}: is a folder; expected a .npz file name")
    if out.exists() and not args.overwrite:
        raise RhubmError(f"--out {out} exists (pass --overwrite to replace it)")
    check_writable(out.parent)  # before the work; creates nothing
    if args.personalise is not None:
        return _personalise(args, folder, out)
    if args.base is not None:
        raise RhubmError("--base PRIOR: only with --personalise PARTICIPANT")
    settings = fit_settings_from_args(args)
    t0 = time.perf_counter()
    trials, errors = training_trials_from_args(args, folder, cache_from_args(args))
    if not trials:
        raise RhubmError("no trial could be read: nothing to train on")
    say = None if args.quiet else (lambda message: print(f"fit: {message}", file=sys.stderr))
    command = "rhubm-qp " + " ".join(shlex.quote(a) for a in args.argv)
    prior = fit_human_prior(trials, settings, command=command, progress=say)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.name}.partial.npz")  # a whole file or none
    prior.save(partial)
    partial.replace(out)
    ik = prior.ik
    hyper = prior.metadata.get("hyperparameters", {})
    print(
        f"{len(trials)} trials of {len(prior.participants)} participants "
        f"({', '.join(prior.participants)}) in {time.perf_counter() - t0:.0f} s: RBF gamma "
        f"{hyper.get('gamma')}, lam {hyper.get('lam')}; alpha {ik['alpha']:.3f}, torso weight "
        f"{ik['weights'][0]:.1f}, start offset {ik.get('start_offset', 0.0):.2f}; written to "
        f"{out} ({os.path.getsize(out) / 1024:.0f} kB)"
    )
    return 1 if errors else 0


def _personalise(args: argparse.Namespace, folder: Path, out: Path) -> int:
    """``fit DATA --personalise P --base PRIOR --out OUT``: the shared prior adapted to P on
    the trials the options select (:func:`rhubm_qp.prior.personal.personalise_prior`)."""
    import os
    import time

    from rhubm_qp.prior.personal import personal_record, personalise_prior
    from rhubm_qp.prior.shipped import cached_prior

    person = str(args.personalise).strip()
    if not person or "," in person:
        raise RhubmError(f"--personalise {args.personalise!r}: expected one participant id")
    if args.participants is not None and _csv_list(args.participants) != [person]:
        raise RhubmError("--personalise P reads P's trials: leave out --participants")
    base = cached_prior(args.base)  # a bad file fails before any trial is read
    t0 = time.perf_counter()
    args.participants = person
    trials, errors = training_trials_from_args(args, folder, cache_from_args(args))
    if not trials:
        raise RhubmError(f"no trial of {person} could be read: nothing to personalise on")
    command = "rhubm-qp " + " ".join(shlex.quote(a) for a in args.argv)
    prior = personalise_prior(base, trials, command=command)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.name}.partial.npz")
    prior.save(partial)
    partial.replace(out)
    record = personal_record(prior) or {}
    value = f" {record.get('value'):g}" if record.get("choice") != "none" else ""
    seen = " (the shared prior was trained on them too)" if person in base.participants else ""
    print(
        f"{len(trials)} trials of {person} ({', '.join(record.get('tasks', ()))}; "
        f"{','.join(record.get('sides', ()))}) in {time.perf_counter() - t0:.1f} s: "
        f"{record.get('method')}{value} on {args.base or 'the shipped prior'}{seen}; "
        f"written to {out} ({os.path.getsize(out) / 1024:.0f} kB)"
    )
    return 1 if errors else 0


def add_fit_options(parser: Any) -> None:
    """The options of what is fitted (``fit`` and ``crossval --learn prior``)."""
    parser.add_argument(
        "--gains",
        choices=("fit", "default"),
        default="fit",
        help="IK gains: fit the blend alpha, the torso weight and the start offset on the "
        "training trials' "
        "out-of-fold priors (surrogate of the QP), or keep the defaults (default: %(default)s)",
    )
    parser.add_argument(
        "--stride", type=int, default=4, help="every n-th reliable frame trains the prior (4)"
    )
    parser.add_argument("--centres", type=int, default=300, help="RBF centres (default 300)")


def add_fit_command(sub: Any) -> None:
    """Add ``fit`` to the sub-command parsers ``sub``."""
    fit = sub.add_parser(
        "fit",
        help="train the posture prior, its IK gains, velocity limits and lookup table into "
        "one file",
        description="Train everything qp_human learns from DATA_DIR (both arms of each "
        "participant in one cross-validation group): the posture prior (RBF ridge, width and "
        "penalty by an inner leave-one-participant-out grid), the IK gains (alpha, the torso "
        "weight and the start offset, on out-of-fold priors), the joint velocity limits (1.5 "
        "x the peak speeds, torso floor 60 deg/s) and the lookup table, into one .npz file "
        "that lists its training participants and the package version. Use it with --prior "
        "PRIOR or "
        "qp_human:prior=PRIOR.",
    )
    fit.add_argument("data_dir", metavar="DATA_DIR")
    fit.add_argument("--out", required=True, metavar="PRIOR", help="the prior file (.npz)")
    add_trial_options(fit)
    add_fit_options(fit)
    fit.add_argument("--no-lookup", action="store_true", help="no lookup table in the file")
    fit.add_argument(
        "--personalise",
        metavar="PARTICIPANT",
        help="instead of a shared prior: adapt the --base prior to this participant on their "
        "trials (those --tasks/--sides select): a residual ridge on the shared prior, its "
        "penalty chosen by leave-one-task-out inside those trials",
    )
    fit.add_argument(
        "--base",
        metavar="PRIOR",
        help="with --personalise: the shared prior to adapt (default: the shipped one)",
    )
    fit.add_argument("--jobs", type=int, default=1, help="worker processes reading the trials")
    fit.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    add_cache_options(fit)
    fit.add_argument("--quiet", action="store_true", help="no progress")
    fit.set_defaults(func=_cmd_fit)


__all__ = ["add_fit_command", "add_fit_options", "fit_settings_from_args"]
