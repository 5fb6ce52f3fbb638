"""The compiled single-posture criterion gradients (:mod:`rhubm_qp.criteria._kinematics`: LM/AM,
LVR/AVR, LMA/AMA) against the numpy code they replace (each criterion's ``_numpy_gradient_at``)
and against central differences of the criterion's value, at real postures (the measured joint
angles of the sample trials, their hand's directions of motion), random and singular ones; the
compiled functions against their own Python source bit for bit.

The tests that do not need numba run on either path: ``RHUBM_QP_NO_JIT=1 pytest
tests/test_gradient_kernels.py`` checks the fallback against finite differences the same way.
"""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp._plumbing.jit import ENABLED
from rhubm_qp.body.kinematics import dh_frames
from rhubm_qp.criteria import AM, AMA, AVR, LM, LMA, LVR, CriterionContext
from rhubm_qp.criteria import _kinematics as kernels
from rhubm_qp.datasets import open_dataset
from rhubm_qp.datasets.sample import sample_folder

CRITERIA = (LM, AM, LVR, AVR, LMA, AMA)
DIRECTIONAL = (LVR, AVR, LMA, AMA)

needs_numba = pytest.mark.skipif(
    not ENABLED, reason="numba is not installed (pip install rhubm-qp[fast]): no kernels to test"
)


@pytest.fixture(scope="module")
def real():
    """Every 7th frame of two sample trials: the measured postures and the hand's motion
    (position and orientation differences between frames: a 6-vector direction)."""
    dataset = open_dataset(sample_folder())
    postures, directions, models = [], [], []
    for task in ("forward_reach", "drink"):
        trial = dataset.load("ADL003", task, 1)
        hand = trial.hand
        for n in range(1, trial.q.shape[0], 7):
            linear = hand[n, :3, 3] - hand[n - 1, :3, 3]
            relative = hand[n, :3, :3] @ hand[n - 1, :3, :3].T
            angular = 0.5 * np.array(
                [
                    relative[2, 1] - relative[1, 2],
                    relative[0, 2] - relative[2, 0],
                    relative[1, 0] - relative[0, 1],
                ]
            )
            postures.append(trial.q[n])
            directions.append(np.concatenate([linear, angular]))
            models.append(trial.model)
    return models, np.array(postures), np.array(directions)


def contexts(rng, direction):
    """The contexts the fast path meets: the tracker's 6-vector, a 3-vector, one row, custom
    weights, the hand at rest."""
    return [
        CriterionContext.unchecked(direction, 0.0),
        CriterionContext(direction=direction[:3] if rng.random() < 0.5 else direction[3:]),
        CriterionContext(direction=direction[None, :], weights=rng.uniform(0.5, 9.0, 10)),
        CriterionContext(direction=np.zeros(6)),
    ]


def central_difference(criterion, model, q, context, h=1e-6):
    """The criterion's ``value_at`` differenced joint by joint (eq. 6.19)."""
    kinematics, out = model.single_kinematics(), np.empty(10)
    for j in range(10):
        step = np.zeros(10)
        step[j] = h
        kinematics(q + step)
        plus = criterion.value_at(model, kinematics, context)
        kinematics(q - step)
        out[j] = (plus - criterion.value_at(model, kinematics, context)) / (2 * h)
    return out


