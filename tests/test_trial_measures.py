"""The per-trial measures of measures.csv and frames.csv (:mod:`rhubm_qp.evaluate.measures`)
against numbers computed here: the elbow and swivel errors from the model's joint centres with
the swivel angle written out (arccos of the projected elbow directions about the *measured*
shoulder-wrist axis), the joint changes and speed ratios by loops over frames and joints, on
uneven time steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.evaluate.measures import joint_changes, largest_change, over_speed, posture_errors


def _swivel_by_hand(measured: dict, predicted: dict) -> float:
    """The angle [rad] between the elbow directions projected on the plane normal to the
    measured shoulder-wrist axis (its sign does not matter to an RMS)."""
    s, w = measured["shoulder"], measured["wrist"]
    u = (w - s) / np.linalg.norm(w - s)
    out = []
    for elbow, shoulder in ((measured["elbow"], s), (predicted["elbow"], predicted["shoulder"])):
        v = elbow - shoulder
        p = v - (v @ u) * u
        out.append(p / np.linalg.norm(p))
    return math.acos(float(np.clip(out[0] @ out[1], -1.0, 1.0)))


def test_elbow_and_swivel_errors_are_against_the_measured_posture_on_its_reliable_frames(model):
    rng = np.random.default_rng(7)
    n = 12
    middle = 0.5 * (model.lower + model.upper)
    q_meas = middle + rng.uniform(-0.3, 0.3, (n, 10)) * (model.upper - model.lower) * 0.5
    q_sim = q_meas.copy()
    # the prediction differs in the torso, the shoulder and the elbow: its shoulder, elbow and
    # wrist all move, so the measured and the predicted shoulder-wrist axes differ
    q_sim[:, [1, 3, 4, 5, 6]] += rng.uniform(0.05, 0.25, (n, 5))
    valid = np.ones(n, bool)
    valid[[2, 7]] = False  # flagged: wild measured angles there must not count
    q_meas[[2, 7]] += 1.5
    q_sim[[0, 11]] = np.nan  # not tracked (before the start; failed)
    keep = valid & np.all(np.isfinite(q_sim), axis=1)
    elbow, swivel = [], []
    for k in np.flatnonzero(keep):
        lm_m, lm_p = model.landmarks(q_meas[k]), model.landmarks(q_sim[k])
        elbow.append(np.linalg.norm(lm_p["elbow"] - lm_m["elbow"]))
        swivel.append(_swivel_by_hand(lm_m, lm_p))
    elbow_mm = 1e3 * math.sqrt(np.mean(np.square(elbow)))
    swivel_deg = math.degrees(math.sqrt(np.mean(np.square(swivel))))
    assert elbow_mm > 10.0 and swivel_deg > 1.0  # the case is not degenerate

    got = posture_errors(model, q_sim, q_meas, valid)
    assert got == pytest.approx((elbow_mm, swivel_deg), rel=1e-9)
    # the same posture: no error; nothing tracked: NaN
    assert posture_errors(model, q_meas, q_meas, valid) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert all(map(math.isnan, posture_errors(model, q_sim, q_meas, np.zeros(n, bool))))


def test_joint_changes_and_speed_ratios_on_uneven_time_steps():
    rng = np.random.default_rng(3)
    n = 9
    time = np.cumsum(np.r_[0.0, rng.uniform(0.005, 0.03, n - 1)])  # 33..200 Hz, uneven
    q = np.cumsum(rng.normal(0.0, 0.02, (n, 10)), axis=0)
    q[:2] = np.nan  # before the tracked part
    q[6, 4] += 0.3  # the largest change: joint 4, frames 5->6 and 6->7
    limits = np.linspace(1.0, 10.0, 10)  # [rad/s]
    change, ratio = joint_changes(q, time, limits)
    expected_change = np.full(n, np.nan)
    expected_ratio = np.full(n, np.nan)
    for k in range(3, n):  # the first finite step is 2 -> 3
        steps = [abs(q[k, j] - q[k - 1, j]) for j in range(10)]
        expected_change[k] = math.degrees(max(steps))
        dt = time[k] - time[k - 1]
        expected_ratio[k] = max(steps[j] / (limits[j] * dt) for j in range(10))
    np.testing.assert_allclose(change, expected_change, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(ratio, expected_ratio, rtol=1e-12, equal_nan=True)
    assert over_speed(ratio) == int(np.sum(expected_ratio[3:] > 1.0 + 1e-6))

    deg, joint, frame = largest_change(q)
    steps = np.abs(np.diff(q, axis=0))
    best = max(
        (steps[k, j], j, k + 1) for k in range(n - 1) for j in range(10) if np.isfinite(steps[k, j])
    )
    assert (joint, frame) == (best[1], best[2]) == (4, 6)
    assert deg == pytest.approx(math.degrees(best[0]))
    assert over_speed(np.array([np.nan, 1.0, 1.0 + 1e-7, 1.01, 3.0])) == 2


def _mujoco_relative_rotations(model, q: np.ndarray) -> dict[str, list]:
    """Per posture, the scipy Rotations of the humerus, forearm and hand DH bodies relative to
    the torso's, from MuJoCo's ``xquat`` (an independent forward kinematics)."""
    import mujoco
    from scipy.spatial.transform import Rotation

    mj = mujoco.MjModel.from_xml_string(model.mjcf())
    data = mujoco.MjData(mj)
    bodies = {
        "torso": "torso_rotation_link",  # DH frames 3, 6, 8, 10: the segments' own frames
        "humerus": "shoulder_rotation_link",
        "forearm": "forearm_pronation_link",
        "hand": "wrist_deviation_link",
    }
    out: dict[str, list] = {k: [] for k in bodies if k != "torso"}
    for row in q:
        data.qpos[:] = row
        mujoco.mj_forward(mj, data)
        rot = {}
        for name, body in bodies.items():
            w, x, y, z = data.body(body).xquat
            rot[name] = Rotation.from_quat([x, y, z, w])
        for name in out:
            out[name].append(rot["torso"].inv() * rot[name])
    return out


def test_segment_orientation_and_wrist_errors_against_mujoco_and_scipy(model):
    """The geodesic errors relative to the thorax, vectorised over frames, against MuJoCo's
    body quaternions compared with scipy (the DH body frames differ from the anatomical ones
    by constant rotations, which leave the angle of ``R_meas^T R_pred`` unchanged)."""
    from rhubm_qp.evaluate.measures import segment_errors

    rng = np.random.default_rng(11)
    n = 6
    middle = 0.5 * (model.lower + model.upper)
    q_meas = middle + rng.uniform(-0.4, 0.4, (n, 10)) * (model.upper - model.lower) * 0.5
    q_sim = q_meas + rng.uniform(-0.3, 0.3, (n, 10))
    valid = np.ones(n, bool)
    valid[1] = False
    q_sim[4] = np.nan
    keep = valid & np.all(np.isfinite(q_sim), axis=1)
    meas = _mujoco_relative_rotations(model, q_meas[keep])
    sim = _mujoco_relative_rotations(model, q_sim[keep])
    got = segment_errors(model, q_sim, q_meas, valid)
    for name in ("humerus", "forearm", "hand"):
        angles = [(a.inv() * b).magnitude() for a, b in zip(meas[name], sim[name], strict=True)]
        expected = math.degrees(math.sqrt(np.mean(np.square(angles))))
        assert expected > 5.0  # not degenerate
        assert got[f"{name}_orientation_deg"] == pytest.approx(expected, rel=1e-7)
    wrist = [
        np.linalg.norm(model.landmarks(b)["wrist"] - model.landmarks(a)["wrist"])
        for a, b in zip(q_meas[keep], q_sim[keep], strict=True)
    ]
    assert got["wrist_rms_mm"] == pytest.approx(1e3 * math.sqrt(np.mean(np.square(wrist))))
    # a torso error alone moves no segment relative to the thorax; the wrist moves
    torso_only = q_meas.copy()
    torso_only[:, :3] += 0.2
    alone = segment_errors(model, torso_only, q_meas, valid)
    assert alone["humerus_orientation_deg"] == pytest.approx(0.0, abs=1e-6)
    assert alone["hand_orientation_deg"] == pytest.approx(0.0, abs=1e-6)
    assert alone["wrist_rms_mm"] > 10.0
    # the same posture in the other Y-X-Y solution (plane + 180, elevation negated, axial +
    # 180): joint RMS counts 180 deg, the orientation errors nothing
    flipped = q_meas.copy()
    flipped[:, 3] += math.pi
    flipped[:, 4] *= -1.0
    flipped[:, 5] += math.pi
    same = segment_errors(model, flipped, q_meas, valid)
    assert max(same[k] for k in same) == pytest.approx(0.0, abs=1e-5)
    assert all(map(math.isnan, segment_errors(model, q_sim, q_meas, np.zeros(n, bool)).values()))


def test_the_kinematics_memo_answers_as_the_model_bit_for_bit_and_stays_unharmed():
    """The memo the measures of a trial share (``KinematicsMemo``): the model's own landmarks,
    hand poses and segment rotations to the last bit, each array computed once, fresh arrays
    (written into, they change nothing remembered), and at most ``size`` arrays kept."""
    from rhubm_qp.evaluate.measures import KinematicsMemo

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.7, mass=65.0))
    rng = np.random.default_rng(3)
    span = model.upper - model.lower
    qs = [model.lower + span * rng.uniform(0.1, 0.9, size=(n, 10)) for n in (40, 5, 40)]
    memo = KinematicsMemo(model, size=2)
    calls = []
    real = model.frames

    def counted(q):
        calls.append(len(q))
        return real(q)

    memo.model = type(
        "Counting", (), {"frames": staticmethod(counted), "geometry": model.geometry}
    )()
    for _ in range(2):
        for q in qs[:2]:
            for name, value in memo.landmarks(q).items():
                np.testing.assert_array_equal(value, model.landmarks(q)[name])
            np.testing.assert_array_equal(memo.hand_pose(q), model.hand_pose(q))
            for name, value in memo.segment_rotations(q).items():
                np.testing.assert_array_equal(value, model.segment_rotations(q)[name])
    assert calls == [40, 5]  # once per array, though asked 3 x 2 times each
    memo.landmarks(qs[0])["elbow"][:] = 0.0  # a caller writing into what it got
    memo.hand_pose(qs[0])[:] = 0.0
    np.testing.assert_array_equal(memo.landmarks(qs[0])["elbow"], model.landmarks(qs[0])["elbow"])
    np.testing.assert_array_equal(memo.hand_pose(qs[0]), model.hand_pose(qs[0]))
    assert calls == [40, 5]
    memo.landmarks(qs[2])  # equal shape, other values: computed; the oldest (qs[1]) forgotten
    memo.landmarks(qs[1])
    assert calls == [40, 5, 40, 5]
