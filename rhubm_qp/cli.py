"""The ``rhubm-qp`` command line: ``demo``, ``evaluate``, ``track``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rhubm_qp.exceptions import RhubmError


def _cmd_demo(args: argparse.Namespace) -> int:
    from rhubm_qp.demo import run_demo

    run_demo(Path(args.out))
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
        description="Run the bundled UE ADL sample (participant ADL003) end to end.",
    )
    demo.add_argument("--out", default="rhubm_report", help="report folder (default: %(default)s)")
    demo.set_defaults(func=_cmd_demo)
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


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
