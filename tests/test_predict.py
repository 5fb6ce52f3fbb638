"""``rhubm-qp predict`` and ``rhubm_qp.predict``: real round trips (a measured trial's hand
written as a HAND CSV, predicted from height and mass, compared with the measured angles),
waypoints, reach, mirroring and position-only tracking."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

import rhubm_qp
from rhubm_qp.body.joints import JOINT_NAMES
from rhubm_qp.cli import main
from rhubm_qp.exceptions import UnreachableHandError
from rhubm_qp.prediction import (
    check_reach,
    hand_path,
    minimum_jerk,
    read_hand_csv,
    waypoint_path,
    write_hand_csv,
)
from rhubm_qp.prediction.hand_input import MIRROR, angle_between

ARM = slice(3, 10)


def _measured(side: str = "R", task: str = "drink", pid: str = "ADL003"):
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    trial = load_trial(open_dataset(require_data(UE_ADL)), pid, task, 1, side, resolve_cache(None))
    valid = ~np.asarray(trial.flags, bool)
    start = int(np.argmax(valid))
    return trial, start, valid[start:]


def _hand_file(tmp_path: Path, side: str = "R", position_only: bool = False, task: str = "drink"):
    """The measured hand of a trial as a user's HAND CSV (a left hand un-mirrored)."""
    trial, start, valid = _measured(side, task)
    h = trial.hand[start:]
    path = hand_path(
        trial.time[start:], h[:, :3, 3], rotation=None if position_only else h[:, :3, :3]
    )
    if side == "L":
        path = path.mirrored()
    file = tmp_path / f"hand_{side}{'_pos' if position_only else ''}.csv"
    write_hand_csv(file, path)
    return file, trial, start, valid


def _angles(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], dtype=float)


def _arm_rms_deg(q: np.ndarray, q_meas: np.ndarray, valid: np.ndarray) -> float:
    d = q[valid] - q_meas[valid]
    return float(np.rad2deg(np.sqrt(np.mean(d**2, axis=0)))[ARM].mean())


