"""The ``rhubm-qp animate`` command: a video (MP4 or GIF) of one trial, the measured and the
predicted arms as stick figures."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rhubm_qp.cli.common import PRIOR_HELP, add_markerset_option
from rhubm_qp.cli.common import check_writable as _check_writable
from rhubm_qp.cli.common import csv_list as _csv_list
from rhubm_qp.exceptions import RhubmError


def _cmd_animate(args: argparse.Namespace) -> int:
    import numpy as np

    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate import evaluate_trial
    from rhubm_qp.evaluate.priors import with_prior
    from rhubm_qp.evaluate.report.animation import (
        VIEW_TITLES,
        check_video_options,
        render_animation,
    )
    from rhubm_qp.evaluate.run import check_methods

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


def add_animate_command(sub: Any) -> None:
    """Add ``rhubm-qp animate`` to the subcommands ``sub``."""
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
    add_markerset_option(an)
    an.add_argument("--fps", type=float, default=20.0, help="video frame rate (default 20)")
    an.add_argument("--dpi", type=float, default=100.0, help="100: 960x544 pixels (default)")
    an.add_argument(
        "--views", default="front,side", help="two of front, side, top (default: %(default)s)"
    )
    an.add_argument("--tol-mm", type=float, default=1.0)
    an.add_argument("--tol-deg", type=float, default=1.0)
    an.set_defaults(func=_cmd_animate)
