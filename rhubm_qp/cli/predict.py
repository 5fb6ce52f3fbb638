"""The ``rhubm-qp predict`` command: a person's arm motion from a hand path
(:mod:`rhubm_qp.prediction`).

Exit status as ``evaluate``'s: **0** the prediction is written and every frame converged;
**1** it is written but some frames are flagged (not converged, or out of reach with
``--allow-unreachable``; ``summary.md`` and ``hand.csv`` say which); **2** bad input or a path
out of reach (a message on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from rhubm_qp.cli.common import PRIOR_HELP, add_report_folder_options
from rhubm_qp.exceptions import DataFormatError, RhubmError


def read_start(path: str | Path) -> Any:
    """A start posture [rad] (10,): the first data row of a CSV whose header holds the ten
    joint names (e.g. another prediction's ``angles.csv``; other columns such as ``time`` are
    ignored).

    Raises:
        DataFormatError: The file cannot be read, lacks a joint, or the values are not finite
            radians.
    """
    from rhubm_qp.body.joints import JOINT_NAMES
    from rhubm_qp.body.validation import MAX_RADIANS

    path = Path(path)
    try:
        lines = [ln for ln in path.read_text(encoding="utf-8-sig").splitlines() if ln.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(path, f"cannot be read ({exc})") from None
    if len(lines) < 2:
        raise DataFormatError(path, "expected a header of joint names and one row of radians")
    header = [h.strip() for h in lines[0].split(",")]
    missing = [n for n in JOINT_NAMES if n not in header]
    if missing:
        raise DataFormatError(path, f"the header lacks {', '.join(missing)}", line=1)
    cells = lines[1].split(",")
    if len(cells) != len(header):
        raise DataFormatError(path, f"{len(cells)} values, expected {len(header)}", line=2)
    try:
        q = np.array([float(cells[header.index(n)]) for n in JOINT_NAMES])
    except ValueError:
        raise DataFormatError(path, "a joint angle is not a number", line=2) from None
    if not np.all(np.isfinite(q)) or np.any(np.abs(q) > MAX_RADIANS):
        raise DataFormatError(path, "expected finite joint angles in radians", line=2)
    return q


def _quaternion(text: str) -> tuple[float, ...]:
    """``--start-orientation``: four comma-separated numbers."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"expected QW,QX,QY,QZ (four numbers), got {text!r}")
    return values


def _cmd_predict(args: argparse.Namespace) -> int:
    from rhubm_qp.evaluate.priors import with_prior
    from rhubm_qp.evaluate.report import check_report_target
    from rhubm_qp.evaluate.report.atomic import atomic_folder
    from rhubm_qp.evaluate.run import check_methods
    from rhubm_qp.prediction import hand_path, predict, read_hand_csv, waypoint_path
    from rhubm_qp.prediction.marker_input import is_marker_file, read_hand_markers
    from rhubm_qp.prediction.outputs import write_prediction
    from rhubm_qp.prediction.run import person

    out = Path(args.out).absolute()
    # everything is checked before the work: the method and prior, the folder, the person,
    # the files; nothing is written for a refused one
    specs = with_prior(args.method, args.prior)
    if len(specs) != 1:
        raise RhubmError(f"--method: expected one method, got {args.method!r}")
    check_methods(specs, args.tol_mm, args.tol_deg)
    check_report_target(out, overwrite=args.overwrite)
    lengths = {
        "upper_arm": args.upper_arm,
        "forearm": args.forearm,
        "hand_length": args.hand_length,
        "shoulder_width": args.shoulder_width,
        "torso_height": args.torso_height,
    }
    person(args.subject, height=args.height, mass=args.mass, **lengths)  # checked up front
    start = None if args.start is None else read_start(args.start)
    if args.waypoints is not None:
        if args.hand is not None:
            raise RhubmError("give HAND or --waypoints FILE, not both")
        path, _ = waypoint_path(read_hand_csv(args.waypoints), args.rate)
        source = str(args.waypoints)
    elif args.hand is None:
        raise RhubmError("expected a HAND file (time,x,y,z[,qw,qx,qy,qz]) or --waypoints FILE")
    elif is_marker_file(args.hand):
        if args.markerset is None:
            raise RhubmError(
                f"HAND {args.hand}: a marker file needs --markerset FILE|shipped-name (e.g. "
                "ue_adl or isb_wu2005) to find the hand's markers"
            )
        path, marker_notes = read_hand_markers(
            args.hand,
            args.markerset,
            side=args.side,
            static=args.static,
            height=args.height,
            mass=args.mass,
        )
        for note in marker_notes:
            print(f"rhubm-qp: {note}", file=sys.stderr)
        source = str(args.hand)
    else:
        path = read_hand_csv(args.hand)
        source = str(args.hand)
    if args.position_only and path.rotation is not None:
        path = hand_path(path.time, path.position, source=path.source, lines=path.lines)
    prediction = predict(
        path,
        args.subject,
        height=args.height,
        mass=args.mass,
        side=args.side,
        method=args.method,
        prior=args.prior,
        start=start,
        allow_unreachable=args.allow_unreachable,
        tol_mm=args.tol_mm,
        tol_deg=args.tol_deg,
        task=args.task,
        start_orientation=args.start_orientation,
        **lengths,
    )
    command = "rhubm-qp " + " ".join(getattr(args, "argv", []) or [])
    with atomic_folder(out, overwrite=args.overwrite) as staging:
        write_prediction(prediction, staging, figures=args.figures, source=source, command=command)
    res = prediction.result
    n = prediction.hand.n_frames
    converged = int(np.count_nonzero(res.converged))
    unreachable = int(np.count_nonzero(prediction.unreachable))
    for note in prediction.notes:
        print(f"rhubm-qp: {note}", file=sys.stderr)
    print(
        f"predicted {n} frames with {prediction.method}: {converged} converged"
        + (f", {unreachable} out of reach" if unreachable else "")
        + f"; summary: {out / 'summary.md'}"
    )
    return 0 if converged == n and not unreachable else 1