# ------------------------------------------------------------------- against the numpy code
@needs_numba
@pytest.mark.parametrize("criterion", CRITERIA, ids=lambda c: c.name)
def test_compiled_gradient_equals_the_numpy_gradient(real, model, rng, criterion):
    models, postures, directions = real
    wide = rng.uniform(model.lower - 0.3, model.upper + 0.3, size=(20, 10))
    cases = [*zip(models, postures, directions, strict=True)]
    cases += [(model, q, rng.normal(size=6)) for q in np.concatenate([wide, np.zeros((1, 10))])]
    differing = 0
    for body, q, direction in cases:
        kinematics = body.single_kinematics()
        kinematics(q)
        for context in contexts(rng, direction):
            fast = criterion.gradient_at(body, kinematics, context)
            reference = criterion._numpy_gradient_at(body, kinematics, context)
            assert fast.shape == (10,) and fast.dtype == np.float64
            scale = float(np.abs(reference).max())
            np.testing.assert_allclose(fast, reference, rtol=0, atol=5e-14 * scale)
            differing += int(np.any(fast != reference))
            if scale == 0.0:  # the hand at rest (or a singular block): zeros on both paths
                np.testing.assert_array_equal(fast, 0.0)
    # the kernel ran (not the fallback): its sums differ from BLAS's in the last bits somewhere
    assert differing > 0


@needs_numba
def test_a_jacobian_the_kernels_cannot_take_gets_the_numpy_code(model, rng):
    """A caller's ``adopt`` may hand over any array: a float64 (6, 10) one of any layout goes
    to the kernels, anything else to the numpy code (float32 here: equal to its rounding)."""
    q = random_q(model, rng, 1)[0]
    jacobian = model.jacobian(q)
    context = CriterionContext(direction=rng.normal(size=6))
    reference = model.single_kinematics().adopt(q, jacobian)
    fortran = model.single_kinematics().adopt(q, np.asfortranarray(jacobian))
    single = model.single_kinematics().adopt(q, jacobian.astype(np.float32))
    assert kernels.compiled_jacobian(fortran) is fortran.jacobian
    assert kernels.compiled_jacobian(single) is None
    assert kernels.compiled_jacobian(model.single_kinematics().adopt(q, jacobian.T)) is None
    for criterion in CRITERIA:
        expected = criterion.gradient_at(model, reference, context)
        scale = np.abs(expected).max()
        got = criterion.gradient_at(model, fortran, context)
        np.testing.assert_allclose(got, expected, rtol=0, atol=5e-14 * scale)
        got = criterion.gradient_at(model, single, context)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5 * scale)


# ---------------------------------------------------------------- against finite differences
@pytest.mark.parametrize("criterion", CRITERIA, ids=lambda c: c.name)
def test_gradient_at_matches_central_differences_at_real_postures(real, rng, criterion):
    models, postures, directions = real
    for body, q, direction in list(zip(models, postures, directions, strict=True))[::3]:
        kinematics = body.single_kinematics()
        kinematics(q)
        for context in contexts(rng, direction)[:3]:
            analytic = criterion.gradient_at(body, kinematics, context)
            numeric = central_difference(criterion, body, q, context)
            scale = float(np.abs(numeric).max())
            assert scale > 0.0
            np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-5 * scale)


class PointChain:
    """The model's chain with every link length zero: ``Jv = z_i x p`` of rank 2 (a singular
    Gram matrix), the axes those of the model (as in ``tests/test_criteria.py``)."""

    def __init__(self, model):
        from rhubm_qp.body.geometry import ChainGeometry

        g = model.geometry
        zeros = np.zeros(10)
        self.geometry = ChainGeometry(
            g.alpha, zeros, zeros, g.offset, g.sign, g.hand_length, g.transform_base_to_dh0
        )
        self.model = model

    def jacobian(self, q):
        frames = dh_frames(self.geometry, q[None])[0]
        palm = frames[10, :3, :3] @ self.model.transform_10_to_hand[:3, 3]
        axes = frames[1:, :3, 2] * self.model.sign[:, None]
        return np.ascontiguousarray(np.vstack([np.cross(axes, palm).T, axes.T])), palm


