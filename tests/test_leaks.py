"""Leak tests: no learned step sees the person (or the flagged frames) it is judged on.

The data set (:mod:`signatures`) gives every person a joint only they hold away from a common
value, and one trial flagged frames with a signature of their own. Anything trained without a
person predicts the common value on that person's signature joint *exactly* (a constant target
column; every lookup neighbour holds it), so its error there is the whole signature; a step
that saw the person (or the flagged frames) predicts part of it and these tests fail. The
steps: ``train_prior`` (the valid mask), the inner cross-validation of the RBF ridge, the
out-of-fold priors that ``fit`` tunes the IK gains on, and ``crossval`` with a prior fitted in
each fold (the prior, the lookup table).
"""

from __future__ import annotations

import numpy as np
import pytest
import signatures as sig

from rhubm_qp.prior import TrainingTrial, train_prior
from rhubm_qp.prior.posture_prior import ARM_COLUMNS

GRID = {"gammas": (1.0, 5.0), "lams": (1e-4, 1e-2)}
SMALL = {"stride": 2, "n_centres": 40, "seed": 0}


def _held(prior, trial):
    """The prior's postures [deg] (N, 10) for a trial's hand poses."""
    return np.rad2deg(prior.predict(trial.model, trial.model.hand_pose(trial.q)).q)


def test_a_prior_trained_without_a_person_predicts_none_of_their_signature():
    """The premise of every test here: trained on S2 and S3, the prior's S1 elbow is the
    common 60 deg to rounding (an error of the whole 25 deg signature)."""
    prior, _ = train_prior(sig.training_trials(["S2", "S3"]), **SMALL, **GRID)
    for trial in sig.training_trials(["S1"]):
        q = _held(prior, trial)
        np.testing.assert_allclose(q[:, 6], sig.C_DEG[6], atol=1e-7)
        np.testing.assert_allclose(np.rad2deg(trial.q[:, 6]), sig.C_DEG[6] + 25.0, atol=1e-9)
    # and one trained with S1 predicts part of it (so the test above could fail)
    seen, _ = train_prior(sig.training_trials(), **SMALL, **GRID)
    assert np.mean(_held(seen, sig.training_trials(["S1"])[0])[:, 6] - sig.C_DEG[6]) > 5.0


def test_train_prior_never_learns_the_flagged_frames():
    """S2's trial 1 holds the pronation 30 deg off on its flagged frames 20-39 only: a prior of
    everyone predicts the common 40 deg everywhere, and counts only the reliable frames."""
    trials = sig.training_trials()
    prior, _ = train_prior(trials, **SMALL, **GRID)
    for trial in trials:
        np.testing.assert_allclose(_held(prior, trial)[:, 7], sig.C_DEG[7], atol=1e-7)
    # every 2nd reliable frame: 40 of each trial, 30 of the one with 20 flagged frames
    frames = sum(len(np.nonzero(t.valid)[0][::2]) for t in trials)
    assert frames == 5 * 40 + 30
    assert prior.metadata["frames"] == frames


def test_inner_cv_scores_are_the_errors_of_models_that_never_saw_the_held_out_person():
    """Each inner-CV score is, by definition, the held-out RMS (7 arm joints, mean over the
    people) of the prior trained at that width and penalty without the held-out person: the
    RBF centres too placed on the other people's frames only."""
    trials = sig.training_trials()
    _, cv = train_prior(trials, **SMALL, **GRID)
    assert cv.groups == tuple(sig.PEOPLE)
    for i, gamma in enumerate(GRID["gammas"]):
        for j, lam in enumerate(GRID["lams"]):
            per_person = []
            for person in sig.PEOPLE:
                others = [t for t in trials if t.participant != person]
                alone, _ = train_prior(others, **SMALL, gammas=(gamma,), lams=(lam,))
                err = []
                for t in (t for t in trials if t.participant == person):
                    rows = np.nonzero(t.valid)[0][:: SMALL["stride"]]
                    pred = alone.predict(t.model, t.model.hand_pose(t.q[rows])).q
                    err.append(pred[:, ARM_COLUMNS] - t.q[rows][:, ARM_COLUMNS])
                e = np.vstack(err)
                per_person.append(np.sqrt(np.mean(e**2, axis=0)).mean())
            np.testing.assert_allclose(cv.scores[i, j], np.mean(per_person), rtol=1e-9)


