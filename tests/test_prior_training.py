"""Training's shortcuts give the numbers of the plain computation: the surrogate's kept frames
and per-row gains, the gain searches in lockstep and the trial rows kept per process.

The reference for the surrogate is :func:`_plain_surrogate` below, the surrogate as it was
before these shortcuts (every live row's frames computed at every iteration, one gain for all
rows); the fold-level check against the released code path is in ``tests/test_human_cli.py``
(recorded numbers of ``main``'s training on three real participants).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.body.joints import LANDMARK_FRAME, NUM_JOINTS
from rhubm_qp.body.kinematics.multi import MultiChain
from rhubm_qp.body.rotations import log_so3
from rhubm_qp.exceptions import PriorError
from rhubm_qp.prior import TrainingTrial, train_prior
from rhubm_qp.prior import posture_prior as pp
from rhubm_qp.prior.fit import _unpack, fit_gains, fit_gains_together
from rhubm_qp.prior.gains import DEFAULT_GAINS, IKGains
from rhubm_qp.prior.surrogate import (
    KKT_DAMPING,
    STEP_ANGLE_RAD,
    STEP_POSITION_M,
    SurrogateTrial,
    surrogate_score,
    surrogate_scores,
    track_surrogate,
)

_ELBOW, _SHOULDER = LANDMARK_FRAME["elbow"], LANDMARK_FRAME["shoulder"]


def _plain_surrogate(trials, gains, tol_mm=1.0, tol_deg=1.0, max_iter=8):
    """The surrogate before the kept frames (rhubm_qp.prior.surrogate at 94268bf, with the start
    offset of branch prior at 23179bc), verbatim in its arithmetic: one gain for all rows,
    every row's frames computed at every iteration."""

    def wrap(a):
        return (a + np.pi) % (2.0 * np.pi) - np.pi

    def pad(arrays, length):
        out = np.empty((len(arrays), length, *arrays[0].shape[1:]))
        for b, a in enumerate(arrays):
            out[b, : a.shape[0]] = a
            out[b, a.shape[0] :] = a[-1]
        return out

    chain = MultiChain([t.model for t in trials])
    lengths = np.array([t.hand.shape[0] for t in trials])
    steps = int(lengths.max())
    target = pad([t.hand for t in trials], steps)
    q_star = pad([t.q_star for t in trials], steps)
    elbow_rel = pad([t.elbow for t in trials], steps)
    arm = np.array([float(t.model.subject.upper_arm + t.model.subject.forearm) for t in trials])
    rows = len(trials)
    w = np.asarray(gains.weights, dtype=float)
    c_e = float(gains.elbow_cost)
    alpha = float(gains.alpha)
    q = np.stack([np.asarray(t.q0, dtype=float) for t in trials])
    k_offset = float(gains.start_offset)  # as branch prior at 23179bc, one gain for all rows
    if k_offset > 0.0:
        _, frames0 = chain.hand_and_frames(q)
        e0, s0 = LANDMARK_FRAME["elbow"], LANDMARK_FRAME["shoulder"]
        measured = (frames0[:, e0, :3, 3] - frames0[:, s0, :3, 3]) / arm[:, None]
        q_star = q_star + k_offset * wrap(q - q_star[:, 0])[:, None]
        elbow_rel = elbow_rel + k_offset * (measured - elbow_rel[:, 0])[:, None]
    out = np.empty((rows, steps, NUM_JOINTS))
    out[:, 0] = q
    tol_p, tol_r = tol_mm * 1e-3, math.radians(tol_deg)
    diag = np.arange(NUM_JOINTS)
    everyone = np.arange(rows)
    for k in range(1, steps):
        live = everyone[lengths > k] if lengths.min() <= k else everyone
        sub = chain if live.shape[0] == rows else chain.subset(live)
        q_live = q[live]
        qt = q_live + alpha * wrap(q_star[live, k] - q_live)
        goal = target[live, k]
        e_target = None
        moving = np.arange(live.shape[0])
        for it in range(max_iter):
            if moving.shape[0] < live.shape[0]:
                part = sub.subset(moving)
                hand, frames = part.hand_and_frames(q_live[moving])
            else:
                part = sub
                hand, frames = sub.hand_and_frames(q_live)
            if c_e > 0.0 and e_target is None:
                e_start, s_start = frames[:, _ELBOW, :3, 3], frames[:, _SHOULDER, :3, 3]
                e_target = e_start + alpha * (
                    s_start + arm[live, None] * elbow_rel[live, k] - e_start
                )
            error = np.empty((moving.shape[0], 6))
            error[:, :3] = goal[moving, :3, 3] - hand[:, :3, 3]
            error[:, 3:] = log_so3(goal[moving, :3, :3] @ np.swapaxes(hand[:, :3, :3], 1, 2))
            squared = error * error
            pe = np.sqrt(squared[:, :3].sum(axis=1))
            ae = np.sqrt(squared[:, 3:].sum(axis=1))
            if it > 0:
                keep = ~((pe <= tol_p) & (ae <= tol_r))
                if not keep.any():
                    break
                if not keep.all():
                    moving, frames, hand = moving[keep], frames[keep], hand[keep]
                    error, pe, ae = error[keep], pe[keep], ae[keep]
                    part = part.subset(np.nonzero(keep)[0])
            jac = part.jacobian(frames, hand)
            count = moving.shape[0]
            scale = np.maximum(pe / STEP_POSITION_M, ae / STEP_ANGLE_RAD)
            command = error / np.where(scale > 1.0, np.ceil(scale), 1.0)[:, None]
            here = q_live[moving]
            hess = np.zeros((count, NUM_JOINTS, NUM_JOINTS))
            hess[:, diag, diag] = w
            grad = w * (qt[moving] - here)
            if c_e > 0.0 and e_target is not None:
                je = part.point_jacobian(frames, _ELBOW)
                hess += c_e * np.swapaxes(je, 1, 2) @ je
                grad += c_e * np.einsum(
                    "bji,bj->bi", je, e_target[moving] - frames[:, _ELBOW, :3, 3]
                )
            hess[:, diag, diag] += 1e-12
            kkt = np.zeros((count, 16, 16))
            kkt[:, 10:, 10:] = -KKT_DAMPING * np.eye(6)
            kkt[:, :10, :10] = hess
            kkt[:, :10, 10:] = np.swapaxes(jac, 1, 2)
            kkt[:, 10:, :10] = jac
            rhs = np.concatenate([grad, command], axis=1)
            dq = np.linalg.solve(kkt, rhs[..., None])[:, :10, 0]
            q_live[moving] = here + dq
        q[live] = q_live
        out[:, k] = q
    return [out[b, : lengths[b]] for b in range(rows)]


