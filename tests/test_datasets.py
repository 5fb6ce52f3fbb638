"""The UE ADL dataset view (and the box-lifting loader) on the shipped data and on copies of it
laid out as other participants of the database would be."""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import hand_cluster_in_hand_frame, hand_cluster_spread, require_data

import rhubm_qp
from rhubm_qp.datasets import (
    TASKS,
    UEADL,
    DatasetError,
    MissingStaticTrialError,
    load_box_lifting,
)
from rhubm_qp.exceptions import RhubmError

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
UE = SHARED / "ue_adl"
BOX = SHARED / "pyomeca_boxlifting"


@pytest.fixture(scope="module")
def ue() -> Path:
    require_data(UE / "ADLinfo.xlsx")
    return UE


def test_layout_participants_tasks_and_filters(ue: Path) -> None:
    ds = UEADL(ue)
    assert ds.participants == tuple(f"ADL00{i}" for i in range(1, 9))
    files = ds.trial_files()
    assert len(files) == 64 and {f.side for f in files} == {"R"}
    assert {f.task for f in files} == set(TASKS.values())
    picked = ds.trial_files(participants=["ADL002"], tasks=["drink"])
    assert [(f.participant, f.task, f.number) for f in picked] == [
        ("ADL002", "drink", 1),
        ("ADL002", "drink", 2),
    ]
    assert all(f.angles_path is not None for f in files)
    trials = list(ds.trials(participants=["ADL002"], tasks=["forward_reach"]))
    assert [t.number for t in trials] == [1, 2]
    with pytest.raises(DatasetError, match="ADL999"):
        ds.trial_files(participants=["ADL999"])
    with pytest.raises(DatasetError, match="unknown task"):
        ds.trial_files(tasks=["juggling"])
    with pytest.raises(DatasetError, match="no trial"):
        ds.load("ADL002", "drink", 7)


def test_a_trial_has_the_promised_attributes(ue: Path) -> None:
    trial = UEADL(ue).load("ADL002", "forward_reach", 1)
    n = trial.time.shape[0]
    assert (trial.participant, trial.task, trial.number, trial.side) == (
        "ADL002",
        "forward_reach",
        1,
        "R",
    )
    assert isinstance(trial.subject, rhubm_qp.Subject)
    assert isinstance(trial.model, rhubm_qp.UpperBodyModel)
    assert trial.q.shape == (n, 10) and trial.flags.shape == (n,)
    assert trial.flags.dtype == bool
    for name in ("elbow_error", "wrist_error", "hand_angle_error"):
        assert getattr(trial.fit, name).shape == (n,)
    assert trial.hand.shape == (n, 4, 4)
    # the hand trajectory is where the hand cluster's markers are: they keep their place in
    # the hand frame within 1 cm (st.d.), 4-12 cm from the palm centre; the same trajectory
    # run backwards does not hold them (the check can fail)
    spread = hand_cluster_spread(trial)
    assert spread < 0.01
    assert hand_cluster_spread(trial, trial.hand[::-1]) > 5 * spread
    reach = np.linalg.norm(hand_cluster_in_hand_frame(trial).mean(axis=0), axis=1)
    assert np.all((0.03 < reach) & (reach < 0.12))
    np.testing.assert_allclose(np.diff(trial.time), 0.01)
    meta = trial.metadata
    assert meta["gh_method"] == "SCoRE" and meta["max_gap_frames"] == 10
    assert meta["subject_sources"]["height"] == "ADLinfo"
    assert meta["subject_sources"]["upper_arm"] == "static"