def test_round_trip_from_height_and_mass_through_the_cli(tmp_path, capsys):
    """A measured trial's hand pose in, height and mass only: every frame converges, the hand
    is reached, no frame outside the limits or over the speed limits, and the angles are within
    the issue's 8 deg of the measured ones (the shipped prior has seen this person, so this is
    no accuracy claim: the LOPO numbers in the README are)."""
    file, trial, start, valid = _hand_file(tmp_path)
    out = tmp_path / "out"
    s = trial.subject
    argv = ["predict", str(file), "--out", str(out), "--height", str(s.height)]
    code = main([*argv, "--mass", str(s.mass), "--figures", "none", "--task", "drink"])
    assert code == 0, capsys.readouterr().err
    header, table = _angles(out / "angles.csv")
    assert header == ["time", *JOINT_NAMES]
    q = table[:, 1:]
    q_meas = np.asarray(trial.q)[start:]
    np.testing.assert_allclose(table[:, 0], trial.time[start:], atol=1e-12)
    assert _arm_rms_deg(q, q_meas, valid) < 8.0  # the bound for height and mass only
    # the achieved hand (forward kinematics of angles.csv, independent of the tracker's
    # bookkeeping) is on the target within the tolerances
    from rhubm_qp.body.stature import UE_ADL_RATIOS

    lengths = {f: r * s.height for f, r in UE_ADL_RATIOS.items()}
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(s.height, s.mass, **lengths))
    pose = model.hand_pose(q)
    target = trial.hand[start:]
    assert np.max(np.linalg.norm(pose[:, :3, 3] - target[:, :3, 3], axis=1)) < 1.05e-3
    assert np.rad2deg(angle_between(pose[:, :3, :3], target[:, :3, :3])).max() < 1.05
    with (out / "hand.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == q.shape[0] and all(r["converged"] == "1" for r in rows)
    np.testing.assert_allclose([float(r["x_achieved"]) for r in rows], pose[:, 0, 3], atol=1e-9)
    # its errors in the units its header says: mm, and degrees (scipy's angle of R_a^T R_t)
    from scipy.spatial.transform import Rotation

    miss = np.linalg.norm(pose[:, :3, 3] - target[:, :3, 3], axis=1) * 1e3
    turn = Rotation.from_matrix(np.swapaxes(pose[:, :3, :3], 1, 2) @ target[:, :3, :3])
    # (written to 6 decimals; the first frame's 0.005 deg would be 0.00009 in radians)
    np.testing.assert_allclose([float(r["position_error_mm"]) for r in rows], miss, atol=1.5e-6)
    got = [float(r["angle_error_deg"]) for r in rows]
    expected = np.rad2deg(turn.magnitude())
    assert expected.max() > 1e-3
    np.testing.assert_allclose(got, expected, atol=5e-6)  # the two logs differ near 0
    summary = (out / "summary.md").read_text()
    assert "frames outside the anatomical joint limits: 0" in summary
    assert "frames over the joint speed limits: 0" in summary
    assert "upper arm: 0.2928 m (estimated from the height (ue_adl ratios))" in summary
    assert "task: `drink`" in summary
    for name in ("model.osim", "model.xml", "prediction_rhubm.mot", "prediction.mot"):
        assert (out / name).stat().st_size > 0
    # the .mot of the model's own coordinates holds angles.csv (degrees or radians as declared)
    from rhubm_qp.datasets.io import read_mot

    mot = read_mot(out / "prediction_rhubm.mot")
    np.testing.assert_allclose(mot.values, q, atol=1e-6)


def test_given_lengths_are_used_and_improve_the_prediction(tmp_path):
    """All five calibrated lengths given: closer to the measured angles than height and mass
    with Winter's ratios, and every length is reported as given."""
    trial, start, valid = _measured()
    s = trial.subject
    h = trial.hand[start:]
    path = hand_path(trial.time[start:], h[:, :3, 3], rotation=h[:, :3, :3])
    lengths = dict(
        upper_arm=s.upper_arm,
        forearm=s.forearm,
        hand_length=s.hand,
        shoulder_width=2 * s.shoulder_offset,
        torso_height=s.torso_height,
    )
    given = rhubm_qp.predict(path, height=s.height, mass=s.mass, **lengths)
    cold = rhubm_qp.predict(path, height=s.height, mass=s.mass, ratios="winter")
    assert given.model.subject.lengths == pytest.approx(s.lengths)
    assert set(given.length_sources.values()) == {"given"}
    q_meas = np.asarray(trial.q)[start:]
    assert _arm_rms_deg(given.q, q_meas, valid) < 8.0
    assert _arm_rms_deg(given.q, q_meas, valid) < _arm_rms_deg(cold.q, q_meas, valid)


def test_left_arm_round_trip_mirrors_in_and_out(tmp_path, capsys):
    """A left hand given in the base frame (negative z) is mirrored into the right-arm model:
    the angles are the measured left arm's (anatomical sense), the achieved hand in hand.csv is
    back in the given frame (negative z, on the target)."""
    file, trial, start, valid = _hand_file(tmp_path, side="L")
    given = read_hand_csv(file)
    assert np.median(given.position[:, 2]) < 0
    out = tmp_path / "left"
    s = trial.subject
    code = main(
        [
            "predict",
            str(file),
            "--out",
            str(out),
            "--side",
            "L",
            "--height",
            str(s.height),
            "--mass",
            str(s.mass),
            "--figures",
            "none",
        ]
    )
    assert code in (0, 1), capsys.readouterr().err
    _, table = _angles(out / "angles.csv")
    assert _arm_rms_deg(table[:, 1:], np.asarray(trial.q)[start:], valid) < 8.0
    with (out / "hand.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    achieved = np.array([[float(r[f"{c}_achieved"]) for c in "xyz"] for r in rows])
    np.testing.assert_allclose(achieved, given.position, atol=1.5e-3)
    assert sum(r["converged"] == "1" for r in rows) >= 0.99 * len(rows)


def test_position_only_estimates_the_orientation_and_holds_the_palm(tmp_path):
    """No quaternion: the orientation is estimated from the prior's lookup table (near the
    measured one), the palm centre is reached within 1 mm, and hand.csv has no orientation
    error for it; ``orientation="free"`` drops the hand task's orientation rows instead."""
    from rhubm_qp.ik.cold_start import position_only_method
    from rhubm_qp.tasks import HandPositionTask

    trial, start, valid = _measured()
    s = trial.subject
    path = hand_path(trial.time[start:], trial.hand[start:, :3, 3])
    p = rhubm_qp.predict(path, height=s.height, mass=s.mass)
    assert p.position_only and np.all(np.isnan(p.angle_error))
    assert "lookup table" in p.notes[0]
    off = np.rad2deg(angle_between(p.targets[:, :3, :3], trial.hand[start:, :3, :3]))
    assert np.median(off) < 25.0  # the shipped table has seen this person: a loose bound
    assert p.result.converged.mean() >= 0.99
    assert np.max(p.position_error[p.result.converged]) <= 1.0e-3 + 1e-9
    q_meas = np.asarray(trial.q)[start:]
    assert _arm_rms_deg(p.q, q_meas, valid) < 14.0
    method = position_only_method(rhubm_qp.ik.get_method("qp_human"))
    hands = [t for t in method.tasks if isinstance(t, HandPositionTask)]
    assert len(hands) == 1 and hands[0].hard and hands[0].cost.shape == (3,)
    assert method.tracks_orientation is False
    free = rhubm_qp.predict(path, height=s.height, mass=s.mass, orientation="free")
    assert free.result.converged.mean() >= 0.99
    assert np.max(free.position_error[free.result.converged]) <= 1.0e-3 + 1e-9


def test_the_learned_ratios_are_the_shipped_peoples():
    """UE_ADL_RATIOS are the means over the 16 arms of the shipped people's static-trial
    lengths, recomputed here from the data."""
    from rhubm_qp.body.stature import UE_ADL_RATIOS, learned_ratios

    subjects = [
        _measured(side, "drink", f"ADL00{k}")[0].subject for k in range(1, 9) for side in "RL"
    ]
    got = learned_ratios(subjects)
    assert got == pytest.approx(UE_ADL_RATIOS, abs=5e-5)


def test_waypoints_are_passed_within_1_mm_and_1_deg(tmp_path, capsys):
    """Rest, cup, mouth and back of a measured drink: the minimum-jerk path is predicted and
    the achieved hand passes every waypoint at its time within 1 mm and 1 deg."""
    trial, start, _ = _measured()
    h = trial.hand[start:]
    t = trial.time[start:]
    picks = [0, 250, 420, 700]
    rows = hand_path(t[picks] - t[0], h[picks, :3, 3], rotation=h[picks, :3, :3])
    file = tmp_path / "waypoints.csv"
    write_hand_csv(file, rows)
    out = tmp_path / "wp"
    s = trial.subject
    code = main(
        [
            "predict",
            "--waypoints",
            str(file),
            "--out",
            str(out),
            "--height",
            str(s.height),
            "--mass",
            str(s.mass),
            "--rate",
            "50",
            "--figures",
            "none",
        ]
    )
    assert code == 0, capsys.readouterr().err
    with (out / "hand.csv").open() as handle:
        table = list(csv.DictReader(handle))
    times = np.array([float(r["time"]) for r in table])
    assert np.allclose(np.diff(times), 0.02, atol=0.02 * 0.5)  # about 50 Hz
    for k, tw in enumerate(rows.time):
        i = int(np.argmin(np.abs(times - tw)))
        assert abs(times[i] - tw) < 1e-9  # each waypoint is a frame, at its own time
        achieved = np.array([float(table[i][f"{c}_achieved"]) for c in "xyz"])
        assert np.linalg.norm(achieved - rows.position[k]) <= 1.0e-3
        assert float(table[i]["angle_error_deg"]) <= 1.0


def test_minimum_jerk_path_is_flash_and_hogans():
    """s(tau) of Flash and Hogan: 0, 1/2, 1 at 0, 1/2, 1; the hand at rest at each waypoint
    (finite-difference velocity and acceleration ~0); the orientation on the geodesic."""
    assert minimum_jerk(np.array([0.0, 0.5, 1.0])) == pytest.approx([0.0, 0.5, 1.0])
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec([[0, 0, 0], [0, 0, np.pi / 2], [np.pi / 3, 0, 0]]).as_matrix()
    pts = np.array([[0.3, 0.0, 0.2], [0.5, 0.2, 0.1], [0.2, 0.4, 0.0]])
    path, index = waypoint_path(hand_path([0.0, 1.0, 2.5], pts, rotation=rot), rate=1000.0)
    assert index.tolist() == [0, 1000, 2500]
    np.testing.assert_allclose(path.position[index], pts, atol=1e-12)
    np.testing.assert_allclose(path.rotation[index], rot, atol=1e-12)
    v = np.gradient(path.position, path.time, axis=0)
    assert np.abs(v[index[1]]).max() < 1e-3 and np.abs(v[500]).max() > 0.3
    # halfway through the first segment: half way in position, 45 deg about z
    np.testing.assert_allclose(path.position[500], pts[0] + 0.5 * (pts[1] - pts[0]), atol=1e-12)
    half = Rotation.from_matrix(path.rotation[500]).as_rotvec()
    np.testing.assert_allclose(half, [0, 0, np.pi / 4], atol=1e-9)
    # the peak speed of a minimum-jerk segment is 15/8 of the mean speed
    seg = np.linalg.norm(v[:1000], axis=1)
    assert seg.max() == pytest.approx(1.875 * np.linalg.norm(pts[1] - pts[0]), rel=1e-3)


def test_reach_matches_the_triangle_inequality():
    """Along the upright shoulder's own direction from the lumbar base the torso cannot bring
    the shoulder closer than |s0| (it turns about the base), so the excess is exactly
    |p| - |s0| - L; a posture's own wrist is within reach."""
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.75, 70))
    s0 = model.landmarks(np.zeros(10))["shoulder"]
    arm = model.subject.upper_arm + model.subject.forearm
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :3, 3] = [
        s0 / np.linalg.norm(s0) * (np.linalg.norm(s0) + arm + d) for d in (0.15, 0.3, 0.6)
    ]
    check = check_reach(model, poses, position_only=True)
    expected = np.array([0.15, 0.3, 0.6]) - model.subject.hand
    np.testing.assert_allclose(check.excess, expected, atol=1e-6)
    # with the orientation given the wrist is D4 behind the palm along the hand's y axis:
    # the hand's y axis along that direction and the palm D4 short of the wrist, the excess
    # is the wrist's, exactly d (and not d - 2 D4, the wrist taken on the far side)
    u = s0 / np.linalg.norm(s0)
    x = np.cross(u, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    turned = np.tile(np.eye(4), (3, 1, 1))
    turned[:, :3, :3] = np.column_stack([x, u, np.cross(x, u)])
    wrists = [u * (np.linalg.norm(s0) + arm + d) for d in (0.15, 0.3, 0.6)]
    turned[:, :3, 3] = np.array(wrists) - model.hand_length * u
    given = check_reach(model, turned)
    assert given.point == "wrist" and given.reach == pytest.approx(arm)
    np.testing.assert_allclose(given.excess, [0.15, 0.3, 0.6], atol=1e-6)
    q = np.deg2rad([[10, 20, -15, 40, 80, 10, 30, 90, 10, 5], [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]])
    inside = check_reach(model, model.hand_pose(q))
    assert np.all(inside.excess <= 1e-9) and inside.first is None


def test_unreachable_path_exits_2_naming_the_frame(tmp_path, capsys):
    """A path whose frame 3 is 0.4 m too far: exit 2, the frame and the excess named, nothing
    written; --allow-unreachable tracks it (exit 1) and flags those frames in hand.csv."""
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.75, 70))
    q = np.zeros((6, 10))
    q[:, 4] = np.deg2rad(90)  # arm raised sideways: the palm straight out to the right
    pose = model.hand_pose(q)
    pose[3:, 2, 3] += 0.4
    file = tmp_path / "far.csv"
    write_hand_csv(file, hand_path(np.arange(6) * 0.01, pose[:, :3, 3], rotation=pose[:, :3, :3]))
    out = tmp_path / "out"
    argv = ["predict", str(file), "--out", str(out), "--height", "1.75", "--mass", "70"]
    assert main([*argv, "--figures", "none"]) == 2
    err = capsys.readouterr().err
    assert "frame 3 (t = 0.03 s, line 5)" in err and "mm beyond the arm's reach" in err
    assert "3 of 6 frames" in err
    assert not out.exists()
    excess = float(err.split(") is ")[1].split(" mm")[0])
    # independent: the nearest of 20000 random torso postures within the anatomical ranges,
    # for the model the command built (lengths from the learned ratios)
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges
    from rhubm_qp.prediction import person

    model = rhubm_qp.UpperBodyModel(person(height=1.75, mass=70)[0])

    r = anatomical_ranges()
    torso = np.zeros((20000, 10))
    torso[:, :3] = np.random.default_rng(0).uniform(r.lower[:3], r.upper[:3], (20000, 3))
    shoulders = model.landmarks(torso)["shoulder"]
    wrist = pose[3, :3, 3] + model.hand_length * pose[3, :3, 1]
    arm = model.subject.upper_arm + model.subject.forearm
    brute = (np.linalg.norm(shoulders - wrist, axis=1).min() - arm) * 1000
    assert brute - 2.0 <= excess <= brute + 0.05  # never more than the sampled nearest
    assert 100.0 < excess < 400.0  # the torso leans toward it
    assert main([*argv, "--figures", "none", "--allow-unreachable"]) == 1
    with (out / "hand.csv").open() as handle:
        reachable = [r["reachable"] for r in csv.DictReader(handle)]
    assert reachable == ["1", "1", "1", "0", "0", "0"]
    with pytest.raises(UnreachableHandError) as info:
        rhubm_qp.predict(file, height=1.75, mass=70)
    assert info.value.frame == 3 and info.value.count == 3