def test_inner_cv_scores_of_two_people_are_their_difference_in_degrees():
    """Two people who each hold the seven arm joints still (each their own angles) while the
    torso moves: training on one predicts its own arm angles exactly, so every score of the
    grid is the mean absolute difference of the two, 100/7 deg, and the file says so in
    degrees."""
    diff = np.array([10.0, 20.0, 5.0, 15.0, 30.0, 12.0, 8.0])  # sum 100
    arm_a = np.array([30.0, 40.0, -20.0, 60.0, 40.0, 10.0, 5.0])
    trials = []
    for person, arm in (("A", arm_a), ("B", arm_a + diff)):
        model = sig.model_of("S1" if person == "A" else "S3")
        for number in (1, 2):
            q = sig.posture_deg("S2", number, flagged=False)
            q[:, 3:] = arm
            trials.append(TrainingTrial(person, model, np.deg2rad(q), sig.TASK))
    prior, cv = train_prior(trials, **SMALL, **GRID)
    np.testing.assert_allclose(np.rad2deg(cv.scores), 100.0 / 7.0, rtol=1e-9)
    np.testing.assert_allclose(prior.metadata["cv"]["scores_deg"], round(100.0 / 7.0, 4))
    assert prior.metadata["cv"]["groups"] == ["A", "B"]


def test_the_out_of_fold_priors_the_gains_are_fitted_on_never_saw_their_person(monkeypatch):
    """fit's gain search scores each training trial with a prior trained without its person:
    that prior predicts the common value on the person's signature joint, exactly; and no
    flagged frame reaches those priors or the fit's lookup table."""
    from rhubm_qp.prior import fit
    from rhubm_qp.prior.gains import DEFAULT_GAINS

    seen = []

    def record(rows, start, max_evaluations, progress):
        seen.extend(rows)
        return DEFAULT_GAINS, {"free": list(fit.FREE_GAINS)}

    monkeypatch.setattr(fit, "fit_gains", record)
    trials = sig.training_trials()
    settings = fit.FitSettings(n_centres=40, gammas=GRID["gammas"], lams=GRID["lams"])
    fitted = fit.fit_human_prior(trials, settings)
    assert len(seen) == len(trials)
    person_of = {id(t.model): t.participant for t in trials}
    for row in seen:
        joint, offset = sig.SIGNATURE[person_of[id(row.model)]]
        np.testing.assert_allclose(np.rad2deg(row.q_star[:, joint]), sig.C_DEG[joint], atol=1e-7)
        measured = np.rad2deg(row.q_measured[:, joint])
        np.testing.assert_allclose(measured, sig.C_DEG[joint] + offset, atol=1e-9)
        np.testing.assert_allclose(np.rad2deg(row.q_star[:, 7]), sig.C_DEG[7], atol=1e-7)
    # the lookup table of the same fit holds no flagged frame either (every 16th reliable one)
    assert fitted.lookup is not None
    for t in trials:
        looked_up = np.rad2deg(fitted.lookup.predict(t.model, t.model.hand_pose(t.q)))
        np.testing.assert_allclose(looked_up[:, 7], sig.C_DEG[7], atol=1e-9)


@pytest.fixture(scope="module")
def crossvalidated(tmp_path_factory):
    """crossval of the signature set with a prior fitted in each fold (PriorLearner, as
    ``rhubm-qp crossval --learn prior``): the lookup table and the prior's own posture."""
    from rhubm_qp.evaluate.crossval import crossval
    from rhubm_qp.evaluate.learned_priors import PriorLearner
    from rhubm_qp.evaluate.training_data import collect_training_trials
    from rhubm_qp.prior.fit import FitSettings

    root = tmp_path_factory.mktemp("signatures")
    folder = sig.write_folder(root / "data")
    trials, errors = collect_training_trials(folder, cache=False)
    assert not errors and len(trials) == 6
    settings = FitSettings(n_centres=40, gammas=GRID["gammas"], lams=GRID["lams"], gains="default")
    learner = PriorLearner(
        trials, root / "folds", methods="lookup,signatures:prior_posture", settings=settings
    )
    return crossval(folder, learner, cache=False)


def test_crossval_predicts_no_held_out_signature(crossvalidated):
    """Every held-out person's signature joint has the RMS of the whole signature under both
    learned methods (the lookup and the fold's prior), and the pronation, which everyone holds
    at the common value in the .mot files, none."""
    rows = crossvalidated.rms_rows()
    assert {(r["participant"], r["fold"]) for r in rows} == {("S1", 1), ("S2", 2), ("S3", 3)}
    methods = {r["method"] for r in rows}
    assert methods == {"lookup", "signatures:prior_posture"}
    names = {j: name for j, name in enumerate(crossvalidated.evaluation.joint_names)}
    for r in rows:
        joint, offset = sig.SIGNATURE[r["participant"]]
        if r["joint"] == names[joint]:
            assert r["rms_deg"] == pytest.approx(abs(offset), abs=1e-6), r
        elif r["joint"] == names[7]:
            assert r["rms_deg"] == pytest.approx(0.0, abs=1e-6), r
    assert len(rows) == 3 * 2 * 2 * 10
