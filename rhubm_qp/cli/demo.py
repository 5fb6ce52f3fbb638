"""The ``rhubm-qp demo`` command and its pipeline: the bundled real sample, end to end.

Markers of UE ADL participant ADL003 (static trial, forward reach, drink) -> the subject's
model and measured joint angles -> LN, WLN_CWM, their QP twin QP_CWM and ``qp_human`` tracking
the measured hand trajectory -> RMS per joint against the measured angles -> a report folder.

``qp_human`` (and ``wln_human``, if asked for) runs with the prior trained without ADL003
(:data:`rhubm_qp.prior.shipped.DEMO_PRIOR`), so the demo shows the project's method on a
person its prior never saw: its columns are marked *held out*, not *training data*. ``lookup``
keeps the shipped prior (the demo's holds no lookup table), so it is marked training data.
"""

from __future__ import annotations

import argparse
import time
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


#: The demo's methods: the dissertation's LN and WLN_CWM, the QP twin and the learned method.
DEMO_METHODS = "ln,wln_cwm,qp_cwm,qp_human"


def demo_specs(methods: str) -> list[Any]:
    """The method specs of the demo: a method that reads a posture prior (other than
    ``lookup``) and names none gets the prior trained without the demo's participant."""
    from rhubm_qp.evaluate import MethodSpec, parse_methods
    from rhubm_qp.evaluate.priors import PRIOR_OPTION, takes_prior
    from rhubm_qp.prior.shipped import DEMO_PRIOR

    out = []
    for spec in parse_methods(methods):
        if takes_prior(spec) and spec.method != "lookup" and PRIOR_OPTION not in dict(spec.options):
            spec = MethodSpec(
                spec.label, spec.method, (*spec.options, (PRIOR_OPTION, str(DEMO_PRIOR)))
            )
        out.append(spec)
    return out


def run_demo(
    out: Path,
    methods: str = DEMO_METHODS,
    overwrite: bool = False,
    started: float | None = None,
) -> None:
    """Run the bundled sample end to end and write the report to ``out``.

    The methods are checked before the sample is loaded; the report folder (the model files
    included) is written atomically (:mod:`rhubm_qp.evaluate.report.atomic`): a new or empty
    folder, or
    a previous report with ``overwrite``.

    ``started`` is the command's start (:func:`time.perf_counter`; None: now): the summary's
    wall time counts from there.

    Raises:
        MethodError: A bad method, before any work.
        RhubmError: ``out`` cannot take the report
        (:func:`~rhubm_qp.evaluate.report.check_report_target`).
    """
    from rhubm_qp.evaluate.report.atomic import atomic_folder, check_report_target
    from rhubm_qp.evaluate.run import check_methods

    started = time.perf_counter() if started is None else started
    specs = demo_specs(methods)
    check_methods(specs)
    check_report_target(out, overwrite=overwrite)
    with atomic_folder(out, overwrite=overwrite) as staging:
        _run_demo(staging, Path(out), specs, started)


def _run_demo(out: Path, shown: Path, specs: list[Any], started: float) -> None:
    """The demo, written into ``out`` (a staging folder) and reported as ``shown``."""
    from rhubm_qp.datasets import UEADL
    from rhubm_qp.datasets.sample import (  # looked up per run (tests replace it)
        SAMPLE_PARTICIPANT,
        sample_folder,
    )
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.evaluate.report import write_report

    folder = sample_folder()
    dataset = UEADL(folder)
    trials = list(dataset.trials(participants=[SAMPLE_PARTICIPANT]))
    model = trials[0].model
    _print_model(model)
    stem = f"model_{model.subject.name}"
    print(
        f"\nThe model for MuJoCo: {shown / (stem + '.xml')}; for OpenSim: "
        f"{shown / (stem + '.osim')} (written with the report)"
    )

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

    evaluation = evaluate(folder, specs, participants=[SAMPLE_PARTICIPANT])
    for spec in evaluation.methods:
        ran = [o for o in evaluation.outcomes if o.ok]
        learned = ran[0].method(spec.label).training_participants if ran else ()
        if learned:
            status = "training data" if SAMPLE_PARTICIPANT in learned else "held out"
            print(f"\n{spec.label}: prior trained on {', '.join(learned)}: {status} here")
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
            f"{int(np.count_nonzero(~outcome.method(lab).converged)):9d}"
            if outcome.method(lab).tracks_hand
            else f"{'no IK':>9s}"
            for lab in labels
        )
        print(f"      {'frames not converged':30s} {conv}")
    summary = write_report(
        evaluation,
        out,
        trajectory_figures="all",
        animations="first",
        title="rhubm-qp demo: ADL003 (bundled sample)",
        started=started,
    )
    print(
        f"\nReport: {shown / summary.name} (figures in {shown / 'figures'}, animations in "
        f"{shown / 'animations'}, OpenSim motions in {shown / 'mot'})"
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    from rhubm_qp.evaluate.report import check_report_target
    from rhubm_qp.evaluate.run import check_methods

    check_methods(demo_specs(args.methods))  # before the sample is loaded
    check_report_target(Path(args.out), overwrite=args.overwrite)
    run_demo(
        Path(args.out),
        methods=args.methods,
        overwrite=args.overwrite,
        started=getattr(args, "started", None),
    )
    return 0


def add_demo_command(sub: Any) -> None:
    """Add ``rhubm-qp demo`` to the subcommands ``sub``."""
    demo = sub.add_parser(
        "demo",
        help="run the bundled real sample end to end and write a report folder",
        description="Run the bundled UE ADL sample (participant ADL003: static, forward reach, "
        "drink) end to end: markers -> measured angles -> LN, WLN_CWM, QP and qp_human tracking "
        "-> report.",
    )
    demo.add_argument("--out", default="rhubm_report", help="report folder (default: %(default)s)")
    demo.add_argument(
        "--methods",
        default=DEMO_METHODS,
        help="default: %(default)s (qp_human with the prior trained without ADL003)",
    )
    demo.add_argument("--overwrite", action="store_true", help="replace a previous report in --out")
    demo.set_defaults(func=_cmd_demo)