def add_predict_command(sub: Any) -> None:
    """Register ``rhubm-qp predict``."""
    from rhubm_qp.prediction.outputs import FIGURE_CHOICES
    from rhubm_qp.prediction.waypoints import DEFAULT_RATE_HZ

    pr = sub.add_parser(
        "predict",
        help="predict a person's torso, shoulder, elbow and wrist motion from a hand path",
        description="Predict the arm motion of a person (height and mass, plus any measured "
        "lengths) for a hand path: a CSV time,x,y,z[,qw,qx,qy,qz] (seconds, metres, base frame: "
        "x forward, y up, z right, origin at the lumbar base; a scalar-first unit quaternion of "
        "the hand frame). Without the quaternion columns the prediction is position-only.",
    )
    pr.add_argument(
        "hand",
        nargs="?",
        default=None,
        metavar="HAND",
        help="the hand path: a CSV (time,x,y,z[,qw,qx,qy,qz]), or a .trc/.c3d marker file "
        "read through --markerset",
    )
    pr.add_argument(
        "--markerset",
        default=None,
        help="for a .trc/.c3d HAND: the marker set file or shipped name that names its markers",
    )
    pr.add_argument(
        "--static",
        default=None,
        help="for a .trc/.c3d HAND with a cluster marker set: the static trial (.trc/.c3d)",
    )
    pr.add_argument(
        "--position-only",
        action="store_true",
        help="drop the hand's orientation: predict from the palm centre alone",
    )
    pr.add_argument(
        "--start-orientation",
        type=_quaternion,
        default=None,
        metavar="QW,QX,QY,QZ",
        help="position-only: the hand's orientation at the first frame, if known (a resting "
        "pose; a unit quaternion in HAND's frame): the estimate is turned to match it",
    )
    add_report_folder_options(pr)
    pr.add_argument("--height", type=float, default=None, help="stature [m]")
    pr.add_argument("--mass", type=float, default=None, help="body mass [kg]")
    pr.add_argument("--side", default="R", type=str.upper, choices=("R", "L"), help="the arm")
    pr.add_argument("--upper-arm", type=float, default=None, help="shoulder to elbow centre [m]")
    pr.add_argument("--forearm", type=float, default=None, help="elbow to wrist centre [m]")
    pr.add_argument(
        "--hand-length", type=float, default=None, help="wrist centre to palm centre [m]"
    )
    pr.add_argument(
        "--shoulder-width",
        type=float,
        default=None,
        help="between the two shoulder (glenohumeral) centres [m]; half is the model's offset",
    )
    pr.add_argument(
        "--torso-height", type=float, default=None, help="lumbar base to shoulder height [m]"
    )
    pr.add_argument("--subject", default=None, help="the person as a TOML file (height, mass...)")
    pr.add_argument("--method", default="qp_human", help="any method (default: %(default)s)")
    pr.add_argument("--prior", default=None, help=PRIOR_HELP)
    pr.add_argument(
        "--task",
        default=None,
        help="the task the hand performs (reach_across, comb_hair, drink, forward_reach, or "
        "any name): its phase schedule when one is shipped, and without the hand orientation "
        "the orientation is estimated from the prior's frames of that task (default: none, "
        "every frame)",
    )
    pr.add_argument(
        "--start", default=None, help="start posture: a CSV with the ten joint names [rad]"
    )
    pr.add_argument(
        "--waypoints",
        default=None,
        help="a few rows of the HAND columns: a minimum-jerk path through them is predicted",
    )
    pr.add_argument(
        "--rate", type=float, default=DEFAULT_RATE_HZ, help="waypoint path rate [Hz] (%(default)s)"
    )
    pr.add_argument(
        "--allow-unreachable",
        action="store_true",
        help="track frames out of reach as close as possible (flagged) instead of refusing",
    )
    pr.add_argument("--tol-mm", type=float, default=1.0, help="position tolerance [mm]")
    pr.add_argument("--tol-deg", type=float, default=1.0, help="orientation tolerance [deg]")
    pr.add_argument(
        "--figures",
        default="summary",
        choices=FIGURE_CHOICES,
        help="none; summary (angles.png, animation.mp4; default); all (also hand_error.png)",
    )
    pr.set_defaults(func=_cmd_predict)


__all__ = ["add_predict_command", "read_start"]
