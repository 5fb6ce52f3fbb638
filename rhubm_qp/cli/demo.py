"""The ``rhubm-qp demo`` command and its pipeline: the bundled real sample, end to end.

Markers of UE ADL participant ADL003 (static trial, forward reach, drink) -> the subject's
model and measured joint angles -> LN, WLN_CWM and the QP tracking the measured hand
trajectory -> RMS per joint against the measured angles -> a report folder.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

import rhubm_qp


def _print_model(model: rhubm_qp.UpperBodyModel) -> None:
    subject = model.subject
    print(f"Subject {subject.name}: height {subject.height:.3f} m, mass {subject.mass:.1f} kg")
    for name, value in subject.lengths.items():
        tag = "measured" if name in subject.measured else "from height"
        print(f"  {name:16s} {value:6.3f} m  ({tag})")
    weights = rhubm_qp.link_weights(subject)
    print(f"\n{'joint':30s} {'lower':>8s} {'upper':>8s} {'link weight':>12s}")
    for i, name in enumerate(model.joint_names):
        lo, hi = np.rad2deg(model.lower[i]), np.rad2deg(model.upper[i])
        print(f"{name:30s} {lo:8.1f} {hi:8.1f} {weights[i]:9.3f} kg")


def run_demo(out: Path, methods: str = "ln,wln_cwm,qp_cwm", overwrite: bool = False) -> None:
    """Run the bundled sample end to end and write the report to ``out``.

    The methods are checked before the sample is loaded; the report folder (the model files
    included) is written atomically (:mod:`rhubm_qp.report.atomic`): a new or empty folder, or
    a previous report with ``overwrite``.

    Raises:
        MethodError: A bad method, before any work.
        RhubmError: ``out`` cannot take the report (:func:`~rhubm_qp.report.check_report_target`).
    """
    from rhubm_qp.evaluate import parse_methods
    from rhubm_qp.evaluate.run import check_methods
    from rhubm_qp.report.atomic import atomic_folder, check_report_target

    check_methods(parse_methods(methods))
    check_report_target(out, overwrite=overwrite)
    with atomic_folder(out, overwrite=overwrite) as staging:
        _run_demo(staging, Path(out), methods)


def _run_demo(out: Path, shown: Path, methods: str) -> None:
    """The demo, written into ``out`` (a staging folder) and reported as ``shown``."""
    from rhubm_qp.datasets import UEADL
    from rhubm_qp.datasets.sample import SAMPLE_PARTICIPANT, sample_folder
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.report import write_report

    folder = sample_folder()
    dataset = UEADL(folder)
    trials = list(dataset.trials(participants=[SAMPLE_PARTICIPANT]))
    model = trials[0].model
    _print_model(model)
    (out / "model.xml").write_text(model.mjcf(name=f"rhubm_{model.subject.name}"))
    (out / "model.osim").write_text(model.osim(name=f"rhubm_{model.subject.name}"))
    print(f"\nThe model for MuJoCo: {shown / 'model.xml'}; for OpenSim: {shown / 'model.osim'}")

    print("\nMeasured angles from the markers (range over the trial, deg) and marker fit:")
    for trial in trials:
        q = np.rad2deg(trial.q[~trial.flags])
        print(
            f"  {trial.participant} {trial.task} #{trial.number}: {len(trial.time)} frames, "
            f"{int(trial.flags.sum())} flagged; median residuals elbow "
            f"{np.nanmedian(trial.fit.elbow_error) * 1e3:.1f} mm, wrist "
            f"{np.nanmedian(trial.fit.wrist_error) * 1e3:.1f} mm, hand "
            f"{np.rad2deg(np.nanmedian(trial.fit.hand_angle_error)):.1f} deg"
        )
        for j, name in enumerate(model.joint_names):
            print(f"      {name:30s} {q[:, j].min():7.1f} .. {q[:, j].max():7.1f}")

    evaluation = evaluate(folder, methods, participants=[SAMPLE_PARTICIPANT])
    print("\nRMS error per joint against the measured angles [deg]:")
    labels = [s.label for s in evaluation.methods]
    for outcome in evaluation.outcomes:
        if not outcome.ok:
            print(f"  {outcome.key}: FAILED {outcome.error}")
            continue
        print(f"  {outcome.key}")
        print(f"      {'joint':30s} " + " ".join(f"{lab:>9s}" for lab in labels))
        for j, name in enumerate(evaluation.joint_names):
            row = " ".join(f"{outcome.method(lab).rms_deg[j]:9.2f}" for lab in labels)
            print(f"      {name:30s} {row}")
        means = " ".join(f"{np.nanmean(outcome.method(lab).rms_deg):9.2f}" for lab in labels)
        print(f"      {'mean':30s} {means}")
        conv = " ".join(
            f"{int(np.count_nonzero(~outcome.method(lab).converged)):9d}" for lab in labels
        )
        print(f"      {'frames not converged':30s} {conv}")
    summary = write_report(
        evaluation,
        out,
        trajectory_figures="all",
        animations="first",
        title="rhubm-qp demo: ADL003 (bundled sample)",
    )
    print(
        f"\nReport: {shown / summary.name} (figures in {shown / 'figures'}, animations in "
        f"{shown / 'animations'}, OpenSim motions in {shown / 'mot'})"
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    from rhubm_qp.evaluate import parse_methods
    from rhubm_qp.evaluate.run import check_methods
    from rhubm_qp.report import check_report_target

    check_methods(parse_methods(args.methods))  # before the sample is loaded
    check_report_target(Path(args.out), overwrite=args.overwrite)
    run_demo(Path(args.out), methods=args.methods, overwrite=args.overwrite)
    return 0


def add_demo_command(sub: Any) -> None:
    """Add ``rhubm-qp demo`` to the subcommands ``sub``."""
    demo = sub.add_parser(
        "demo",
        help="run the bundled real sample end to end and write a report folder",
        description="Run the bundled UE ADL sample (participant ADL003: static, forward reach, "
        "drink) end to end: markers -> measured angles -> LN, WLN_CWM and QP tracking -> report.",
    )
    demo.add_argument("--out", default="rhubm_report", help="report folder (default: %(default)s)")
    demo.add_argument("--methods", default="ln,wln_cwm,qp_cwm", help="default: %(default)s")
    demo.add_argument("--overwrite", action="store_true", help="replace a previous report in --out")
    demo.set_defaults(func=_cmd_demo)
