"""The learned posture prior in the IK: its terms, qp_human, wln_human, lookup, the surrogate.

Independent checks: the closed form of the same costs (the KKT system solved by numpy) against
the QP, the batched multi-person chain against the model, the surrogate against the tracker,
brute-force nearest neighbours against the k-d tree, rotations composed by hand against the
axial-rotation limit, and the velocity limits against the postures a tracker returns.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rhubm_testing import tiny_prior

import rhubm_qp
from rhubm_qp.body.anatomical_ranges import (
    ANATOMICAL_RANGES_DEG,
    AXIAL_ROTATION_DEG,
    anatomical_ranges,
    axial_rotation,
)
from rhubm_qp.body.joint_ranges import default_ranges
from rhubm_qp.body.joint_speeds import HUMAN_SPEED_LIMITS_DEG_S, joint_speeds, speed_limits
from rhubm_qp.body.kinematics import dh_frames
from rhubm_qp.body.kinematics.multi import MultiChain
from rhubm_qp.exceptions import MethodError, PriorError, TaskDefinitionError
from rhubm_qp.ik import StepState, get_method, track
from rhubm_qp.ik.null_space import NullSpaceMethod
from rhubm_qp.limits import FrameVelocityLimit, LinearJointLimit, axial_rotation_limit
from rhubm_qp.prior.gains import DEFAULT_GAINS, IKGains
from rhubm_qp.prior.lookup import lookup_features
from rhubm_qp.prior.surrogate import SurrogateTrial, track_surrogate
from rhubm_qp.tasks import ElbowPriorTask, FramePrior, PosturePriorTask
from rhubm_qp.tasks.posture_task import wrap


# ------------------------------------------------------------------ limits data
def test_anatomical_ranges_table_and_baselines_unchanged():
    ranges = anatomical_ranges()
    assert ranges.source == "anatomical"
    assert np.allclose(np.rad2deg(ranges.lower)[[6, 7, 8, 9]], [-5, -10, -70, -30])
    assert np.allclose(np.rad2deg(ranges.upper)[[6, 7, 8, 9]], [150, 190, 80, 40])
    assert set(ANATOMICAL_RANGES_DEG) == set(rhubm_qp.JOINT_NAMES)
    # the baselines keep Table 3.8 (the model's default): elbow 140, wrist flexion 154.8
    table = default_ranges()
    assert np.rad2deg(table.upper[6]) == pytest.approx(140.0)
    assert np.rad2deg(table.upper[8]) == pytest.approx(154.79, abs=0.005)


def test_axial_rotation_is_q4_plus_q6(model):
    """At any elevation, postures with the same q4 + q6 differ only by a rotation about the
    elevation axis Ry(q4) x: the humerus's long axis and the forearm direction about it are
    the same up to that elevation (the ISB Y-X-Y identity the linear limit rests on)."""
    q = np.zeros((2, 10))
    q[:, 4] = math.radians(0.0)  # hanging arm: the elevation is the identity
    q[0, 3], q[0, 5] = math.radians(30.0), math.radians(-50.0)
    q[1, 3], q[1, 5] = math.radians(-40.0), math.radians(20.0)  # same sum, -20 deg
    humerus = model.segment_rotations(q)["humerus"]
    np.testing.assert_allclose(humerus[0], humerus[1], atol=1e-12)
    assert axial_rotation(q) == pytest.approx([math.radians(-20.0)] * 2)
    limit = axial_rotation_limit()
    assert (limit.lower, limit.upper) == pytest.approx(np.deg2rad(AXIAL_ROTATION_DEG))


def test_speed_limits_rule_on_known_speeds():
    """1.5 x the peak speed, rounded to 10 deg/s, torso floor 60 deg/s."""
    time = np.arange(0, 2.0, 0.01)
    amplitude = np.deg2rad(np.arange(10, 110, 10))  # peak speed = amplitude * omega
    omega = 2 * math.pi
    q = amplitude * np.sin(omega * time)[:, None]
    peaks_expected = np.rad2deg(amplitude * omega)  # 62.8 .. 628 deg/s
    limits, peaks = speed_limits([(q, time, None)])
    np.testing.assert_allclose(peaks, peaks_expected, rtol=2e-3)
    expected = np.round(1.5 * peaks / 10.0) * 10.0
    expected[:3] = np.maximum(expected[:3], 60.0)
    np.testing.assert_array_equal(limits, expected)
    speed = joint_speeds(q, time, np.arange(time.size) % 2 == 0)
    assert speed.shape == (time.size // 2, 10)
    with pytest.raises(rhubm_qp.RhubmError):
        joint_speeds(q, time[::-1])


# ------------------------------------------------------------------ the terms
def _point(model, q, target_q, start):
    return StepState(frame=2, frame_target=model.hand_pose(target_q), frame_start=start)


def test_posture_prior_target_is_the_blend(model):
    prior = tiny_prior(model)
    q = 0.5 * (model.lower + model.upper)
    state = _point(model, q, q + 0.1, q - 0.02)
    task = PosturePriorTask(prior=prior, alpha=0.25, weights=np.arange(1, 11))
    kin = model.single_kinematics().at(q)
    q_star = prior.predict(model, model.hand_pose(q + 0.1)).q[0]
    expected = (q - 0.02) + 0.25 * wrap(q_star - (q - 0.02))
    np.testing.assert_allclose(task.target(kin, state), expected, atol=1e-12)
    H, c = task.objective(kin, state)
    np.testing.assert_allclose(np.diag(H), np.arange(1, 11))
    np.testing.assert_allclose(c, np.arange(1, 11) * (q - expected), atol=1e-12)
    # the elbow target: the prior's scaled offset placed at the start posture's shoulder
    elbow = ElbowPriorTask(prior=prior, cost=9.0, alpha=0.25)
    scaled = prior.predict(model, model.hand_pose(q + 0.1)).elbow[0]
    lm = model.landmarks(q - 0.02)
    arm = model.subject.upper_arm + model.subject.forearm
    star = lm["shoulder"] + arm * scaled
    np.testing.assert_allclose(
        elbow.target(kin, state), lm["elbow"] + 0.25 * (star - lm["elbow"]), atol=1e-12
    )
    with pytest.raises(TaskDefinitionError):
        PosturePriorTask(prior=prior, alpha=0.0)
    with pytest.raises(TaskDefinitionError):
        PosturePriorTask(prior=None)


def test_frame_prior_predicts_once_per_point(model):
    prior = tiny_prior(model)
    shared = FramePrior(prior)
    calls = []
    original = shared.prior.for_model

    class Counting:
        def __init__(self, bound):
            self.bound = bound

        def predict_one(self, hand, phase=None, task=None):
            calls.append(1)
            return self.bound.predict_one(hand, phase, task)

    shared._bound[model] = Counting(original(model))
    q = 0.5 * (model.lower + model.upper)
    state = _point(model, q, q + 0.1, q)
    kin = model.single_kinematics()
    for dq in (0.0, 0.01, 0.02):  # three iterations of one point
        shared.at(kin.at(q + dq), state)
    assert len(calls) == 1


def test_frame_prior_carries_the_start_posture_residual(model):
    """Along a trajectory, the prediction is the prior's plus k times the start posture's
    residual from the prior's posture for the target it holds (point 0's), the scaled elbow
    likewise; kept for the trajectory (a restart of the point from another seed does not form
    it again), formed again for a new one (an earlier point, other targets)."""
    prior = tiny_prior(model)
    q, hand, _ = _trajectory(model, n=10, seed=5)
    q0 = q[0] + 0.05  # a start posture unlike the prior's
    arm = model.subject.upper_arm + model.subject.forearm
    pred = prior.predict(model, hand)
    lm = model.landmarks(q0)
    dq = wrap(q0 - pred.q[0])
    de = (lm["elbow"] - lm["shoulder"]) / arm - pred.elbow[0]
    kin = model.single_kinematics()
    for k in (0.0, 0.4, 1.0):
        shared = FramePrior(prior, start_offset=k)
        state = StepState(frame=1, frame_target=hand[1], frame_start=q0, targets=hand)
        q_star, elbow_star, shoulder, _ = shared.at(kin.at(q0), state)
        np.testing.assert_allclose(q_star, pred.q[1] + k * dq, atol=1e-12)
        np.testing.assert_allclose(
            elbow_star, shoulder + arm * (pred.elbow[1] + k * de), atol=1e-12
        )
        start = q[3] - 0.02  # later points start elsewhere: the residual stays the start's
        for seed in (start, start + 0.1):  # the point, then its restart from another seed
            state = StepState(frame=4, frame_target=hand[4], frame_start=seed, targets=hand)
            q_star, *_ = shared.at(kin.at(seed), state)
            np.testing.assert_allclose(q_star, pred.q[4] + k * dq, atol=1e-12)
        again = StepState(frame=1, frame_target=hand[1], frame_start=q[0], targets=hand)
        q_star, *_ = shared.at(kin.at(q[0]), again)  # a new trajectory from another start
        np.testing.assert_allclose(q_star, pred.q[1] + k * wrap(q[0] - pred.q[0]), atol=1e-12)
    outside = FramePrior(prior, start_offset=1.0).at(kin.at(q0), None)  # no tracker, no start
    np.testing.assert_allclose(outside[0], prior.predict(model, kin.at(q0).hand).q[0], atol=1e-12)
    for bad in (-0.1, 1.5, True, "1"):
        with pytest.raises(TaskDefinitionError):
            FramePrior(prior, start_offset=bad)


def test_a_held_hand_keeps_the_start_posture_with_the_full_offset(model):
    """A hand held where the start posture puts it: with the whole residual carried (k = 1)
    every point's target is the start posture, and qp_human stays there exactly; without it
    (k = 0) the posture drifts toward the prior's."""
    prior = tiny_prior(model)
    q0 = 0.5 * (model.lower + model.upper) + 0.08
    hand = np.repeat(model.hand_pose(q0)[None], 40, axis=0)
    time = np.arange(40) * 0.01
    kept = track(model, hand, q0, method="qp_human", prior=prior, start_offset=1.0, time=time)
    np.testing.assert_allclose(kept.q, np.repeat(q0[None], 40, axis=0), atol=1e-9)
    drift = track(model, hand, q0, method="qp_human", prior=prior, start_offset=0.0, time=time)
    assert np.abs(drift.q[-1] - q0).max() > math.radians(0.5)
    assert kept.all_converged and drift.all_converged


