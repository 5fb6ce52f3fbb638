"""The mocap pipeline on real UE ADL data: calibration, one trial, lab orientation, bad input."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import hand_cluster_spread, require_data

from rhubm_qp import UpperBodyModel
from rhubm_qp.body.subject_from_data import subject_from_static
from rhubm_qp.datasets import UEADL, align_processed
from rhubm_qp.datasets.io import MarkerTrial, read_vicon_csv
from rhubm_qp.datasets.mocap import (
    calibrate,
    cluster_fits,
    functional_shoulder,
    measure_motion,
    ue_adl_markerset,
)

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "ue_adl"
HAND = ("RHAN1", "RHAN2", "RHAN3", "RHAN4")


@pytest.fixture(scope="module")
def dataset() -> UEADL:
    require_data(DATA / "ADL003")
    return UEADL(DATA)


@pytest.fixture(scope="module")
def drink(dataset: UEADL):
    return dataset.load("ADL003", "drink", 1)


def test_static_calibration_of_adl003(dataset: UEADL) -> None:
    setup = dataset.setup("ADL003")
    cal = setup.calibration
    assert cal.up_source == "lab axis +Z"
    assert cal.gh_method == "SCoRE" and cal.score is not None and cal.score.rms < 0.015
    lengths = cal.static_lengths
    # PROVENANCE's cross-check: epicondyle midpoint to styloid midpoint 275 mm
    assert lengths["forearm"] == pytest.approx(0.275, abs=0.002)
    # the GH centre lies below the acromion cluster, not at the tubercle marker's height
    drop = (cal.references["acromion"].mean(axis=0) - cal.gh_static) @ cal.up
    assert 0.03 < drop < 0.09
    subject = setup.subject_info.subject
    assert subject.upper_arm == pytest.approx(lengths["upper_arm"])
    assert setup.subject_info.sources["upper_arm"] == "static"
    assert setup.subject_info.tape["upper_arm"] == pytest.approx(0.315)


def test_one_trial_meets_the_residual_and_elbow_criteria(drink) -> None:
    fit = drink.fit
    assert np.median(fit.elbow_error) < 0.03 and np.median(fit.wrist_error) < 0.03
    assert np.median(fit.hand_angle_error) < np.deg2rad(10.0)
    assert not drink.flags.any()
    table = drink.processed_angles()
    align = align_processed(drink.raw, table)
    assert align.r > 0.95 and align.offset == 57  # PROVENANCE: ADL003 DR1 offset 57
    theirs = table.column("elbow flexion-extension")
    ours = drink.q[align.offset : align.offset + table.n_rows, 6]
    assert np.corrcoef(ours, theirs)[0, 1] >= 0.95


def test_measured_angles_are_continuous_and_finite(drink) -> None:
    assert np.all(np.isfinite(drink.q))
    step = np.abs(np.diff(drink.q, axis=0)).max(axis=0)
    assert np.all(step < np.deg2rad(10.0)), np.rad2deg(step)
    # the hand trajectory (forward kinematics of these angles) follows the hand cluster's own
    # markers: they stay put in the hand frame within 15 mm (st.d.) through the whole drink
    assert hand_cluster_spread(drink) < 0.015
    assert hand_cluster_spread(drink, drink.hand[::-1]) > 0.05


def test_loading_a_trial_after_the_setup_calibrates_nothing(
    dataset: UEADL, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Once an arm is set up, loading one of its trials builds no setup again and reads one
    file: a count of the work, not a wall time (the timing is benchmarks/bench_load.py's)."""
    from rhubm_qp.datasets.ue_adl import view

    dataset.setup("ADL003")  # the calibration is cached per participant
    calls: dict[str, list[object]] = {"build_setup": [], "read_trial": []}
    for name in calls:
        original = getattr(view, name)

        def counted(*args, _name=name, _original=original, **kwargs):
            calls[_name].append(args[0])
            return _original(*args, **kwargs)

        monkeypatch.setattr(view, name, counted)
    trial = dataset.load("ADL003", "forward_reach", 1)
    assert trial.q.shape == (348, 10)
    assert calls["build_setup"] == []
    assert [Path(str(p)).name for p in calls["read_trial"]] in ([], ["ADL003FR1.csv.gz"])