def test_mirroring_a_left_hand_twice_gives_it_back():
    rng = np.random.default_rng(3)
    from scipy.spatial.transform import Rotation

    rot = Rotation.random(5, random_state=4).as_matrix()
    path = hand_path(np.arange(5.0), rng.normal(size=(5, 3)) * 0.3, rotation=rot)
    back = path.mirrored().mirrored()
    np.testing.assert_allclose(back.position, path.position, atol=0)
    np.testing.assert_allclose(back.rotation, path.rotation, atol=1e-15)
    m = path.mirrored()
    assert np.allclose(np.linalg.det(m.rotation), 1.0)
    np.testing.assert_allclose(m.rotation, MIRROR @ rot @ MIRROR)


def test_figures_subject_file_and_start_file(tmp_path, capsys):
    """--figures all draws angles.png, hand_error.png and the video; --subject reads a TOML
    person (its lengths given, the others from the learned ratios); --start takes the first
    row of another prediction's angles.csv and starts there."""
    keys = tmp_path / "keys.csv"
    keys.write_text("time,x,y,z\n0,0.10,-0.05,0.24\n0.5,0.38,0.05,0.20\n1.0,0.12,0.50,0.05\n")
    person = tmp_path / "person.toml"
    person.write_text("[subject]\nheight = 1.75\nmass = 70\nupper_arm = 0.30\nname = 'P1'\n")
    out = tmp_path / "first"
    argv = ["predict", "--waypoints", str(keys), "--subject", str(person), "--rate", "20"]
    assert main([*argv, "--out", str(out), "--figures", "all"]) == 0, capsys.readouterr().err
    for name in ("angles.png", "hand_error.png", "animation.mp4"):
        assert (out / name).stat().st_size > 1000, name
    summary = (out / "summary.md").read_text()
    assert "upper arm: 0.3000 m (given)" in summary
    assert (
        "hand (wrist to palm centre): 0.1028 m (estimated from the height (ue_adl ratios))"
        in summary
    )
    _, first = _angles(out / "angles.csv")
    again = tmp_path / "again"
    start = ["--start", str(out / "angles.csv"), "--figures", "none"]
    assert main([*argv, "--out", str(again), *start]) == 0
    _, second = _angles(again / "angles.csv")
    # started from the first run's first posture (already on the first pose): the same path
    np.testing.assert_allclose(second[:, 1:], first[:, 1:], atol=1e-6)
    assert "start posture: given" in (again / "summary.md").read_text()