def test_gains_start_offset_read_and_checked():
    """The start offset round-trips; a section written before it existed (gains, no
    start_offset) reads as 0, what those gains were fitted with; an empty one as the default."""
    assert IKGains.from_dict(IKGains(start_offset=0.3).to_dict()).start_offset == 0.3
    assert IKGains.from_dict({"alpha": 0.02}).start_offset == 0.0
    assert IKGains.from_dict({}).start_offset == DEFAULT_GAINS.start_offset == 1.0
    for bad in (-0.5, 1.01, float("nan"), True):
        with pytest.raises(PriorError, match="start_offset"):
            IKGains(start_offset=bad)
    with pytest.raises(PriorError):
        IKGains.from_dict({"alpha": 0.1, "start_offset": "most"})


def test_frame_velocity_limit_bounds_the_points_total_change(model):
    limit = FrameVelocityLimit(max_velocity=1.0)
    q = 0.5 * (model.lower + model.upper)
    start = q - 0.004  # already 4 mrad moved this point, of 10 allowed (1 rad/s x 0.01 s)
    state = StepState(frame=1, frame_start=start, frame_dt=0.01)
    box = limit.bounds(model.single_kinematics().at(q), 1.0, state)
    np.testing.assert_allclose(box.upper, 0.006)
    np.testing.assert_allclose(box.lower, -0.014)
    # a posture beyond the bound (rounding) is never pushed back: 0 stays inside
    box = limit.bounds(model.single_kinematics().at(start + 0.02), 1.0, state)
    assert np.all(box.lower <= 0.0) and np.all(box.upper >= 0.0)
    with pytest.raises(TaskDefinitionError):
        FrameVelocityLimit(max_velocity=-1.0)
    assert np.allclose(np.rad2deg(FrameVelocityLimit().max_velocity), HUMAN_SPEED_LIMITS_DEG_S)