def _mirror_csv(src: Path, dst: Path, pid: str) -> None:
    """Write a Vicon CSV whose participant is mirrored: x negated, R/L marker names swapped."""
    lines = gzip.decompress(src.read_bytes()).decode("utf-8-sig").splitlines()
    names = lines[2].split(",")
    swap = {"R": "L", "L": "R"}
    for j, cell in enumerate(names):
        if ":" in cell:
            short = cell.split(":", 1)[1]
            if short[0] in swap and short != "STRN":
                short = swap[short[0]] + short[1:]
            names[j] = f"{pid}:{short}"
    lines[2] = ",".join(names)
    for k in range(5, len(lines)):
        cells = lines[k].split(",")
        for j in range(2, len(cells), 3):
            if cells[j]:
                cells[j] = repr(-float(cells[j]))
        lines[k] = ",".join(cells)
    dst.write_text("\ufeff" + "\n".join(lines) + "\n", encoding="utf-8")


def test_other_participants_defaults_left_arm_and_a_missing_static(
    ue: Path, tmp_path: Path
) -> None:
    shutil.copy(ue / "ADLinfo.xlsx", tmp_path / "ADLinfo.xlsx")
    # ADL020 has an ADLinfo row with empty cells; give it ADL003's recordings, the right arm
    # as shipped (gzipped) and a mirrored copy as its left arm (plain .csv).
    sub = tmp_path / "ADL020"
    sub.mkdir()
    src = ue / "ADL003"
    shutil.copy(src / "ADL003_static.csv.gz", sub / "ADL020_static.csv.gz")
    shutil.copy(src / "ADL003FR1.csv.gz", sub / "ADL020FR1.csv.gz")
    _mirror_csv(src / "ADL003FR1.csv.gz", sub / "ADL020FL1.csv", "ADL020")
    bad = tmp_path / "ADL021"
    bad.mkdir()
    shutil.copy(src / "ADL003DR1.csv.gz", bad / "ADL021DR1.csv.gz")

    ds = UEADL(tmp_path)
    assert ds.participants == ("ADL020", "ADL021")
    right = ds.load("ADL020", "forward_reach", 1)
    assert right.metadata["subject_sources"]["height"].startswith("default")
    assert right.metadata["subject_sources"]["mass"].startswith("default")
    assert any("height missing" in note for note in right.metadata["notes"])
    assert right.subject.height == pytest.approx(
        (right.subject.upper_arm + right.subject.forearm) / (0.186 + 0.146)
    )
    assert np.median(right.fit.wrist_error) < 0.03

    # The mirrored static trial as the left arm's static: copy it too, then compare.
    _mirror_csv(src / "ADL003_static.csv.gz", sub / "ADL020_static_left.csv", "ADL020")
    left_ds = UEADL(tmp_path, side="L")
    (sub / "ADL020_static.csv.gz").rename(sub / "right_static.csv.gz")
    (sub / "ADL020_static_left.csv").rename(sub / "ADL020_static.csv")
    left = left_ds.load("ADL020", "forward_reach", 1)
    assert left.side == "L"
    np.testing.assert_allclose(left.q, right.q, atol=1e-3)  # the same arm, mirrored

    with pytest.raises(MissingStaticTrialError, match="no static trial") as info:
        ds.load("ADL021", "drink", 1)
    assert isinstance(info.value, RhubmError)


def test_box_lifting_torso_from_pelvis_and_thorax() -> None:
    require_data(BOX / "markers_analogs.c3d")
    motion = load_box_lifting(BOX)
    assert motion.q.shape == (580, 10) and np.all(np.isfinite(motion.q))
    ok = ~motion.flags
    assert ok.mean() > 0.7
    np.testing.assert_allclose(motion.q[:, :3], motion.torso_measured, atol=1e-12)
    # residual report: the arm fits to a few centimetres (the girdle is not modelled)
    assert np.median(motion.fit.elbow_error[ok]) < 0.04
    assert np.median(motion.fit.wrist_error[ok]) < 0.05
    assert np.median(motion.fit.hand_angle_error[ok]) < np.deg2rad(10.0)
    # standing, bending to lift: the thorax pitches relative to the pelvis over > 10 degrees
    assert np.ptp(motion.torso_measured[ok, 1]) > np.deg2rad(10.0)