def test_the_position_only_orientation_reads_the_frames_of_the_task():
    """One palm position of a drink: the estimate is the rotation nearest to the mean of the
    NEIGHBOURS drink frames of the shipped table nearest to it in arm lengths (found here by
    brute force over the table's own forward kinematics), not of every task; a task the table
    lacks reads every frame."""
    from rhubm_qp.body.subject import Subject
    from rhubm_qp.prior.lookup import SUBJECT_FIELDS
    from rhubm_qp.prior.orientation import NEIGHBOURS, lookup_orientation, nearest_rotation
    from rhubm_qp.prior.shipped import cached_prior

    prior = cached_prior()
    table = prior.lookup
    rel, rot = [], []
    for i, values in enumerate(table.subjects):
        rows = np.nonzero(np.asarray(table.person) == i)[0]
        m = rhubm_qp.UpperBodyModel(Subject(**dict(zip(SUBJECT_FIELDS, values, strict=True))))
        pose = m.hand_pose(table.q[rows])
        s0 = m.landmarks(np.zeros(10))["shoulder"]
        rel.append((rows, (pose[:, :3, 3] - s0) / (m.subject.upper_arm + m.subject.forearm)))
        rot.append((rows, pose[:, :3, :3]))
    r = np.zeros((table.q.shape[0], 3))
    rr = np.zeros((table.q.shape[0], 3, 3))
    for (rows, a), (_, b) in zip(rel, rot, strict=True):
        r[rows], rr[rows] = a, b
    model = rhubm_qp.UpperBodyModel(Subject(1.75, 70.0))
    palm = np.array([[0.30, 0.15, 0.20]])
    s0 = model.landmarks(np.zeros(10))["shoulder"]
    x = (palm - s0) / (model.subject.upper_arm + model.subject.forearm)
    drink = np.nonzero(np.asarray(table.task) == table.tasks.index("drink"))[0]
    for task, pool in (("drink", drink), ("no_such_task", np.arange(table.q.shape[0]))):
        d = np.linalg.norm(r[pool] - x, axis=1)
        nearest = pool[np.argsort(d)[:NEIGHBOURS]]
        expected = nearest_rotation(rr[nearest].mean(axis=0)[None])
        got = lookup_orientation(prior, model, palm, np.zeros(1), task)
        np.testing.assert_allclose(got, expected, atol=1e-12)
    every = lookup_orientation(prior, model, palm, np.zeros(1), None)
    assert np.rad2deg(angle_between(every, got))[0] < 1e-9  # None reads every frame too
    assert (
        np.rad2deg(
            angle_between(every, lookup_orientation(prior, model, palm, np.zeros(1), "drink"))
        )[0]
        > 1.0
    )