def test_frame_velocity_limit_scales_with_each_joints_speed_and_the_points_time(model):
    """v_j dt per joint, dt the point's own time step (not 1 / frame_rate), else 1 / frame_rate;
    a mapping by joint name bounds only the joints it names."""
    speeds = np.arange(1.0, 11.0)  # [rad/s]
    limit = FrameVelocityLimit(max_velocity=speeds, frame_rate=50.0)
    q = 0.5 * (model.lower + model.upper)
    kin = model.single_kinematics().at(q)
    for dt, expected in ((0.004, speeds * 0.004), (None, speeds / 50.0)):
        state = StepState(frame=3, frame_start=q, frame_dt=dt)
        box = limit.bounds(kin, 1.0, state)
        np.testing.assert_allclose(box.upper, expected, rtol=1e-12)
        np.testing.assert_allclose(box.lower, -expected, rtol=1e-12)
    named = FrameVelocityLimit(max_velocity={"elbow_flexion": 2.0}, frame_rate=100.0)
    box = named.bounds(kin, 1.0, StepState(frame=3, frame_start=q, frame_dt=0.02))
    expected = np.full(10, np.inf)
    expected[rhubm_qp.JOINT_NAMES.index("elbow_flexion")] = 0.04
    np.testing.assert_array_equal(box.upper, expected)


