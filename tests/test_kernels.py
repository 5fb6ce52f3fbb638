"""The compiled kernels (numba, the ``fast`` extra) against the numpy code they replace, MuJoCo
and finite differences; the compiled functions against their own Python source bit for bit;
and the pure-numpy fallback (``RHUBM_QP_NO_JIT=1``) giving the same tracks.

The suite's install (``.[test]``, ``requirements/lock-test.txt``) has numba, so CI runs the
compiled paths; a test that needs them says so if numba is missing instead of passing.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp._plumbing.jit import ENABLED
from rhubm_qp.body.kinematics import dh_frames, kernels
from rhubm_qp.body.rotations import (
    _POSE_ERROR,
    _log_so3_single,
    _pose_error_into,
    _pose_error_numpy,
    pose_error,
    pose_error_single,
)
from rhubm_qp.criteria.weights import JOINT_LIMIT_WEIGHT_CAP, CombinedWeights, combined_weights
from rhubm_qp.criteria.weights.single import JOINT_LIMIT, joint_limit_into
from rhubm_qp.tasks import HAND_SITE, configuration_for

needs_numba = pytest.mark.skipif(
    not ENABLED, reason="numba is not installed (pip install rhubm-qp[fast]): no kernels to test"
)


def _postures(model, rng, n):
    """Random postures inside, at and beyond the limits (the tracker meets all three)."""
    q = random_q(model, rng, n)
    q[0] = model.lower
    q[1] = model.upper
    q[2] = model.upper + 0.2
    return q


# ----------------------------------------------------------------------------- the chain
@needs_numba
def test_chain_kernel_equals_the_numpy_chain_mujoco_and_finite_differences(model, rng):
    kinematics = model.single_kinematics()
    reference = model.single_kinematics()
    configuration = configuration_for(model)
    site = mujoco.mj_name2id(configuration.model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
    for q in _postures(model, rng, 12):
        hand, jac = kinematics(q)
        ref_hand, ref_jac = reference._numpy_chain(q)
        np.testing.assert_allclose(hand, ref_hand, rtol=0, atol=2e-15)
        np.testing.assert_allclose(jac, ref_jac, rtol=0, atol=2e-15)
        np.testing.assert_allclose(kinematics.frames, reference.frames, rtol=0, atol=2e-15)
        np.testing.assert_allclose(
            kinematics.frames, dh_frames(model.geometry, q[None])[0], rtol=0, atol=1e-14
        )
        configuration.update(q)
        mj = np.empty((6, 10))
        mujoco.mj_jacSite(configuration.model, configuration.data, mj[:3], mj[3:], site)
        np.testing.assert_allclose(jac, mj, rtol=0, atol=1e-12)
        # the linear rows by central differences of the hand position
        h = 1e-6
        for j in range(10):
            step = np.zeros(10)
            step[j] = h
            up = model.hand_pose(q + step)[:3, 3]
            down = model.hand_pose(q - step)[:3, 3]
            np.testing.assert_allclose(jac[:3, j], (up - down) / (2 * h), rtol=0, atol=1e-8)


@needs_numba
def test_chain_kernel_is_its_python_source_bit_for_bit(model, rng):
    """The compiled function does the Python function's float operations (no fast-math)."""
    kinematics = model.single_kinematics()
    for q in _postures(model, rng, 4):
        args = (
            q,
            kinematics._sign,
            kinematics._offset,
            kinematics._trig_coefficients,
            kinematics._template_rows,
            kinematics._tool,
        )
        out = [kinematics._frames.copy(), np.empty((4, 4)), np.empty((6, 10))]
        ref = [kinematics._frames.copy(), np.empty((4, 4)), np.empty((6, 10))]
        kernels.CHAIN(*args, *out)
        kernels.chain(*args, *ref)
        for a, b in zip(out, ref, strict=True):
            np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------------------- pose error
@needs_numba
def test_pose_error_kernel_equals_the_numpy_path(model, rng):
    out, ref = np.empty(6), np.empty(6)
    qs = _postures(model, rng, 20)
    poses = model.hand_pose(qs)
    targets = model.hand_pose(qs[::-1] + 0.01)
    for current, target in zip(poses, targets, strict=True):
        pos, ang = pose_error_single(current, target, out)
        pos_ref, ang_ref = _pose_error_numpy(current, target, ref)
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-14)
        assert abs(pos - pos_ref) <= 1e-15 and abs(ang - ang_ref) <= 1e-14
        full = pose_error(current, target)
        np.testing.assert_allclose(out, full.error6, rtol=0, atol=1e-12)
        # bit for bit against its own Python source
        python = np.empty(6)
        assert _pose_error_into(current, target, python) == (pos, ang)
        np.testing.assert_array_equal(python, out)


@needs_numba
def test_pose_error_kernel_near_pi_and_zero(rng):
    """The two branches of the log (cos phi < 0 up to pi, and the small-angle series)."""
    out = np.empty(6)
    for angle in (0.0, 1e-9, 0.5, np.pi - 1e-9, np.pi):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        rotation = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
        target = np.eye(4)
        target[:3, :3] = rotation
        _, ang = _POSE_ERROR(np.eye(4), target, out)
        assert abs(ang - angle) < 1e-9
        assert abs(np.linalg.norm(out[3:]) - angle) < 1e-9
        expected = _log_so3_single(rotation.ravel().tolist())
        np.testing.assert_allclose(out[3:], expected[:3], rtol=0, atol=1e-12)