@pytest.mark.parametrize("side", ["R", "L"])
def test_a_marker_file_gives_the_hand_through_the_marker_set(tmp_path, capsys, side):
    """A UE ADL trial and its static trial written as TRC (a user's files), read through the
    shipped ue_adl marker set: the hand path is where the data set's own measurement of that
    trial puts the hand (a left hand in the same base frame, un-mirrored), within the few mm
    and degrees that calibrating from this one trial instead of the arm's eight moves it; the
    prediction is made from it with height and mass, and without --markerset it is refused."""
    from rhubm_qp.datasets.io import read_vicon_csv
    from rhubm_qp.datasets.io.marker_writers import write_trc
    from rhubm_qp.prediction.marker_input import read_hand_markers

    raw = require_data(UE_ADL) / "ADL003"
    trial_file = write_trc(tmp_path / "drink.trc", read_vicon_csv(raw / f"ADL003D{side}1.csv.gz"))
    static = write_trc(tmp_path / "static.trc", read_vicon_csv(raw / "ADL003_static.csv.gz"))
    trial, _, _ = _measured(side)
    s = trial.subject
    path, notes = read_hand_markers(
        trial_file, "ue_adl", side=side, static=static, height=s.height, mass=s.mass
    )
    assert "nothing of the measured arm is used" in notes[0]
    expected = hand_path(trial.time, trial.hand[:, :3, 3], rotation=trial.hand[:, :3, :3])
    if side == "L":
        expected = expected.mirrored()
    np.testing.assert_allclose(path.time, expected.time, atol=1e-12)
    ok = ~np.asarray(trial.flags, bool)
    gap = np.linalg.norm(path.position - expected.position, axis=1)[ok]
    turn = np.rad2deg(angle_between(path.rotation, expected.rotation))[ok]
    # measured: 9.0 mm (R) and 4.0 mm (L), nearly constant: the base frame's origin sits below
    # the SCoRE shoulder centre, found from this trial alone; the rotation is the same
    assert np.median(gap) < 0.015 and np.median(turn) < 0.5, (np.median(gap), np.median(turn))
    assert (np.mean(path.position[:, 2]) < 0) == (side == "L")  # a left hand on the left
    out = tmp_path / f"out_{side}"
    argv = ["predict", str(trial_file), "--out", str(out), "--height", str(s.height)]
    argv += ["--mass", str(s.mass), "--side", side, "--figures", "none", "--task", "drink"]
    code = main([*argv, "--markerset", "ue_adl", "--static", str(static)])
    assert code in (0, 1), capsys.readouterr().err
    _, table = _angles(out / "angles.csv")
    assert table.shape[0] == trial.time.size
    q_meas = np.asarray(trial.q)
    assert _arm_rms_deg(table[:, 1:], q_meas, ok) < 10.0
    capsys.readouterr()
    assert main([*argv[:2], "--out", str(tmp_path / "x"), *argv[4:]]) == 2
    assert "--markerset" in capsys.readouterr().err


