"""The ``rhubm-qp convert`` command: a data set written in the lab layout
(:mod:`rhubm_qp.datasets.lab.convert`). Exit status 0; 1 when some source files could not be
read (listed; the others are written); 2 on bad input (nothing written)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import RhubmError

#: What ``convert`` reads.
SOURCES = ("ue_adl", "box_lifting")


def _cmd_convert(args: argparse.Namespace) -> int:
    from rhubm_qp.datasets.lab.convert import convert_box_lifting, convert_ue_adl

    source = Path(args.data_dir)
    if not source.exists():
        raise RhubmError(f"DATA {source}: no such file or folder")
    out = Path(args.out)
    if out.resolve() == source.resolve() or out.resolve().is_relative_to(source.resolve()):
        raise RhubmError(f"--out {out}: is DATA or inside it; choose a folder of its own")
    fmt = args.format or ("trc" if args.source == "ue_adl" else "c3d")
    if args.source == "ue_adl":
        done = convert_ue_adl(source, out, fmt)
    else:
        done = convert_box_lifting(source, out, fmt)
    for path, why in done.skipped:
        print(f"rhubm-qp: not converted: {path}: {why}", file=sys.stderr)
    trials = sum(1 for p in done.written if p.suffix in (".trc", ".c3d"))
    print(f"{trials} trial files ({fmt}), markerset.toml and participants.csv written to {out}")
    return 1 if done.skipped else 0


def add_convert_command(sub: Any) -> None:
    """Add ``rhubm-qp convert`` to the subcommands ``sub``."""
    cv = sub.add_parser(
        "convert",
        help="write a data set in the lab layout (markerset.toml, participants.csv, TRC/C3D)",
        description="Write DATA in the lab layout: ue_adl (a UE ADL folder: participants.csv "
        "from ADLinfo.xlsx, every trial as TRC or C3D, the shipped ue_adl marker set) or "
        "box_lifting (the pyomeca box-lifting c3d or its folder). OUT must be new or empty.",
    )
    cv.add_argument("source", choices=SOURCES, metavar="SOURCE", help="ue_adl or box_lifting")
    cv.add_argument("data_dir", metavar="DATA")
    cv.add_argument("--out", required=True, metavar="LAB", help="the lab folder to write")
    cv.add_argument(
        "--format",
        choices=("trc", "c3d"),
        default=None,
        help="trial files: trc (default for ue_adl: read back bit for bit) or c3d (float32; "
        "default for box_lifting: the c3d copied)",
    )
    cv.set_defaults(func=_cmd_convert)