def test_linear_limit_outside_may_only_return(model):
    limit = axial_rotation_limit()
    q = np.zeros(10)
    q[3], q[5] = math.radians(60), math.radians(30)  # q4 + q6 = 90 > 70
    _G, h = limit.inequalities(model.single_kinematics().at(q), 0.01)
    assert h[0] == 0.0 and h[1] > 0  # no further increase, decrease allowed
    assert limit.outside(q) and not limit.outside(np.zeros(10))
    with pytest.raises(TaskDefinitionError):
        LinearJointLimit(coefficients=np.zeros(10))


# ------------------------------------------------------------------ methods
def _trajectory(model, n=120, seed=3):
    """A smooth hand trajectory: the forward kinematics of smooth postures inside the limits."""
    rng = np.random.default_rng(seed)
    middle = 0.5 * (model.lower + model.upper)
    span = 0.15 * (model.upper - model.lower)
    t = np.linspace(0, 1, n)[:, None]
    phase = rng.uniform(0, 2 * math.pi, 10)
    q = middle + span * np.sin(2 * math.pi * 0.8 * t + phase)
    return q, model.hand_pose(q), np.arange(n) * 0.01


def test_null_space_step_is_the_kkt_solution(model):
    """One wln_human step (no damping) against the KKT system of the same costs, by numpy."""
    prior = tiny_prior(model)
    method = get_method("wln_human", prior=prior, damping=None)
    assert isinstance(method, NullSpaceMethod)
    q = 0.5 * (model.lower + model.upper)
    kin = model.single_kinematics()
    _hand, jac = kin(q)
    state = StepState(
        kinematics=kin,
        jacobian=jac,
        frame=2,
        frame_target=model.hand_pose(q + 0.05),
        frame_start=q - 0.01,
    )
    error = np.array([0.004, -0.002, 0.003, 0.01, 0.0, -0.02])
    dq = method.step(model, q, error, state).dq
    H = np.zeros((10, 10))
    c = np.zeros(10)
    terms = state.for_terms(kin.at(q), error, ())
    for task in method.tasks:
        h_task, c_task = task.objective(kin.at(q), terms)
        H += h_task
        c += c_task
    kkt = np.block([[H, jac.T], [jac, np.zeros((6, 6))]])
    expected = np.linalg.solve(kkt, np.concatenate([-c, error]))[:10]
    np.testing.assert_allclose(dq, expected, rtol=1e-7, atol=1e-10)


