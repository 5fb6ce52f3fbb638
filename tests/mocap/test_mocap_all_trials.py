"""Every shipped UE ADL trial, both arms (128): loads, <= 1 % of frames flagged, elbow and wrist
within 3 cm and hand within 10 degrees (medians), and our elbow flexion against the database's
own processed elbow angle (r >= 0.95; for the left arm on >= 95 % of its trials, as the issue
asks). All trials are loaded once per session and summarised (:func:`shipped`).

Known exceptions, each checked for its stated cause rather than skipped:

* ADL004 CR1: its processed file does not belong to the raw trial (finger-velocity alignment
  r = 0.21; the file's angles hardly move while the raw hand travels 0.5 m), so there is
  nothing to correlate with.
* ADL008 comb hair, both arms (CR1, CR2: r = 0.93, 0.92; CL1, CL2: 0.95, 0.94). The database's
  elbow angle behaves as if its humerus axis ran from the elbow to a point straight below the
  acromion cluster; ours runs to the SCoRE GH centre, about 2 cm in front of that. In these
  trials the arm is elevated above 100 degrees for most of the task, where the two axes differ
  most. Recomputing the elbow angle from the markers with an acromion-based axis gives r > 0.95
  again, which the test checks: the gap is the shoulder-centre convention, not the fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import require_data

from rhubm_qp.body.model import JOINT_NAMES
from rhubm_qp.datasets import UEADL, align_processed
from rhubm_qp.datasets.mocap import cluster_fits

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "ue_adl"
NOT_MATCHING = {("ADL004", "comb_hair", 1, "R")}
CONVENTION = {("ADL008", "comb_hair", n, s) for n in (1, 2) for s in ("R", "L")}


@dataclass(frozen=True)
class Summary:
    """What the tests check of one loaded trial."""

    key: tuple[str, str, int, str]
    flagged: float
    reasons: tuple[str, ...]
    elbow_mm: float
    wrist_mm: float
    hand_deg: float
    finite: bool
    max_step_deg: float
    below: np.ndarray
    above: np.ndarray
    align_r: float
    elbow_r: float
    geometric_r: float


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cos = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def _summary(ds: UEADL, trial) -> Summary:
    key = (trial.participant, trial.task, trial.number, trial.side)
    fit = trial.fit
    table = trial.processed_angles()
    align = align_processed(trial.raw, table, marker=f"{trial.side}FTP")
    rows = slice(align.offset, align.offset + table.n_rows)
    theirs = table.column("elbow flexion-extension")
    geometric = float("nan")
    if key in CONVENTION:
        pts = trial.motion.kinematics.points
        cal = ds.setup(trial.participant, trial.side).calibration
        # 60 mm below the acromion cluster's centre (static trial), carried by the cluster
        below = cal.references["acromion"].mean(axis=0) - 0.06 * cal.up
        acromion = cluster_fits(trial.raw.positions, trial.raw.names, cal)["acromion"].apply(below)
        elbow = np.pi - _angle(acromion - pts["elbow"], pts["wrist"] - pts["elbow"])
        geometric = float(np.corrcoef(elbow[rows], theirs)[0, 1])
    return Summary(
        key=key,
        flagged=float(trial.flags.mean()),
        reasons=tuple(trial.motion.flag_reasons()),
        elbow_mm=float(np.median(fit.elbow_error)) * 1e3,
        wrist_mm=float(np.median(fit.wrist_error)) * 1e3,
        hand_deg=float(np.rad2deg(np.median(fit.hand_angle_error))),
        finite=bool(np.all(np.isfinite(trial.q))),
        max_step_deg=float(np.rad2deg(np.abs(np.diff(trial.q, axis=0)).max())),
        below=(trial.q < trial.model.lower).sum(axis=0),
        above=(trial.q > trial.model.upper).sum(axis=0),
        align_r=align.r,
        elbow_r=float(np.corrcoef(trial.q[rows, 6], theirs)[0, 1]),
        geometric_r=geometric,
    )


@pytest.fixture(scope="session")
def shipped() -> dict[str, list[Summary]]:
    """Every shipped trial of both arms, loaded once and summarised."""
    require_data(DATA / "ADLinfo.xlsx")
    out = {}
    for side in ("R", "L"):
        ds = UEADL(DATA, side=side)
        out[side] = [_summary(ds, trial) for trial in ds.trials()]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("side", ["R", "L"])
def test_every_shipped_trial_meets_the_criteria(shipped, side) -> None:
    trials = shipped[side]
    assert len(trials) == 64
    failures = []
    report: dict[str, list[list[float]]] = {}
    for s in trials:
        report.setdefault(s.key[1], []).append([s.elbow_mm, s.wrist_mm, s.hand_deg])
        if not (s.elbow_mm < 30 and s.wrist_mm < 30 and s.hand_deg < 10.0):
            failures.append(f"{s.key}: elbow {s.elbow_mm:.1f} mm, wrist {s.wrist_mm:.1f} mm")
        if s.flagged > 0.01 and not any("fewer than 3 markers" in r for r in s.reasons):
            failures.append(f"{s.key}: {s.flagged:.1%} flagged: {s.reasons}")
        if s.flagged > 0.05:  # an occluded cluster explains some frames, not a tenth of a trial
            failures.append(f"{s.key}: {s.flagged:.1%} flagged (at most 5 %): {s.reasons}")
        assert s.finite, s.key
        assert s.max_step_deg < 15.0, s.key
    assert np.mean([s.flagged for s in trials]) <= 0.01  # of all frames (0 on the shipped data)
    below = np.sum([s.below for s in trials], axis=0)
    above = np.sum([s.above for s in trials], axis=0)
    lines = [
        f"{task}: median elbow/wrist [mm], hand [deg] = {np.round(np.median(v, axis=0), 1)}"
        for task, v in report.items()
    ]
    lines += [
        f"{n}: below {lo}, above {hi}" for n, lo, hi in zip(JOINT_NAMES, below, above, strict=True)
    ]
    print("\n".join(lines))
    assert not failures, "\n".join(failures)


@pytest.mark.slow
@pytest.mark.parametrize("side", ["R", "L"])
def test_elbow_against_the_database_processed_angle(shipped, side) -> None:
    trials = shipped[side]
    low = []
    for s in trials:
        if s.key in NOT_MATCHING:
            assert s.align_r < 0.5, s.key  # still broken: then this exception is stale
            continue
        assert s.align_r > 0.85, s.key  # 0.89-1.00 on the others (ADL003 FL1 0.89)
        if s.key in CONVENTION:
            assert s.elbow_r > 0.90, (s.key, s.elbow_r)
            assert s.geometric_r > 0.95, (s.key, s.geometric_r)
        if s.elbow_r < 0.95:
            low.append(s.key)
    # right arm: every trial but the stated exceptions; left arm: >= 95 % of the trials
    assert set(low) <= CONVENTION, low
    assert len(low) <= 0.05 * len(trials), low
