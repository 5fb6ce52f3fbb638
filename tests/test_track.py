"""Rotation log/pose error (section 3.5) and the tracking loop (sections 3.5, 6.1)."""

from __future__ import annotations

import importlib.util
import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rhubm_qp import Subject, UpperBodyModel
from rhubm_qp.body.rotations import (
    _log_so3_single,
    exp_so3,
    log_so3,
    pose_error,
    pose_error_single,
    rotation_error,
)
from rhubm_qp.exceptions import TrackingError
from rhubm_qp.ik import LN, MAX_STEP_POSITION_M, StepResult, StepState, TrackResult, track

RNG = np.random.default_rng(11)
TOL_M, TOL_RAD = 1e-3, math.radians(1.0)


@pytest.fixture(scope="module")
def model() -> UpperBodyModel:
    return UpperBodyModel(Subject(height=1.75, mass=70.0))


@pytest.fixture(scope="module")
def smooth(model: UpperBodyModel) -> np.ndarray:
    """200 frames of sinusoids inside the limits (a few mm per frame at the hand)."""
    t = np.linspace(0.0, 2.0 * np.pi, 200)[:, None]
    mid, half = 0.5 * (model.lower + model.upper), 0.5 * (model.upper - model.lower)
    return mid + 0.3 * half * np.sin(t + RNG.uniform(0.0, 2.0 * np.pi, 10))