# -------------------------------------------------------------------- joint-limit weights
@needs_numba
def test_joint_limit_kernel_equals_the_plain_float_code_bit_for_bit(model, rng):
    weights = CombinedWeights(model)
    weights._set_limits(model.ranges)
    qs = _postures(model, rng, 30)
    for q, q_prev in zip(qs, np.roll(qs, 1, axis=0), strict=True):
        for prev in (None, q_prev, q + 1e-3, q.copy()):  # q.copy(): a joint that stays put
            expected = weights._joint_limit(q.tolist(), None if prev is None else prev.tolist())
            out = np.empty(10)
            ok = JOINT_LIMIT(
                q,
                q if prev is None else prev,
                prev is not None,
                weights._lower,
                weights._upper,
                weights._span2,
                1.0,
                out,
            )
            assert ok == (expected is not None)
            if expected is not None:
                np.testing.assert_array_equal(out, expected)
                python = np.empty(10)
                joint_limit_into(
                    q,
                    q if prev is None else prev,
                    prev is not None,
                    weights._lower,
                    weights._upper,
                    weights._span2,
                    1.0,
                    python,
                )
                np.testing.assert_array_equal(python, out)
                checked = combined_weights(model, q, q_prev=prev)
                np.testing.assert_array_equal(out, checked.joint_limit)


@needs_numba
def test_joint_limit_kernel_cases(model):
    """C1 approaching (k |dH/dq|), C2 moving away (0), C3 at a limit (the cap), C4 coming
    back from beyond (0), and a joint just inside a limit (the checked code decides)."""
    weights = CombinedWeights(model, k=2.0)
    weights._set_limits(model.ranges)
    lower, upper = model.lower, model.upper
    mid = 0.5 * (lower + upper)

    def run(q, prev):
        out = np.empty(10)
        ok = JOINT_LIMIT(q, prev, True, weights._lower, weights._upper, weights._span2, 2.0, out)
        return ok, out

    q = mid.copy()
    q[0] = lower[0] + 0.1  # joint 0 approaching its lower limit from mid-range
    ok, out = run(q, mid)
    span = upper[0] - lower[0]
    gap = (upper[0] - q[0]) * (q[0] - lower[0])
    expected = 2.0 * abs(span**2 * (2 * q[0] - upper[0] - lower[0]) / (4 * gap * gap))
    assert ok and out[0] == expected  # C1
    ok, out = run(mid, q)
    assert ok and out[0] == 0.0  # C2: moving away
    at = mid.copy()
    at[1] = upper[1]
    ok, out = run(at, mid)
    assert ok and out[1] == JOINT_LIMIT_WEIGHT_CAP  # C3
    beyond, back = mid.copy(), mid.copy()
    beyond[2], back[2] = upper[2] + 0.2, upper[2] + 0.1
    ok, out = run(back, beyond)
    assert ok and out[2] == 0.0  # C4
    # inside by less than _SAFE_GAP (a range starting at 0): the checked code's numpy rules
    low, high = np.zeros(10), np.ones(10)
    near = np.full(10, 0.5)
    near[3] = 1e-120
    ok = JOINT_LIMIT(near, near, False, low, high, (high - low) ** 2, 2.0, np.empty(10))
    assert not ok


# ---------------------------------------------------------------------------- fallback
def test_the_numpy_fallback_tracks_the_same(tmp_path):
    """Without numba (``RHUBM_QP_NO_JIT=1``) every kernel is off and the tracks are those of
    the compiled paths to rounding (this process: compiled where numba is installed)."""
    script = (
        "import json, numpy as np\n"
        "from rhubm_qp._plumbing.jit import ENABLED\n"
        "from rhubm_qp.datasets import open_dataset\n"
        "from rhubm_qp.datasets.sample import sample_folder\n"
        "from rhubm_qp.ik import track\n"
        "trial = open_dataset(sample_folder()).load('ADL003', 'forward_reach', 1)\n"
        "out = {'enabled': ENABLED}\n"
        "for name in ('ln', 'wln_cwm', 'qp_cwm', 'qp_human'):\n"
        "    r = track(trial.model, trial.hand, trial.q[0], method=name, time=trial.time,\n"
        "              task=trial.task)\n"
        "    out[name] = r.q.tolist()\n"
        "print(json.dumps(out))\n"
    )
    runs = {}
    for label, value in (("numpy", "1"), ("compiled", "0")):
        env = {**os.environ, "RHUBM_QP_NO_JIT": value}
        done = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True
        )
        runs[label] = json.loads(done.stdout.strip().splitlines()[-1])
    assert runs["numpy"]["enabled"] is False
    assert runs["compiled"]["enabled"] is ENABLED
    for name in ("ln", "wln_cwm", "qp_cwm", "qp_human"):
        a, b = np.array(runs["numpy"][name]), np.array(runs["compiled"][name])
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11, err_msg=name)


@needs_numba
def test_a_kernel_calling_another_modules_kernel_is_cached_under_that_modules_source():
    """numba's cache checks only the function's own file: ``njit(..., depends=)`` puts the
    hash of the modules it calls into the cache entry's name (an edit there: a new entry), and
    leaves the function given untouched."""
    from rhubm_qp._plumbing.jit import njit
    from rhubm_qp.ik import fast_step

    def twice(x):
        return 2.0 * x

    plain = njit(twice)
    linked = njit(twice, ("rhubm_qp.criteria.weights.single",))
    assert twice.__qualname__.endswith("twice")
    assert plain.py_func.__qualname__ == twice.__qualname__
    assert linked.py_func.__qualname__.startswith(twice.__qualname__ + "_")
    assert linked(3.0) == plain(3.0) == 6.0
    assert fast_step._WEIGHTS_QP.py_func.__qualname__.startswith("weights_qp_")
