"""The learned posture prior (rhubm_qp.prior): features, regressor, training, file format."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from rhubm_testing import UE_ADL, random_q, require_data

import rhubm_qp
from rhubm_qp.exceptions import PriorError
from rhubm_qp.prior import (
    TARGETS,
    PriorFeatures,
    TrainingTrial,
    fit_rbf_ridge,
    load_prior,
    train_prior,
    training_targets,
)
from rhubm_qp.prior.rbf_ridge import choose_centres, ridge_statistics


# ---------------------------------------------------------------------------- features
def test_position_features_are_the_wrist_relative_to_the_upright_shoulder(model, rng):
    q = random_q(model, rng, 20)
    x = PriorFeatures().compute(model, model.hand_pose(q))
    wrist = model.landmarks(q)["wrist"]  # the model's own wrist centre, not the feature code's
    shoulder0 = model.landmarks(np.zeros(10))["shoulder"]
    arm = model.subject.upper_arm + model.subject.forearm
    np.testing.assert_allclose(x[:, :3], (wrist - shoulder0) / arm, atol=1e-12)
    np.testing.assert_allclose(x[:, 3:12], 0.3 * model.hand_pose(q)[:, :3, :3].reshape(-1, 9))


def test_features_do_not_change_when_the_person_is_scaled(rng):
    small = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.55, mass=50.0))
    big = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.55 * 1.2, mass=80.0))
    q = random_q(small, rng, 10)
    q[:, :3] = 0.0  # upright torso: the shoulder is the features' origin
    f = PriorFeatures()
    np.testing.assert_allclose(
        f.compute(small, small.hand_pose(q)), f.compute(big, big.hand_pose(q)), atol=1e-12
    )


def test_phase_and_task_columns(model, rng):
    hand = model.hand_pose(random_q(model, rng, 5))
    f = PriorFeatures(w_phase=0.5, w_task=2.0, tasks=("drink", "comb_hair"))
    x = f.compute(model, hand, task="comb_hair")
    assert x.shape == (5, 12 + 1 + 2) == (5, f.size)
    np.testing.assert_allclose(x[:, 12], 0.5 * np.linspace(0, 1, 5))
    np.testing.assert_array_equal(x[:, 13:], [[0.0, 2.0]] * 5)
    with pytest.raises(PriorError, match="reach_across"):
        f.compute(model, hand, task="reach_across")
    with pytest.raises(PriorError, match="phase"):
        f.compute(model, hand, phase=[0.1, 0.2], task="drink")


def test_bad_feature_input_is_a_prior_error(model):
    with pytest.raises(PriorError, match="4, 4"):
        PriorFeatures().compute(model, np.zeros((3, 3)))
    with pytest.raises(PriorError, match="w_rot"):
        PriorFeatures(w_rot=-1.0)
    with pytest.raises(PriorError, match="tasks"):
        PriorFeatures(w_task=1.0)


# --------------------------------------------------------------------------- regressor
def _toy(rng, n=600):
    x = rng.uniform(-1.0, 1.0, size=(n, 3))
    y = np.column_stack([np.sin(2.0 * x[:, 0]) + x[:, 1] ** 2, x[:, 2] * x[:, 0]])
    return x, y


def test_ridge_solution_equals_the_normal_equations(rng):
    x, y = _toy(rng, 300)
    centres = choose_centres(x, 40, seed=1)
    model = ridge_statistics(x, y, centres, 2.0).solve(1e-3)
    phi = model.design(x)
    beta = np.linalg.solve(
        phi.T @ phi + 1e-3 * len(x) * np.eye(phi.shape[1]), phi.T @ (y - y.mean(0))
    )
    np.testing.assert_allclose(model.coef, beta, atol=1e-8)


def test_rbf_ridge_learns_a_smooth_function_and_cv_picks_a_sensible_width(rng):
    x, y = _toy(rng)
    groups = np.repeat(["a", "b", "c"], len(x) // 3)
    model, cv = fit_rbf_ridge(
        x, y, groups, gammas=(0.5, 2.0, 500.0), lams=(1e-6, 1e-4), n_centres=60
    )
    xt, yt = _toy(np.random.default_rng(7), 400)
    rms = np.sqrt(np.mean((model.predict(xt) - yt) ** 2))
    assert rms < 0.05 * np.std(yt)
    assert cv.gamma != 500.0  # a width of 0.03 cannot generalise to unseen groups
    assert cv.scores.shape == (3, 2) and np.argmin(cv.scores) == np.ravel_multi_index(
        (cv.gammas.index(cv.gamma), cv.lams.index(cv.lam)), cv.scores.shape
    )


def test_shared_designs_are_the_fresh_ones(rng):
    """An inner-CV fold's centres and ridge statistics are kept per process and found again
    by the rows' bytes (the out-of-fold prior of a fit, another fold's inner fold): a fit with
    the designs kept gives bit for bit what a fit computing them afresh gives, and rows that
    differ in one value are another design."""
    from rhubm_qp.prior import rbf_ridge

    x, y = _toy(rng, 240)
    groups = np.repeat(["a", "b", "c"], 80)
    grid = {"gammas": (0.5, 2.0), "lams": (1e-6, 1e-4), "n_centres": 30}
    rbf_ridge._DESIGNS.clear()
    rbf_ridge._CENTRES.clear()
    fresh, fresh_cv = fit_rbf_ridge(x, y, groups, **grid)
    assert len(rbf_ridge._DESIGNS) == 3 * 2 + 1  # 3 inner folds x 2 widths, the final fit
    kept = dict(rbf_ridge._DESIGNS)
    again, again_cv = fit_rbf_ridge(x, y, groups, **grid)
    assert rbf_ridge._DESIGNS.keys() == kept.keys()  # every design found again
    np.testing.assert_array_equal(again.coef, fresh.coef)
    np.testing.assert_array_equal(again_cv.scores, fresh_cv.scores)
    # the out-of-fold case: the rows without group "a", alone, at the chosen pair
    held = groups == "a"
    alone, _ = fit_rbf_ridge(
        x[~held],
        y[~held],
        groups[~held],
        gammas=(fresh_cv.gamma,),
        lams=(fresh_cv.lam,),
        n_centres=30,
    )
    assert rbf_ridge._DESIGNS.keys() == kept.keys()
    centres = choose_centres(x[~held], 30, seed=0)
    direct = ridge_statistics(x[~held], y[~held], centres, fresh_cv.gamma).solve(fresh_cv.lam)
    np.testing.assert_array_equal(alone.coef, direct.coef)
    assert not alone.centres.flags.writeable  # shared: nobody may change them
    changed = x.copy()
    changed[5, 0] += 1e-9
    fit_rbf_ridge(changed, y, groups, **grid)
    # new: the inner folds holding out "b" or "c" (2 x 2 widths) and the final fit; the folds
    # holding out "a" (row 5's group) are found again
    assert len(rbf_ridge._DESIGNS) == len(kept) + 2 * 2 + 1


def test_predict_one_equals_the_batch(rng):
    x, y = _toy(rng, 200)
    model, _ = fit_rbf_ridge(x, y, np.zeros(200), gammas=(2.0,), lams=(1e-4,), n_centres=30)
    batch = model.predict(x[:5])
    for k in range(5):
        np.testing.assert_allclose(model.predict_one(x[k]), batch[k], atol=1e-12)


def test_training_data_errors():
    with pytest.raises(PriorError, match="first dimension"):
        fit_rbf_ridge(np.zeros((4, 2)), np.zeros((3, 1)), np.zeros(4))
    with pytest.raises(PriorError, match="non-finite"):
        fit_rbf_ridge(np.full((4, 2), np.nan), np.zeros((4, 1)), np.zeros(4))
    with pytest.raises(PriorError, match="no usable"):
        train_prior([])


# ---------------------------------------------------------------- synthetic people
def _people(rng, n_people=3, frames=120):
    """People of different size whose 'style' is a fixed smooth map from hand to posture:
    q(t) along a smooth path, the same for everyone (the prior must recover it)."""
    t = np.linspace(0.0, 1.0, frames)[:, None]
    base = np.deg2rad([0, 0, 0, 40, 40, -30, 80, 120, 0, 5])
    amp = np.deg2rad([0, 0, 0, 40, 30, 20, 40, 30, 15, 5])
    out = []
    for k in range(n_people):
        subj = rhubm_qp.Subject(height=1.6 + 0.1 * k, mass=60.0 + 5 * k, name=f"P{k}")
        model = rhubm_qp.UpperBodyModel(subj)
        for phase in (0.0, 1.3, 2.1):
            q = base + amp * np.sin(2 * np.pi * t + phase)
            out.append(TrainingTrial(f"P{k}", model, q, "task"))
    return out


def test_prior_recovers_a_shared_posture_map_on_a_person_it_never_saw(rng):
    people = _people(rng, 4)
    train = [p for p in people if p.participant != "P3"]
    prior, cv = train_prior(train, stride=2, n_centres=80, gammas=(1.0, 5.0), lams=(1e-5, 1e-3))
    test = [p for p in people if p.participant == "P3"]
    for tr in test:
        pred = prior.predict(tr.model, tr.model.hand_pose(tr.q))
        err_deg = np.rad2deg(np.sqrt(np.mean((pred.q - tr.q) ** 2, axis=0)))[3:]
        const_deg = np.rad2deg(np.std(tr.q, axis=0))[3:]  # predicting the mean posture
        assert err_deg.mean() < 0.25 * const_deg.mean()
        np.testing.assert_allclose(pred.elbow, training_targets(tr.model, tr.q)[:, 10:], atol=0.05)
    assert prior.participants == ("P0", "P1", "P2")
    assert prior.metadata["hyperparameters"]["gamma"] == cv.gamma
    assert cv.groups == ("P0", "P1", "P2")


# ----------------------------------------------------------------------- file format
@pytest.fixture(scope="module")
def small_prior():
    people = _people(np.random.default_rng(3), 2, frames=60)
    prior, _ = train_prior(people, n_centres=30, gammas=(2.0,), lams=(1e-4,), command="test")
    return prior.with_ik(alpha=0.3, weights=[1.0] * 10)


def test_save_load_round_trip(tmp_path, small_prior, model, rng):
    path = tmp_path / "prior.npz"
    small_prior.save(path)
    loaded = load_prior(path)
    hand = model.hand_pose(random_q(model, rng, 7))
    a, b = small_prior.predict(model, hand), loaded.predict(model, hand)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.elbow, b.elbow)
    assert loaded.participants == ("P0", "P1")
    assert loaded.features == small_prior.features
    assert loaded.ik == {"alpha": 0.3, "weights": [1.0] * 10}
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"][()]))
    assert meta["format"] == "rhubm-qp-posture-prior" and meta["format_version"] == 1
    assert meta["package_version"] == rhubm_qp.__version__
    assert meta["targets"] == list(TARGETS)
    assert meta["metadata"]["command"] == "test"


def test_bound_prior_per_frame_equals_the_batch(small_prior, model, rng):
    hand = model.hand_pose(random_q(model, rng, 4))
    batch = small_prior.predict(model, hand)
    bound = small_prior.for_model(model)
    for k in range(4):
        q1, e1 = bound.predict_one(hand[k])
        np.testing.assert_allclose(q1, batch.q[k], atol=1e-12)
        np.testing.assert_allclose(e1, batch.elbow[k], atol=1e-12)


def test_bad_prior_files(tmp_path, small_prior):
    with pytest.raises(PriorError, match="no such"):
        load_prior(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(PriorError, match="missing"):
        load_prior(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(PriorError, match="readable"):
        load_prior(tmp_path / "text.npz")
    small_prior.save(tmp_path / "p.npz")
    with np.load(tmp_path / "p.npz") as data:
        members = {k: data[k] for k in data.files}
    meta = json.loads(str(members["meta"][()]))
    meta["format_version"] = 99
    members["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "newer.npz", **members)
    with pytest.raises(PriorError, match="newer"):
        load_prior(tmp_path / "newer.npz")
    members["coef"] = members["coef"][:-1]
    meta["format_version"] = 1
    members["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "broken.npz", **members)
    with pytest.raises(PriorError, match="does not match"):
        load_prior(tmp_path / "broken.npz")
    members["meta"] = np.array([{"format": "x"}], dtype=object)  # a pickled object: refused
    np.savez(tmp_path / "pickled.npz", **members)
    with pytest.raises(PriorError, match="readable"):
        load_prior(tmp_path / "pickled.npz")


def test_features_mismatch_is_refused(small_prior):
    with pytest.raises(PriorError, match="features"):
        replace(small_prior, features=PriorFeatures(w_phase=1.0))


# --------------------------------------------------------------------------- real data
@pytest.mark.slow
def test_prior_on_real_people_beats_the_mean_posture():
    from rhubm_qp.datasets import UEADL

    ds = UEADL(require_data(UE_ADL))
    trials = [ds.load(p, "drink", 1) for p in ("ADL001", "ADL002", "ADL004", "ADL005")]
    train = [TrainingTrial(t.participant, t.model, t.q, t.task, ~t.flags) for t in trials[:3]]
    prior, _ = train_prior(train, stride=4, n_centres=100, gammas=(2.0,), lams=(1e-3,))
    test = trials[3]
    pred = prior.predict(test.model, test.hand)
    arm_rms = np.rad2deg(np.sqrt(np.mean((pred.q - test.q) ** 2, axis=0)))[3:].mean()
    mean_posture = np.vstack([t.q for t in trials[:3]]).mean(axis=0)
    const_rms = np.rad2deg(np.sqrt(np.mean((mean_posture - test.q) ** 2, axis=0)))[3:].mean()
    # measured on these four: 11.4 deg vs 20.8 deg for the mean posture
    assert arm_rms < 14.0 and arm_rms < 0.65 * const_rms