def test_qp_human_equals_its_closed_form_where_no_limit_binds(model):
    """The QP (DAQP) and the closed form of the same costs agree where no limit binds (the
    model's ranges, no velocity limit, on a trajectory inside them); with its own limits on, no
    joint moves faster than its limit and none leaves its range (here the axial-rotation limit
    binds: this trajectory's q4 + q6 reaches about 75 deg)."""
    prior = tiny_prior(model)
    q, hand, time = _trajectory(model)
    qp = track(
        model,
        hand,
        q[0],
        method="qp_human",
        prior=prior,
        velocity=False,
        anatomical=False,
        time=time,
    )
    closed = track(model, hand, q[0], method="wln_human", prior=prior, damping=None, time=time)
    assert qp.all_converged and closed.all_converged
    np.testing.assert_allclose(qp.q, closed.q, atol=1e-7)
    limited = track(model, hand, q[0], method="qp_human", prior=prior, time=time)
    speed = np.abs(np.diff(limited.q, axis=0)) / 0.01
    assert np.all(speed <= np.deg2rad(HUMAN_SPEED_LIMITS_DEG_S) * (1 + 1e-9))
    assert not limited.outside_limits.any()
    assert np.all(axial_rotation(limited.q) <= math.radians(AXIAL_ROTATION_DEG[1]) + 1e-9)
    assert axial_rotation(closed.q).max() > math.radians(AXIAL_ROTATION_DEG[1])


@pytest.mark.parametrize("offset", [0.0, 0.6, 1.0])
def test_surrogate_reproduces_the_tracker(model, offset):
    """The batched closed-form surrogate (all trials at once, KKT by numpy, the start offset
    added to the predicted rows) against the tracker running wln_human without damping (the
    offset formed per point by FramePrior), frame by frame."""
    prior = tiny_prior(model)
    rows, tracked = [], []
    gains = IKGains(alpha=0.2, weights=DEFAULT_GAINS.weights, elbow_cost=25.0, start_offset=offset)
    for seed in (1, 2):
        q, hand, time = _trajectory(model, n=60, seed=seed)
        pred = prior.predict(model, hand)
        rows.append(SurrogateTrial(model, hand, q[0], pred.q, pred.elbow, q))
        tracked.append(
            track(
                model,
                hand,
                q[0],
                method="wln_human",
                prior=prior,
                alpha=0.2,
                elbow_cost=25.0,
                start_offset=offset,
                damping=None,
                time=time,
                max_iter=8,
            ).q
        )
    surrogate = track_surrogate(rows, gains, max_iter=8)
    for a, b in zip(surrogate, tracked, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_surrogate_rows_do_not_depend_on_each_other(model):
    """The surrogate computes only the rows still moving (a trial past its end, a point
    within the tolerances): every trial of a batch gets exactly (bit for bit) the postures it
    gets alone, with trials of different lengths and people in the batch."""
    prior = tiny_prior(model)
    tall = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.9, mass=80.0))
    rows = []
    for person, n, seed in ((model, 60, 1), (tall, 25, 2), (model, 40, 4)):
        q, hand, _ = _trajectory(person, n=n, seed=seed)
        pred = prior.predict(person, hand)
        rows.append(SurrogateTrial(person, hand, q[0], pred.q, pred.elbow, q))
    gains = IKGains(alpha=0.3, weights=DEFAULT_GAINS.weights, elbow_cost=25.0)
    together = track_surrogate(rows, gains, max_iter=8)
    for row, batched in zip(rows, together, strict=True):
        alone = track_surrogate([row], gains, max_iter=8)[0]
        assert batched.shape == alone.shape == row.q_star.shape
        np.testing.assert_array_equal(batched, alone)


