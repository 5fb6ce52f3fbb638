"""What the pipeline replaces is listed per trial: a start posture outside the joint limits
(reported for every method, and moved into the limits for a method with hard limits) reaches
``TrialOutcome.notes``, stderr and the summary."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from conftest import mot_text, smooth_q

from rhubm_qp.evaluate import evaluate


def test_a_start_outside_the_limits_is_listed_per_trial_and_method(
    mot_folder: Callable[..., Path], tmp_path: Path, cli: Callable[..., tuple[int, str, str]]
) -> None:
    q_deg = np.degrees(smooth_q())
    q_deg[:3, 6] = 5.0  # the elbow starts at 5 deg, below its 15 deg limit
    folder = mot_folder(**{"P01_reach_1.mot": mot_text(q_deg)})
    (outcome,) = evaluate(folder, "ln,qp").outcomes
    ln = next(n for n in outcome.notes if n.startswith("ln: "))
    qp = next(n for n in outcome.notes if n.startswith("qp: "))
    assert "start posture (frame 0) outside the joint limits: elbow_flexion = 5.0 deg" in ln
    assert "start projected into the limits (hard-limit method)" in qp
    assert "projected" not in ln
    code, _, err = cli("evaluate", folder, "--out", tmp_path / "out", "--methods", "ln,qp",
                       "--no-figures", "--quiet")  # fmt: skip
    assert code == 0 and "elbow_flexion = 5.0 deg outside [15.0, 140.0]" in err
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert (
        "qp: start posture (frame 0) outside the joint limits: elbow_flexion = 5.0 deg" in summary
    )