def test_a_known_start_orientation_turns_the_estimate_by_one_hand_frame_rotation(tmp_path, capsys):
    """``start_orientation`` (``--start-orientation``): the position-only estimate turned by
    one constant rotation in the hand frame, so that the first frame is the given orientation
    (a left hand's given in its own frame, mirrored inside) and every frame-to-frame change of
    the estimate (in the base frame) is kept; refused for a path that gives its orientation."""
    from scipy.spatial.transform import Rotation

    from rhubm_qp.exceptions import RhubmError
    from rhubm_qp.prediction.hand_input import matrix_to_quaternion
    from rhubm_qp.prediction.run import anchor_orientation

    est = Rotation.random(30, random_state=4).as_matrix()
    known = Rotation.random(random_state=5).as_matrix()
    turned, angle = anchor_orientation(est, known)
    np.testing.assert_allclose(turned[0], known, atol=1e-12)
    np.testing.assert_allclose(  # the changes from frame to frame (base frame), as estimated
        turned[1:] @ np.swapaxes(turned[:-1], 1, 2),
        est[1:] @ np.swapaxes(est[:-1], 1, 2),
        atol=1e-12,
    )
    offset = Rotation.from_matrix(est[0].T @ known).magnitude()
    assert angle == pytest.approx(offset, abs=1e-9)

    trial, start, _ = _measured("L")
    s = trial.subject
    h = trial.hand[start:]
    path = hand_path(trial.time[start:], h[:, :3, 3]).mirrored()  # as the user gives it
    first = MIRROR @ h[0, :3, :3] @ MIRROR  # the left hand's own frame
    quat = matrix_to_quaternion(first[None])[0]
    plain = rhubm_qp.predict(path, height=s.height, mass=s.mass, side="L", task="drink")
    known_p = rhubm_qp.predict(
        path, height=s.height, mass=s.mass, side="L", task="drink", start_orientation=quat
    )
    np.testing.assert_allclose(known_p.targets[0, :3, :3], h[0, :3, :3], atol=1e-9)
    rel = np.einsum("nji,njk->nik", plain.targets[:, :3, :3], known_p.targets[:, :3, :3])
    np.testing.assert_allclose(rel, np.broadcast_to(rel[0], rel.shape), atol=1e-9)
    assert "turned by" in known_p.notes[-1] and known_p.result.converged.mean() >= 0.99
    with pytest.raises(RhubmError, match="only for a position-only path"):
        rhubm_qp.predict(
            hand_path(trial.time[start:], h[:, :3, 3], rotation=h[:, :3, :3]),
            height=s.height, mass=s.mass, start_orientation=quat,
        )  # fmt: skip
    with pytest.raises(RhubmError, match=r"norm 2\.0000"):
        rhubm_qp.predict(path, height=s.height, mass=s.mass, side="L", start_orientation=2 * quat)
    hand_file = tmp_path / "hand.csv"
    write_hand_csv(hand_file, path)
    args = ["predict", str(hand_file), "--out", str(tmp_path / "out"), "--height",
            str(s.height), "--mass", str(s.mass), "--side", "L", "--figures", "none"]  # fmt: skip
    assert main([*args, "--start-orientation", ",".join(f"{v:.12f}" for v in quat)]) == 0
    assert "turned by" in capsys.readouterr().err
    with pytest.raises(SystemExit) as bad:
        main([*args, "--start-orientation", "1,0,0"])
    assert bad.value.code == 2
    assert "expected QW,QX,QY,QZ" in capsys.readouterr().err