def test_multi_chain_subset_is_its_rows():
    people = [rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=h, mass=70.0)) for h in (1.6, 1.9)]
    chain = MultiChain([people[0], people[1], people[0]])
    q = np.random.default_rng(3).uniform(-1, 1, size=(3, 10))
    hand, jac, frames = chain.hand_and_jacobian(q)
    rows = np.array([2, 1])
    sub_hand, sub_jac, sub_frames = chain.subset(rows).hand_and_jacobian(q[rows])
    np.testing.assert_array_equal(sub_hand, hand[rows])
    np.testing.assert_array_equal(sub_jac, jac[rows])
    np.testing.assert_array_equal(sub_frames, frames[rows])
    for b, person in zip(rows, (people[0], people[1]), strict=True):
        np.testing.assert_allclose(frames[b], dh_frames(person, q[b][None])[0], atol=1e-14)


def test_multi_chain_equals_each_persons_model():
    people = [rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=h, mass=70.0)) for h in (1.6, 1.9)]
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, size=(2, 10))
    hand, jac, frames = MultiChain(people).hand_and_jacobian(q)
    for b, m in enumerate(people):
        np.testing.assert_allclose(hand[b], m.hand_pose(q[b]), atol=1e-14)
        np.testing.assert_allclose(jac[b], m.jacobian(q[b]), atol=1e-14)
        kin = m.single_kinematics().at(q[b])
        np.testing.assert_allclose(
            MultiChain(people).point_jacobian(frames, 6)[b], kin.point_jacobian(6), atol=1e-14
        )


def test_lookup_is_the_mean_of_the_nearest_frames(model):
    prior = tiny_prior(model)
    table = prior.lookup
    q, hand, _ = _trajectory(model, n=30)
    got = table.predict(model, hand, "drink", k=5)
    rows = np.nonzero(table.task == table.tasks.index("drink"))[0]
    feats = lookup_features(model, hand)
    for i in range(hand.shape[0]):
        d = np.linalg.norm(table.features[rows] - feats[i], axis=1)
        nearest = rows[np.argsort(d)[:5]]
        np.testing.assert_allclose(got[i], table.q[nearest].mean(axis=0), atol=1e-12)
    result = track(model, hand, q[0], method="lookup", prior=prior, task="drink")
    np.testing.assert_allclose(result.q, got)
    assert result.iterations.sum() == 0 and "no IK" in result.messages[0]
    # a task the table does not hold: all its frames
    np.testing.assert_allclose(
        table.predict(model, hand, "comb_hair"), table.predict(model, hand, None)
    )


def test_prior_file_round_trip_with_gains_and_lookup(model, tmp_path):
    prior = tiny_prior(model).with_ik(**IKGains(alpha=0.3).to_dict())
    prior.save(tmp_path / "p.npz")
    back = rhubm_qp.prior.load_prior(tmp_path / "p.npz")
    assert back.participants == prior.participants
    assert IKGains.from_dict(back.ik).alpha == 0.3
    np.testing.assert_allclose(back.lookup.q, prior.lookup.q, atol=math.radians(0.05))
    np.testing.assert_allclose(back.lookup.features, prior.lookup.features, atol=5e-3)
    assert back.lookup.tasks == prior.lookup.tasks
    method = get_method("lookup", prior=str(tmp_path / "p.npz"))
    assert method.training_participants == ("P1", "P2")
    with pytest.raises(MethodError, match="no lookup table"):
        get_method("lookup", prior=prior.with_lookup(None))
    with pytest.raises(MethodError):
        get_method("qp_human", prior=str(tmp_path / "missing.npz"))
    with pytest.raises(PriorError):
        IKGains(alpha=1.5)