# ------------------------------------------------------------------ rotations
def rotvecs_to_test() -> np.ndarray:
    axes = RNG.normal(size=(400, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate(
        [
            RNG.uniform(0.0, np.pi, 100),
            np.logspace(-12, -3, 100),  # near 0
            np.pi - np.logspace(-12, -2, 100),  # near pi
            np.full(100, np.pi / 2),
        ]
    )
    return axes * angles[:, None]


def test_log_matches_scipy_rotvec() -> None:
    rotvecs = rotvecs_to_test()
    matrices = Rotation.from_rotvec(rotvecs).as_matrix()
    ours = log_so3(matrices)
    np.testing.assert_allclose(ours, Rotation.from_matrix(matrices).as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(ours, rotvecs, atol=1e-9)  # below pi the log is unique
    single = np.array([_log_so3_single(m.ravel().tolist())[:3] for m in matrices])
    np.testing.assert_allclose(single, ours, atol=1e-14)


def test_log_at_exactly_zero_and_pi() -> None:
    np.testing.assert_array_equal(log_so3(np.eye(3)), np.zeros(3))
    for axis in np.eye(3):
        half_turn = Rotation.from_rotvec(np.pi * axis).as_matrix()
        v = log_so3(half_turn)
        assert np.linalg.norm(v) == pytest.approx(np.pi)
        np.testing.assert_allclose(exp_so3(v), half_turn, atol=1e-12)


def test_exp_log_round_trip() -> None:
    rotvecs = rotvecs_to_test()
    np.testing.assert_allclose(
        exp_so3(rotvecs), Rotation.from_rotvec(rotvecs).as_matrix(), atol=1e-12
    )
    np.testing.assert_allclose(log_so3(exp_so3(rotvecs)), rotvecs, atol=1e-9)


def test_pose_error_is_base_frame_and_current_to_target() -> None:
    rc = Rotation.random(50, random_state=1).as_matrix()
    rt = Rotation.random(50, random_state=2).as_matrix()
    tc, tt = np.tile(np.eye(4), (50, 1, 1)), np.tile(np.eye(4), (50, 1, 1))
    tc[:, :3, :3], tt[:, :3, :3] = rc, rt
    tc[:, :3, 3], tt[:, :3, 3] = RNG.normal(size=(50, 3)), RNG.normal(size=(50, 3))
    err = pose_error(tc, tt)
    np.testing.assert_allclose(err.error6[:, :3], tt[:, :3, 3] - tc[:, :3, 3])
    # exp(omega) R_C = R_T, and omega = R_C log(R_C^T R_T) (eq. 3.7)
    np.testing.assert_allclose(exp_so3(err.error6[:, 3:]) @ rc, rt, atol=1e-12)
    body = log_so3(np.swapaxes(rc, 1, 2) @ rt)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", rc, body), err.error6[:, 3:], atol=1e-12)
    np.testing.assert_allclose(err.angle_error, np.linalg.norm(rotation_error(rc, rt), axis=1))
    out = np.empty(6)
    pos, ang = pose_error_single(tc[0], tt[0], out)
    np.testing.assert_allclose(out, err.error6[0], atol=1e-14)
    assert pos == pytest.approx(err.position_error[0]) and ang == pytest.approx(err.angle_error[0])


# ------------------------------------------------------------------ tracking
def check_result(model: UpperBodyModel, result: TrackResult, hand: np.ndarray) -> None:
    """Every frame converged, and an independent FK confirms the reported errors."""
    assert result.all_converged and not result.flags.any()
    err = pose_error(model.hand_pose(result.q), hand)
    assert np.all(err.position_error <= TOL_M) and np.all(err.angle_error <= TOL_RAD)
    np.testing.assert_allclose(err.position_error, result.position_error, atol=1e-12)
    np.testing.assert_allclose(err.angle_error, result.angle_error, atol=1e-9)


@pytest.mark.parametrize("method", ["ln", "wln_cwm", "qp_cwm"])
def test_one_forward_kinematics_per_posture(
    model: UpperBodyModel, smooth: np.ndarray, method: str, monkeypatch
) -> None:
    """The tracker computes the chain once per posture it reaches: the start, then one per
    step (a point begins where the previous one ended, whose kinematics are known), and the
    postures it reports are those of an independent forward kinematics."""
    from rhubm_qp.body.kinematics import PostureKinematics

    seen: list[bytes] = []
    call = PostureKinematics.__call__

    def counted(self, q):
        seen.append(np.asarray(q, dtype=float).tobytes())
        return call(self, q)

    monkeypatch.setattr(PostureKinematics, "__call__", counted)
    hand = model.hand_pose(smooth)
    hand[100:, :3, 3] += 0.02  # a jump: some points take several steps
    result = track(model, hand, smooth[0], method=method, schedule="drinking")
    assert result.iterations.sum() > len(smooth)
    assert len(seen) == 1 + int(result.iterations.sum())
    assert all(a != b for a, b in itertools.pairwise(seen))  # never twice in a row
    monkeypatch.undo()
    err = pose_error(model.hand_pose(result.q), hand)
    np.testing.assert_allclose(err.position_error, result.position_error, atol=1e-12)
    np.testing.assert_allclose(err.angle_error, result.angle_error, atol=1e-9)


@pytest.mark.parametrize(
    ("method", "schedule"),
    [
        ("ln", None),
        ("wln", None),
        ("wln_cwm", None),
        ("wln_cwm", "drinking"),
        ("wln_cwm", "higher_cabinet"),
        ("wln_cwm", "jug_to_shelf_lma"),
    ],
)
def test_tracks_a_smooth_trajectory(
    model: UpperBodyModel, smooth: np.ndarray, method: str, schedule: str | None
) -> None:
    hand = model.hand_pose(smooth)
    result = track(model, hand, smooth[0], method=method, schedule=schedule)
    check_result(model, result, hand)
    assert result.method == method and result.q.shape == (200, 10)
    assert result.iterations[0] == 0  # q0 already meets frame 0
    if schedule is not None:
        assert result.schedule == schedule and result.phase[0] == "P1"
        assert set(result.criterion) <= {"LM", "AVR", "LVR", "LMA"}


def test_weight_components_recorded(model: UpperBodyModel, smooth: np.ndarray) -> None:
    hand = model.hand_pose(smooth[:20])
    ln = track(model, hand, smooth[0], method="ln")
    assert np.all(np.isnan(ln.weights))
    wln = track(model, hand, smooth[0], method="wln")
    np.testing.assert_allclose(wln.weights[1:, 0], np.broadcast_to(model.link_weights, (19, 10)))
    assert np.all(np.isnan(wln.weights[:, 1:]))  # no joint-limit or gradient part in plain WLN
    assert np.all(np.isnan(wln.weights[0]))  # frame 0 took no step
    cwm = track(model, hand, smooth[0], method="wln_cwm", schedule="brushing_hair")
    assert np.all(np.isfinite(cwm.weights[1:])) and np.all(cwm.weights[1:] >= 0.0)


def test_error_decreases_over_iterations(model: UpperBodyModel) -> None:
    for q0 in RNG.uniform(model.lower, model.upper, size=(3, 10)):
        target = model.hand_pose(q0 + RNG.normal(scale=0.15, size=10))[None]
        errors = []
        for max_iter in range(8):
            r = track(model, target, q0, method="ln", max_iter=max_iter)
            errors.append(r.position_error[0] / MAX_STEP_POSITION_M + r.angle_error[0])
            if r.converged[0]:
                break
        assert all(b < a for a, b in itertools.pairwise(errors)), errors


def test_large_jump_is_subdivided(model: UpperBodyModel) -> None:
    q0 = 0.5 * (model.lower + model.upper)
    start = model.hand_pose(q0)
    target = start.copy()
    target[:3, 3] += np.array([0.05, 0.0, 0.0])  # 50 mm: at most 10 mm per step
    r = track(model, target[None], q0, method="ln")
    assert r.converged[0] and r.iterations[0] >= 5


def test_met_target_takes_no_step(model: UpperBodyModel) -> None:
    q0 = RNG.uniform(model.lower, model.upper)
    hand = np.repeat(model.hand_pose(q0)[None], 3, axis=0)
    for method in ("ln", "wln", "wln_cwm"):
        r = track(model, hand, q0, method=method, schedule="drinking")
        assert np.all(r.iterations == 0) and r.all_converged
        np.testing.assert_array_equal(r.q, np.repeat(q0[None], 3, axis=0))


def test_unreachable_target_is_flagged_not_raised(model: UpperBodyModel) -> None:
    q0 = 0.5 * (model.lower + model.upper)
    hand = np.repeat(model.hand_pose(q0)[None], 4, axis=0)
    hand[:, :3, 3] += np.array([3.0, 0.0, 0.0])  # 3 m away
    for method in ("ln", "wln", "wln_cwm"):
        r = track(model, hand, q0, method=method, max_iter=30)
        assert not r.converged.any() and r.flags.all()
        assert set(r.status) == {"not_converged"}
        assert np.all(np.isfinite(r.q)) and np.all(np.isfinite(r.position_error))
        assert np.all(r.position_error > 2.0) and np.all(r.iterations == 30)
        assert any("did not converge" in m for m in r.messages)


@pytest.mark.parametrize(
    ("hand", "match"),
    [
        (np.eye(4), "shape"),
        (np.zeros((0, 4, 4)), "shape"),
        (np.ones((3, 4, 3)), "shape"),
        ("poses", "numbers"),
    ],
)
def test_bad_hand_shape(model: UpperBodyModel, hand: object, match: str) -> None:
    with pytest.raises(TrackingError, match=match):
        track(model, hand, np.zeros(10))


def test_bad_hand_values_name_the_frame(model: UpperBodyModel) -> None:
    hand = np.repeat(model.hand_pose(np.zeros(10))[None], 5, axis=0)
    bad = hand.copy()
    bad[3, 0, 3] = np.nan
    with pytest.raises(TrackingError, match="frame 3"):
        track(model, bad, np.zeros(10))
    skew = hand.copy()
    skew[2, :3, :3] *= 1.1  # not orthonormal
    with pytest.raises(TrackingError, match="pose 2"):
        track(model, skew, np.zeros(10))
    mirrored = hand.copy()
    mirrored[1, :3, 0] *= -1.0  # det -1
    with pytest.raises(TrackingError, match="pose 1"):
        track(model, mirrored, np.zeros(10))


def test_bad_start_and_options(model: UpperBodyModel) -> None:
    hand = model.hand_pose(np.zeros(10))[None]
    with pytest.raises(TrackingError, match="q0"):
        track(model, hand, np.zeros(9))
    with pytest.raises(TrackingError, match="q0"):
        track(model, hand, np.full(10, np.nan))
    with pytest.raises(TrackingError, match="q0"):
        track(model, hand, np.zeros((2, 10)))
    with pytest.raises(TrackingError, match="tol_mm"):
        track(model, hand, np.zeros(10), tol_mm=0.0)
    with pytest.raises(TrackingError, match="max_iter"):
        track(model, hand, np.zeros(10), max_iter=-1)
    with pytest.raises(TrackingError, match="unknown method"):
        track(model, hand, np.zeros(10), method="nope")


def test_start_outside_limits_is_reported(model: UpperBodyModel) -> None:
    q0 = 0.5 * (model.lower + model.upper)
    q0[6] = model.upper[6] + 0.2  # elbow past its limit
    r = track(model, model.hand_pose(q0)[None], q0)
    assert len(r.start_violations) == 1 and "elbow_flexion" in r.start_violations[0]
    assert r.outside_limits[0] and any("q0 outside" in m for m in r.messages)


class _Stub:
    """A stand-in method: LN, but returning a chosen status or a NaN step."""

    name = "stub"
    uses_criterion = False
    hard_limits = False

    def __init__(self, status: str = "ok", nan: bool = False) -> None:
        self.status, self.nan, self.ln = status, nan, LN()

    def step(
        self, model: object, q: np.ndarray, error6: np.ndarray, state: StepState
    ) -> StepResult:
        dq = self.ln.step(model, q, error6, state).dq  # type: ignore[arg-type]
        return StepResult(np.full(10, np.nan) if self.nan else dq, None, False, self.status)


def test_method_object_fallback_and_nan_steps_are_flagged(
    model: UpperBodyModel, smooth: np.ndarray
) -> None:
    hand = model.hand_pose(smooth[:5])
    r = track(model, hand, smooth[0], method=_Stub("qp_failed_fallback"))
    assert r.method == "stub" and r.all_converged
    assert r.flags[1:].all() and set(r.status[1:]) == {"qp_failed_fallback"}
    r = track(model, hand, smooth[0], method=_Stub(nan=True))
    assert np.all(np.isfinite(r.q)) and r.flags[1:].all() and not r.converged[1:].any()
    assert all(s == "step_failed" for s in r.status[1:])
    assert all("non-finite" in e for e in r.errors[1:]) and r.errors[0] == ""


@pytest.mark.skipif(
    importlib.util.find_spec("mink") is None, reason="mink (the QP methods) not available"
)
def test_qp_methods_run_through_the_same_loop(model: UpperBodyModel, smooth: np.ndarray) -> None:
    hand = model.hand_pose(smooth[:10])
    for method in ("qp", "qp_wln", "qp_cwm"):
        r = track(model, hand, smooth[0], method=method, schedule="drinking", solver="daqp")
        check_result(model, r, hand)


class _SpoilingStep:
    """LN, except that on every fifth point it scribbles over the Jacobian it was handed and
    the tracker's kinematics record, then fails: what a careless user method might do."""

    name = "spoiling"
    uses_criterion = False
    hard_limits = False

    def __init__(self, spoil: bool) -> None:
        self.ln, self.spoil = LN(), spoil

    def step(self, model, q, error6, state):
        from rhubm_qp.exceptions import RhubmError

        if state.frame % 5 == 0:
            if self.spoil:
                state.jacobian[:] = 1.0
                state.kinematics(np.zeros(10))
            raise RhubmError("refused")
        return self.ln.step(model, q, error6, state)


def test_a_failed_step_that_spoils_the_kinematics_changes_nothing_after_it(
    model: UpperBodyModel, smooth: np.ndarray
) -> None:
    """After a failed step the tracker computes the kinematics again: what the method did to
    the Jacobian it was handed (or to the kinematics record) never reaches the next point."""
    hand = model.hand_pose(smooth)
    hand[:, :3, 3] += 0.01  # every point needs a step
    clean = track(model, hand, smooth[0], method=_SpoilingStep(spoil=False))
    spoiled = track(model, hand, smooth[0], method=_SpoilingStep(spoil=True))
    assert (clean.status[0], clean.status[5]) == ("step_failed", "step_failed")
    np.testing.assert_array_equal(spoiled.q, clean.q)
    np.testing.assert_array_equal(spoiled.position_error, clean.position_error)