def _prior(model: rhubm_qp.UpperBodyModel):
    rng = np.random.default_rng(7)
    span = model.upper - model.lower
    q = rng.uniform(model.lower + 0.2 * span, model.upper - 0.2 * span, size=(300, 10))
    trials = [TrainingTrial(p, model, q[k::2]) for k, p in enumerate("AB")]
    prior, _ = train_prior(trials, stride=1, n_centres=20, gammas=(2.0,), lams=(1e-3,))
    return prior


def _rows(model: rhubm_qp.UpperBodyModel) -> list[SurrogateTrial]:
    """Measured-like trials of two people, of different lengths: smooth random postures, the
    prior's prediction of their hand poses, a few flagged frames."""
    tall = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.92, mass=85.0))
    prior = _prior(model)
    rng = np.random.default_rng(11)
    rows = []
    for person, n in ((model, 90), (tall, 40), (model, 65), (tall, 120)):
        span = person.upper - person.lower
        knots = rng.uniform(person.lower + 0.25 * span, person.upper - 0.25 * span, (4, 10))
        s = np.linspace(0.0, 3.0, n)
        q = np.stack([np.interp(s, np.arange(4), knots[:, j]) for j in range(10)], axis=1)
        hand = person.hand_pose(q)
        pred = prior.predict(person, hand)
        valid = np.ones(n, bool)
        valid[n // 3 : n // 3 + 4] = False
        rows.append(SurrogateTrial(person, hand, q[0], pred.q, pred.elbow, q, valid))
    return rows


@pytest.mark.parametrize(
    ("gains", "options"),
    [
        (DEFAULT_GAINS, {}),
        (
            IKGains(alpha=0.02, weights=(200.0,) * 3 + DEFAULT_GAINS.weights[3:], elbow_cost=40.0),
            {},
        ),
        (IKGains(alpha=0.5, weights=DEFAULT_GAINS.weights, elbow_cost=0.0), {}),
        # few iterations, tight tolerances: rows stop within them at one point and run out
        # of iterations at the next (their kept frames must not be used after they moved)
        (DEFAULT_GAINS, {"max_iter": 2, "tol_mm": 0.05, "tol_deg": 0.05}),
    ],
)
def test_the_surrogate_gives_the_plain_computations_postures(model, gains, options):
    """The kept frames (a row that stopped within the tolerances starts its next point from
    them) and the Hessian built in place change no bit of any posture."""
    rows = _rows(model)
    fast = track_surrogate(rows, gains, **options)
    plain = _plain_surrogate(rows, gains, **options)
    for a, b in zip(fast, plain, strict=True):
        np.testing.assert_array_equal(a, b)
    assert max(np.abs(a[-1] - a[0]).max() for a in fast) > 0.1  # the postures move


def test_rows_of_different_gains_get_what_they_get_alone(model):
    """Per-row gains: two candidates' rows in one batch, each row bit for bit what it gets
    with its own gains alone; and the batched scores are the separate scores."""
    rows = _rows(model)
    a = DEFAULT_GAINS
    b = _unpack(np.array([-2.0, 5.0, 0.4]), DEFAULT_GAINS)  # another offset too
    together = track_surrogate(rows + rows, [a] * len(rows) + [b] * len(rows))
    alone = track_surrogate(rows, a) + track_surrogate(rows, b)
    for x, y in zip(together, alone, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(together[0], together[len(rows)])  # the gains matter
    scores = surrogate_scores([(rows, a), (rows[:2], b), (rows, b)])
    assert scores == [
        surrogate_score(rows, a),
        surrogate_score(rows[:2], b),
        surrogate_score(rows, b),
    ]
    with pytest.raises(ValueError, match="elbow cost"):
        track_surrogate(rows[:2], [a, IKGains(elbow_cost=1.0)])
    with pytest.raises(ValueError, match="2 gains for 3 trials"):
        track_surrogate(rows[:3], [a, a])


def test_gain_searches_in_lockstep_are_the_searches_alone(model):
    """fit_gains_together: every search's gains and record (but its seconds) are those
    fit_gains finds alone, for problems that lead their searches different ways (the prior's
    own prediction, the measured posture as the prior, a prior off by 0.4 rad)."""
    rows = _rows(model)
    perfect = [
        SurrogateTrial(
            r.model,
            r.hand,
            r.q0,
            r.q_measured,
            pp.training_targets(r.model, r.q_measured)[:, 10:],
            r.q_measured,
            r.valid,
        )
        for r in rows
    ]
    off = [
        SurrogateTrial(r.model, r.hand, r.q0, r.q_star + 0.4, r.elbow, r.q_measured, r.valid)
        for r in rows
    ]
    problems = [rows, perfect[:3], off[1:]]
    together = fit_gains_together(problems, DEFAULT_GAINS, max_evaluations=7)
    for problem, (gains, record) in zip(problems, together, strict=True):
        alone, alone_record = fit_gains(problem, DEFAULT_GAINS, max_evaluations=7)
        assert gains == alone
        assert {k: v for k, v in record.items() if k != "seconds"} == {
            k: v for k, v in alone_record.items() if k != "seconds"
        }
    assert len({g for g, _ in together}) == 3  # three different answers


def test_a_failing_search_stops_the_lockstep_with_its_error(model):
    """A problem the surrogate cannot score (a trial without measured angles) raises its
    error from fit_gains_together; no search thread is left waiting."""
    import threading

    rows = _rows(model)
    bad = [SurrogateTrial(r.model, r.hand, r.q0, r.q_star, r.elbow) for r in rows[:1]]
    before = threading.active_count()
    with pytest.raises(ValueError, match="no measured angles"):
        fit_gains_together([rows[:2], bad], DEFAULT_GAINS, max_evaluations=3)
    assert threading.active_count() == before


def test_trial_rows_are_kept_and_a_changed_trial_is_computed_again(model):
    """train_prior's rows of a trial are computed once per process: a second call returns
    the same (read-only) arrays; the same trial with its angles changed in place, another
    stride or another model is computed afresh, equal to a computation with nothing kept."""
    rng = np.random.default_rng(5)
    span = model.upper - model.lower
    q = rng.uniform(model.lower + 0.2 * span, model.upper - 0.2 * span, size=(80, 10))
    trial = TrainingTrial("A", model, q)
    features = pp.PriorFeatures()
    first = pp.trial_rows(trial, features, 3)
    assert first is not None
    again = pp.trial_rows(trial, features, 3)
    assert again is not None and again[0] is first[0] and again[1] is first[1]
    assert not first[0].flags.writeable
    with pytest.raises(ValueError):
        first[1][0, 0] = 1.0
    plain = pp._trial_rows(trial, features, 3)
    assert plain is not None
    np.testing.assert_array_equal(first[0], plain[0])
    np.testing.assert_array_equal(first[1], plain[1])
    q[0] += 0.3  # the same object, changed in place
    changed = pp.trial_rows(trial, features, 3)
    assert changed is not None and changed[0] is not first[0]
    np.testing.assert_array_equal(changed[1][0, :10], q[0])
    other = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.6, mass=60.0))
    moved = pp.trial_rows(TrainingTrial("A", other, q), features, 3)
    assert moved is not None and not np.array_equal(moved[1], changed[1])
    assert pp.trial_rows(trial, features, 5)[0].shape[0] == 16  # type: ignore[index]
    with pytest.raises(PriorError, match="q must be"):
        pp.trial_rows(TrainingTrial("A", model, q[:, :9]), features, 3)


def test_one_blas_thread_is_one_and_then_what_it_was():
    """A training job on a worker runs with one OpenBLAS thread (rhubm_qp._plumbing.blas);
    the number before comes back after the block, an error inside included."""
    from rhubm_qp._plumbing.blas import blas_threads, one_blas_thread

    before = blas_threads()
    if before is None:
        pytest.skip("numpy's BLAS here is not OpenBLAS")
    with pytest.raises(RuntimeError), one_blas_thread():
        assert blas_threads() == 1
        raise RuntimeError
    assert blas_threads() == before