# ------------------------------------------------------------------ no stalls, no jumps
#: Points after the hand is back in reach within which a method without speed limits has
#: converged again (and stays converged), under every supported QP solver.
RECOVERY_POINTS = 5


def _out_of_reach(model, seed):
    """A smooth reachable trajectory (200 points, 0.01 s apart) whose points 60-99 are pushed
    to twice their distance from the shoulder (out of reach), and its postures."""
    q, hand, time = _trajectory(model, n=200, seed=seed)
    out = hand.copy()
    shoulder = model.landmarks(np.zeros(10))["shoulder"]
    scale = np.ones(200)
    scale[60:100] = 2.0
    out[:, :3, 3] = shoulder + scale[:, None] * (hand[:, :3, 3] - shoulder)
    return q, out, time


@pytest.mark.parametrize("solver", ["daqp", "osqp", "proxqp", "quadprog"])
@pytest.mark.parametrize("method", ["qp", "qp_wln", "qp_cwm"])
def test_the_qp_twins_recover_under_every_solver(model, method, solver):
    """The same out-of-reach stretch for the QP twins under each solver. Before restarts,
    which joints the stretched arm left at their limits depended on the solver (and its
    version): some combinations stayed trapped for the rest of the trajectory. A trapped
    point is solved again from another start (status "restarted", flagged), so every
    combination converges within RECOVERY_POINTS of the hand's return and after it; the
    restarted points are few, and never inside the out-of-reach stretch (no start reaches
    it)."""
    q, out, time = _out_of_reach(model, seed=5)
    result = track(model, out, q[0], method=method, time=time, solver=solver)
    assert result.converged[100 + RECOVERY_POINTS :].all(), (method, solver)
    restarted = [k for k, s in enumerate(result.status) if s == "restarted"]
    assert all(k >= 100 for k in restarted) and len(restarted) <= 5, restarted
    assert result.flags[restarted].all()
    # every start is clipped into the hard limits (to rounding: a fallback step may end 1 ulp out)
    assert np.all(result.q >= model.lower - 1e-12) and np.all(result.q <= model.upper + 1e-12)
    never = track(model, out, q[0], method=method, time=time, solver=solver, restarts=False)
    assert "restarted" not in never.status
    # the same steps until the stretch (proxqp and osqp differ from run to run in the last bits)
    np.testing.assert_allclose(never.q[:60], result.q[:60], rtol=0, atol=1e-9)


class _Trapped:
    """A hard-limit step method (test-only) that is trapped wherever the elbow sits at its
    lower limit (straight): it returns a zero step there, and a least-norm step
    (np.linalg.pinv, clipped into the limits) elsewhere."""

    name = "trapped"
    uses_criterion = False
    hard_limits = True
    restarts = True  # the method lets the tracker restart it (the QP twins do)

    def step(self, model, q, error6, state):
        from rhubm_qp.ik import StepResult

        if q[6] <= model.lower[6]:
            return StepResult(np.zeros(10))
        dq = np.linalg.pinv(state.jacobian) @ error6
        return StepResult(np.clip(q + dq, model.lower, model.upper) - q)