def _turned(trial: MarkerTrial, rot: np.ndarray, shift: np.ndarray) -> MarkerTrial:
    return dataclasses.replace(trial, positions=trial.positions @ rot.T + shift)


def test_the_lab_orientation_does_not_change_the_angles() -> None:
    require_data(DATA / "ADL003")
    static = read_vicon_csv(DATA / "ADL003" / "ADL003_static.csv.gz")
    trial = read_vicon_csv(DATA / "ADL003" / "ADL003FR1.csv.gz")
    # A lab with Y up whose participant faces its -X axis, origin elsewhere.
    c, s = np.cos(2.2), np.sin(2.2)
    about_up = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    z_to_y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    rot = z_to_y @ about_up
    shift = np.array([2.0, -1.0, 0.5])
    results = []
    markerset = ue_adl_markerset("R")
    for st, tr in ((static, trial), (_turned(static, rot, shift), _turned(trial, rot, shift))):
        cal = calibrate(st, markerset)
        cal = cal.with_score(functional_shoulder(cal, [cluster_fits(tr.positions, tr.names, cal)]))
        model = UpperBodyModel(subject_from_static(cal.static_lengths).subject)
        results.append((cal, measure_motion(tr, cal, model, lowpass_hz=10.0)))
    (_, a), (cal_b, b) = results
    assert cal_b.up_source == "lab axis +Y"
    # what the model is fitted to is the same to rounding ...
    for name in ("shoulder", "elbow", "wrist"):
        np.testing.assert_allclose(getattr(b.targets, name), getattr(a.targets, name), atol=1e-9)
    for name in ("humerus", "forearm", "hand"):
        np.testing.assert_allclose(b.targets.rotations[name], a.targets.rotations[name], atol=1e-9)
    # ... and the angles to the solver's tolerance
    np.testing.assert_allclose(b.q, a.q, atol=1e-3)


def _with_nan(trial: MarkerTrial, names, frames: slice) -> MarkerTrial:
    pos = trial.positions.copy()
    pos[frames, [trial.index(n) for n in names]] = np.nan
    return dataclasses.replace(trial, positions=pos)


def test_an_occluded_cluster_and_empty_frames_are_flagged_not_crashed(dataset: UEADL) -> None:
    setup = dataset.setup("ADL003")
    raw = read_vicon_csv(DATA / "ADL003" / "ADL003DR1.csv.gz")
    occluded = slice(200, 230)  # 30 frames: longer than the 10-frame gap cap
    cases = {
        "hand cluster": _with_nan(raw, HAND, occluded),
        "two of four": _with_nan(raw, HAND[:2], occluded),
        "one of four": _with_nan(raw, HAND[:1], occluded),
        "all markers": _with_nan(raw, raw.names, occluded),
    }
    for label, trial in cases.items():
        motion = measure_motion(trial, setup.calibration, setup.model, lowpass_hz=10.0)
        assert np.all(np.isfinite(motion.q)), label
        flagged = np.flatnonzero(motion.flags)
        if label == "one of four":  # three markers still define the hand's pose
            assert flagged.size == 0, label
        else:
            np.testing.assert_array_equal(flagged, np.arange(200, 230), err_msg=label)
        if label == "hand cluster":
            assert np.isnan(motion.fit.hand_angle_error[occluded]).all()
            assert np.all(np.isfinite(motion.fit.elbow_error[occluded]))


def test_short_gaps_are_filled_and_counted(dataset: UEADL) -> None:
    setup = dataset.setup("ADL003")
    raw = read_vicon_csv(DATA / "ADL003" / "ADL003DR1.csv.gz")
    trial = _with_nan(raw, ("RLAR2", "RUAR1"), slice(300, 306))  # 6 frames: under the cap
    motion = measure_motion(trial, setup.calibration, setup.model, lowpass_hz=10.0)
    assert motion.kinematics.filled.sum() == 12 and not motion.flags.any()
