"""The ``rhubm-qp markerset check`` command: which trial files of a lab folder hold every marker
of the set (:mod:`rhubm_qp.datasets.lab.check`). Exit status 0 every file complete; 1 some
are not (each named with its missing markers); 2 on bad input."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import RhubmError


def _cmd_check(args: argparse.Namespace) -> int:
    from rhubm_qp.datasets.lab.check import check_folder, report_lines

    folder = Path(args.data_dir)
    if not folder.is_dir():
        raise RhubmError(f"DATA_DIR {folder} is not a folder")
    checks = check_folder(folder, args.markerset)
    if not checks:
        raise RhubmError(f"{folder}: no trial file <p>/<p>_<task>_<side>_<n>.trc|.c3d")
    for line in report_lines(checks, folder):
        print(line)
    return 0 if all(c.complete for c in checks) else 1


def add_markerset_command(sub: Any) -> None:
    """Add ``rhubm-qp markerset check`` to the subcommands ``sub``."""
    ms = sub.add_parser("markerset", help="marker sets: check a lab folder against its set")
    inner = ms.add_subparsers(dest="markerset_command", required=True)
    check = inner.add_parser(
        "check",
        help="which trials hold every marker the set needs",
        description="Check every trial file of a lab folder (DATA/markerset.toml or --markerset) "
        "before any work: complete or not, the missing and extra markers per file, the units and "
        "the frame rate. Nothing is measured or written.",
    )
    check.add_argument("data_dir", metavar="DATA_DIR")
    check.add_argument(
        "--markerset",
        metavar="FILE|NAME",
        help="a marker-set TOML file or a shipped name (ue_adl, pyomeca_boxlifting, isb_wu2005 "
        "...) instead of DATA_DIR/markerset.toml",
    )
    check.set_defaults(func=_cmd_check)
