"""The ``rhubm-qp track`` command: one trial with one method, the predicted angles as ``.mot``
(Rajagopal coordinates, degrees) or ``.csv`` (the model's angles, radians)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rhubm_qp.cli.common import PRIOR_HELP, add_markerset_option
from rhubm_qp.exceptions import RhubmError


def _cmd_track(args: argparse.Namespace) -> int:
    import numpy as np

    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate import MethodSpec, evaluate_trial
    from rhubm_qp.evaluate.run import check_methods

    out = Path(args.out)  # checked before any work
    if out.is_dir():
        raise RhubmError(f"--out {out}: is a folder; expected a .mot or .csv file name")
    if out.exists() and not args.overwrite:
        raise RhubmError(f"--out {out}: the file exists; pass --overwrite to replace it")
    if out.suffix.lower() not in (".mot", ".csv"):
        raise RhubmError(f"--out {out}: expected a .mot or .csv file name")
    from rhubm_qp.evaluate.priors import with_prior

    spec = with_prior([MethodSpec.parse(args.method)], args.prior)[0]
    check_methods([spec], args.tol_mm, args.tol_deg)
    _check_writable_parent(out)
    dataset = open_dataset(Path(args.data_dir))
    trial = dataset.load(args.participant, args.task, args.trial, side=args.side)
    outcome = evaluate_trial(trial, [spec], tol_mm=args.tol_mm, tol_deg=args.tol_deg)
    result = outcome.methods[0]
    for note in outcome.notes:
        print(f"rhubm-qp: warning: {note}", file=sys.stderr)
    ok = np.all(np.isfinite(result.q), axis=1)
    partial = out.with_name(f".{out.name}.partial")
    if out.suffix.lower() == ".mot":  # Rajagopal coordinates, what they cannot show in the header
        from rhubm_qp.evaluate.report.opensim_files import write_rajagopal_mot

        # a left arm on the Rajagopal model's left arm (its _l coordinates, un-mirrored)
        write_rajagopal_mot(partial, outcome.time[ok], result.q[ok], out.stem, outcome.key.side)
        unit = "Rajagopal coordinates [deg] (.mot, inDegrees=yes)"
    else:
        header = "time," + ",".join(trial.model.joint_names)
        data = np.column_stack([outcome.time[ok], result.q[ok]])
        np.savetxt(partial, data, delimiter=",", header=header, comments="", fmt="%.9g")
        unit = "model angles [rad] (.csv)"
    partial.replace(out)
    print(
        f"{trial.participant} {trial.task} #{trial.number} ({trial.side}) with {spec.label}: "
        f"{int(np.count_nonzero(~result.converged))} frames not converged; "
        f"mean RMS {np.nanmean(result.rms_deg):.2f} deg; {unit} written to {out}"
    )
    return 0


def _check_writable_parent(out: Path) -> None:
    import tempfile

    parent = out.absolute().parent
    try:
        if not parent.is_dir():
            raise NotADirectoryError(0, "not a folder")
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise RhubmError(f"--out {out}: cannot write there ({parent}: {exc.strerror})") from None


def add_track_command(sub: Any) -> None:
    """Add ``rhubm-qp track`` to the subcommands ``sub``."""
    tr = sub.add_parser(
        "track",
        help="track one trial with one method; angles out as .mot or CSV",
        description="Track one trial of DATA_DIR with one method and write the predicted angles "
        "(.mot: OpenSim Rajagopal coordinates in degrees; otherwise CSV of model angles [rad]).",
    )
    tr.add_argument("data_dir", metavar="DATA_DIR")
    tr.add_argument("--participant", required=True)
    tr.add_argument("--task", required=True)
    tr.add_argument("--trial", type=int, default=1)
    tr.add_argument("--side", choices=("R", "L"), default="R", help="arm (default: %(default)s)")
    tr.add_argument(
        "--method",
        default="wln_cwm",
        help="a method name or module.path:function, with options after a colon "
        "(default: %(default)s)",
    )
    tr.add_argument("--out", required=True, help="output file (.mot or .csv)")
    tr.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    tr.add_argument("--prior", metavar="PRIOR", help=PRIOR_HELP)
    add_markerset_option(tr)
    tr.add_argument("--tol-mm", type=float, default=1.0)
    tr.add_argument("--tol-deg", type=float, default=1.0)
    tr.set_defaults(func=_cmd_track)
