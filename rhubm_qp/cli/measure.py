"""The ``rhubm-qp measure`` command: measure once, then evaluate the measured folder in seconds
(:mod:`rhubm_qp.evaluate.measure`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rhubm_qp.cli.common import (
    MEASUREMENT_MODULES,
    add_cache_options,
    add_trial_options,
    cache_from_args,
)
from rhubm_qp.cli.common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError


def _cmd_measure(args: argparse.Namespace) -> int:
    from rhubm_qp._plumbing.parallel import Workers
    from rhubm_qp.evaluate.measure import measure

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    with Workers(args.jobs, args.scheduler) as workers:
        workers.warm(MEASUREMENT_MODULES)  # while the folder is listed
        result = measure(
            folder,
            Path(args.out),
            participants=_csv_list(args.participants),
            tasks=_csv_list(args.tasks),
            sides=args.sides,
            jobs=args.jobs,
            scheduler=args.scheduler,
            progress=not args.quiet,
            cache=cache_from_args(args),
            overwrite=args.overwrite,
            workers=workers,
        )
    print(
        f"{len(result.trials)} trials measured in {result.seconds:.1f} s into {result.folder} "
        f"({len(result.failed)} failed); evaluate it with: rhubm-qp evaluate {result.folder} "
        "--out OUT"
    )
    for key, error in result.failed:
        print(f"rhubm-qp: trial {key} failed: {error.splitlines()[0]}", file=sys.stderr)
    return 1 if result.failed else 0


def add_measure_command(sub: Any) -> None:
    """Add ``measure`` to the ``rhubm-qp`` subcommands."""
    me = sub.add_parser(
        "measure",
        help="measure every trial once: a folder of measured angles that evaluate reads",
        description="Measure every trial of DATA_DIR (markers -> calibration -> fitted joint "
        "angles), both arms unless --sides says otherwise, and write MEASURED: one .mot of "
        "measured angles per trial, subjects.csv, trials.csv (order, flag reasons) and fit.csv "
        "(flags and marker-fit residuals per frame). 'rhubm-qp evaluate MEASURED --out OUT' "
        "then gives the numbers of 'rhubm-qp evaluate DATA_DIR --out OUT' at the cost of the "
        "IK only.",
    )
    me.add_argument("data_dir", metavar="DATA_DIR")
    me.add_argument("--out", required=True, metavar="MEASURED", help="the folder to write")
    add_trial_options(me)
    me.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    me.add_argument("--scheduler", help="dask.distributed scheduler address (overrides --jobs)")
    me.add_argument(
        "--overwrite", action="store_true", help="replace a measured folder already at --out"
    )
    add_cache_options(me)
    me.add_argument("--quiet", action="store_true", help="no progress bar")
    me.set_defaults(func=_cmd_measure)