def test_singular_block_gives_a_zero_gradient_on_both_paths(model, rng):
    chain = PointChain(model)
    for q in random_q(model, rng, 4):
        jacobian, palm = chain.jacobian(q)
        kinematics = model.single_kinematics().adopt(q, jacobian)
        np.testing.assert_array_equal(LM.gradient_at(model, kinematics), 0.0)
        np.testing.assert_array_equal(LM._numpy_gradient_at(model, kinematics), 0.0)
        for direction in (palm, np.cross(palm, [0.0, 1.0, 0.0])):  # along / across the "arm"
            context = CriterionContext(direction=direction)
            np.testing.assert_array_equal(LVR.gradient_at(model, kinematics, context), 0.0)
            np.testing.assert_array_equal(LVR._numpy_gradient_at(model, kinematics, context), 0.0)
        # a force along the arm needs no torque: MA defined as 0, its gradient 0
        along = CriterionContext(direction=palm)
        np.testing.assert_array_equal(LMA.gradient_at(model, kinematics, along), 0.0)
        np.testing.assert_array_equal(LMA._numpy_gradient_at(model, kinematics, along), 0.0)
        # across it the torque is not zero: both paths give the same (non-zero) gradient
        across = CriterionContext(direction=np.cross(palm, [0.0, 1.0, 0.0]))
        fast = LMA.gradient_at(model, kinematics, across)
        reference = LMA._numpy_gradient_at(model, kinematics, across)
        assert np.abs(reference).max() > 0.0
        np.testing.assert_allclose(fast, reference, rtol=0, atol=5e-14 * np.abs(reference).max())


@pytest.mark.parametrize("criterion", DIRECTIONAL, ids=lambda c: c.name)
def test_a_direction_at_the_zero_threshold(model, rng, criterion):
    """Just above ``ZERO_DIRECTION`` a direction counts (normalised), at it the hand rests."""
    from rhubm_qp.criteria.context import ZERO_DIRECTION

    kinematics = model.single_kinematics()
    kinematics(random_q(model, rng, 1)[0])
    unit = np.array([0.6, 0.0, 0.8])
    at_rest = CriterionContext(direction=unit * ZERO_DIRECTION)
    np.testing.assert_array_equal(criterion.gradient_at(model, kinematics, at_rest), 0.0)
    moving = CriterionContext(direction=unit * (2 * ZERO_DIRECTION))
    expected = criterion.gradient_at(model, kinematics, CriterionContext(direction=unit))
    got = criterion.gradient_at(model, kinematics, moving)
    assert np.abs(expected).max() > 0.0
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14 * np.abs(expected).max())


# ------------------------------------------------------------------ against their own source
@needs_numba
def test_kernels_are_their_python_source_bit_for_bit(real, rng):
    models, postures, directions = real
    kinematics = models[0].single_kinematics()
    weights = np.asarray(models[0].link_weights)
    for q, direction in zip(postures[::4], directions[::4], strict=True):
        jacobian = kinematics(q)[1]
        for linear in (True, False):
            k = rng.normal(size=(3, 10))
            for kernel, args in (
                (kernels.CONTRACT, (jacobian, linear, k)),
                (kernels.MANIPULABILITY_GRADIENT, (jacobian, linear)),
                (kernels.VELOCITY_RATIO_GRADIENT, (jacobian, linear, direction, 3, weights)),
                (kernels.VELOCITY_RATIO_GRADIENT, (jacobian, linear, direction, 0, weights)),
                (kernels.MECHANICAL_ADVANTAGE_GRADIENT, (jacobian, linear, direction, 0, weights)),
            ):
                compiled, python = np.full(10, np.nan), np.full(10, np.nan)
                kernel(*args, compiled)
                kernel.py_func(*args, python)
                np.testing.assert_array_equal(compiled, python)
                assert np.all(np.isfinite(compiled))
        gram = jacobian[:3] @ jacobian[:3].T
        compiled, python = np.empty((3, 3)), np.empty((3, 3))
        assert kernels.ADJUGATE(gram, compiled) == kernels.ADJUGATE.py_func(gram, python)
        np.testing.assert_array_equal(compiled, python)
        adjugate, det, regular = kernels.gram_adjugate_single(gram)
        assert regular and kernels.ADJUGATE(gram, compiled) == det
        np.testing.assert_array_equal(compiled, adjugate)  # the numpy cofactors, bit for bit