def test_a_trapped_point_restarts_from_the_last_converged_posture(model):
    """Point 0 converges from q0; point 1 starts jammed (a joint at its limit after point 0
    is moved there by hand through q0 of a second track): the trapped method cannot move, the
    restart from the last converged posture (then the start, then mid-range) converges, and
    the point says so. Without restarts (track's restarts=False, or a method that does not ask
    for them) the point stays unconverged."""
    q, hand, _ = _trajectory(model, n=100, seed=3)
    jammed = q[1].copy()
    jammed[6] = model.lower[6]  # the elbow straight at its limit: the method is trapped
    targets = np.stack([model.hand_pose(jammed), hand[1]])
    method = _Trapped()
    plain = track(model, targets, jammed, method=method, max_iter=100, restarts=False)
    assert plain.converged[0] and not plain.converged[1]
    silent = _Trapped()
    silent.restarts = False
    np.testing.assert_array_equal(
        track(model, targets, jammed, method=silent, max_iter=100).q, plain.q
    )
    assert plain.status[1] == "not_converged" and plain.iterations[1] == 100
    # the last converged posture is jammed too (point 0 was met there at once): the restart
    # goes on to the track's start (jammed, clipped: trapped) and to mid-range, which works
    result = track(model, targets, jammed, method=method, max_iter=100)
    assert result.converged.all()
    assert result.status[1] == "restarted" and result.flags[1] and not result.flags[0]
    assert any("restarted" in m for m in result.messages)
    middle = 0.5 * (model.lower + model.upper)
    alone = track(model, hand[1:], middle, method=method, max_iter=100, restarts=False)
    np.testing.assert_array_equal(result.q[1], alone.q[0])  # the same steps from mid-range
    # from a free anchor the first start (the last converged posture) is the one taken
    free = np.stack([hand[0], hand[1]])
    moved = track(model, free, q[0], method=method, max_iter=100)
    assert moved.converged.all() and "restarted" not in moved.status


@pytest.mark.parametrize(
    "method",
    ["ln", "wln", "wln_cwm", "qp", "qp_wln", "qp_cwm", "qp_human", "wln_human"],
)
def test_tracking_recovers_after_the_hand_was_out_of_reach(model, method):
    """A hand trajectory that leaves the reachable set (pushed to twice its distance from the
    shoulder for 40 points) and comes back: every method converges again once the hand is
    reachable, within RECOVERY_POINTS points and at every point after (qp_human within its
    velocity limits: it takes some points to return)."""
    q, out, time = _out_of_reach(model, seed=5)
    options = {"prior": tiny_prior(model)} if "human" in method else {}
    result = track(model, out, q[0], method=method, time=time, **options)
    assert not result.converged[60:100].all()  # out of reach: it cannot
    settle = 160 if method == "qp_human" else 100 + RECOVERY_POINTS
    assert result.converged[settle:].all(), method
    if method == "qp_human":
        speed = np.abs(np.diff(result.q, axis=0)) / 0.01
        assert np.all(speed <= np.deg2rad(HUMAN_SPEED_LIMITS_DEG_S) * (1 + 1e-9))
        assert "qp_failed_fallback" in result.status  # the fallback ran, inside the limits


def test_qp_human_options_from_text_and_the_file(model):
    """Options given as text (the CLI's) convert; those not given come from the prior file."""
    from rhubm_qp.prior.shipped import cached_prior

    shipped = cached_prior()
    method = get_method("qp_human:alpha=0.2;weights=60/60/60/1/1/1/4/0.01/5/5;elbow_cost=0")
    assert [type(t).__name__ for t in method.tasks] == ["PosturePriorTask", "HandPoseTask"]
    assert method.tasks[0].alpha == 0.2 and method.tasks[0].weights[7] == 0.01
    default = get_method("qp_human")
    assert default.tasks[0].alpha == pytest.approx(shipped.ik["alpha"])
    assert default.training_participants == shipped.participants
    assert default.joint_ranges.source == "anatomical"
    np.testing.assert_allclose(
        np.rad2deg(default.velocity_limits), shipped.ik["velocity_limits_deg_s"]
    )
    slower = get_method("qp_human:velocity_scale=0.5")
    np.testing.assert_allclose(slower.velocity_limits, 0.5 * default.velocity_limits)
    table = get_method("qp_human:anatomical=false")
    assert table.joint_ranges is None  # the model's (Table 3.8) ranges
    with pytest.raises(MethodError):
        get_method("qp_human:weights=1/2/3")
