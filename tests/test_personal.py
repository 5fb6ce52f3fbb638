"""A person's own prior (:mod:`rhubm_qp.prior.personal`, ``--personalise``): the residual ridge
against the augmented least-squares system solved here, the choice made inside the person's
own trials, a style the shared prior lacks recovered on a task it never saw, and nothing of the
scored task reaching a ``+personal`` method (its marks, the cross-validation's leak check)."""

from __future__ import annotations

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.exceptions import PriorError, RhubmError
from rhubm_qp.prior import TrainingTrial, load_prior, train_prior, training_targets
from rhubm_qp.prior.personal import learned_trials, personal_record, personalise_prior

BASE = np.deg2rad([0, 0, 0, 40, 40, -30, 80, 120, 0, 5])
AMP = np.deg2rad([0, 0, 0, 40, 30, 20, 40, 30, 15, 5])
#: The person's own style: the humerus turned 12 deg further in, the plane 8 deg further on.
STYLE = np.deg2rad([0, 0, 0, 8, 0, 12, 0, 0, 0, 0])
TASKS = {"a": 0.0, "b": 1.3, "c": 2.1, "d": 3.5}


def _trial(person: str, model, task: str, number: int = 1, style=0.0) -> TrainingTrial:
    t = np.linspace(0.0, 1.0, 120)[:, None]
    q = BASE + AMP * np.sin(2 * np.pi * t + TASKS[task] + 0.2 * number) + style
    return TrainingTrial(person, model, q, task, side="R", number=number)


@pytest.fixture(scope="module")
def shared():
    trials = []
    for k in range(3):
        model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.6 + 0.1 * k, 60.0 + 5 * k))
        trials += [_trial(f"P{k}", model, task) for task in TASKS]
    prior, _ = train_prior(trials, n_centres=60, gammas=(2.0,), lams=(1e-4,))
    return prior


@pytest.fixture(scope="module")
def person():
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.72, 68.0))
    return [_trial("P9", model, task, n, STYLE) for task in TASKS for n in (1, 2)]


def _arm_rms_deg(prior, trials) -> float:
    errs = []
    for tr in trials:
        pred = prior.predict(tr.model, tr.model.hand_pose(tr.q))
        errs.append(np.sqrt(np.mean((pred.q - tr.q)[:, 3:] ** 2, axis=0)).mean())
    return float(np.rad2deg(np.mean(errs)))


def test_the_residual_ridge_is_the_augmented_least_squares_solution(shared, person):
    lam = 0.5
    mine = [t for t in person if t.task != "d"]
    got = personalise_prior(shared, mine, choices=[("ridge", lam)], stride=3)
    x = np.vstack([shared.features.compute(t.model, t.model.hand_pose(t.q)) for t in mine])
    y = np.vstack([training_targets(t.model, t.q) for t in mine])
    x, y = x[::3], y[::3]
    phi = shared.regressor.design(x)
    r = y - shared.regressor.predict(x)
    n, m = phi.shape
    big = np.vstack([phi, np.sqrt(lam * n) * np.eye(m)])  # min |phi b - r|^2 + lam n |b|^2
    beta = np.linalg.lstsq(big, np.vstack([r, np.zeros((m, r.shape[1]))]), rcond=None)[0]
    np.testing.assert_allclose(got.regressor.coef - shared.regressor.coef, beta, atol=1e-8)
    np.testing.assert_array_equal(got.regressor.centres, shared.regressor.centres)
    assert personal_record(got)["choice"] == "ridge" and personal_record(got)["value"] == lam
    # the bounded kind: no linear trend, the RBF and constant columns only
    bounded = personalise_prior(shared, mine, choices=[("bounded", lam)], stride=3)
    cols = np.r_[np.arange(shared.regressor.centres.shape[0]), m - 1]
    sub = np.vstack([phi[:, cols], np.sqrt(lam * n) * np.eye(cols.size)])
    target = np.vstack([r, np.zeros((cols.size, r.shape[1]))])
    expected = np.zeros_like(beta)
    expected[cols] = np.linalg.lstsq(sub, target, rcond=None)[0]
    np.testing.assert_allclose(bounded.regressor.coef - shared.regressor.coef, expected, atol=1e-8)


def test_a_style_the_shared_prior_lacks_is_learned_from_other_tasks(shared, person, tmp_path):
    """Adapted on tasks a-c of P9, the prior predicts P9's task d (never seen) far better than
    the shared one; the penalty was chosen by leave-one-task-out inside a-c; the file keeps
    who and what it learned from."""
    seen = [t for t in person if t.task != "d"]
    unseen = [t for t in person if t.task == "d"]
    personal = personalise_prior(shared, seen, command="test")
    before, after = _arm_rms_deg(shared, unseen), _arm_rms_deg(personal, unseen)
    assert before > 2.0 and after < 0.5 * before
    record = personal_record(personal)
    assert record["inner_groups"] == ["a", "b", "c"] and record["choice"] != "none"
    assert len(record["inner_scores_deg"]) == 8  # none, 2 offsets, 5 penalties
    best = min(record["inner_scores_deg"].values())
    assert record["inner_scores_deg"][f"{record['choice']}:{record['value']:g}"] == best
    path = tmp_path / "p9.npz"
    personal.save(path)
    loaded = load_prior(path)
    assert loaded.participants == ("P0", "P1", "P2", "P9")
    assert learned_trials(loaded) == (
        ("P0", "P1", "P2"),
        (("P9", "R", "a"), ("P9", "R", "b"), ("P9", "R", "c")),
    )
    assert learned_trials(shared) == (("P0", "P1", "P2"), ())
    hand = unseen[0].model.hand_pose(unseen[0].q)
    np.testing.assert_array_equal(
        loaded.predict(unseen[0].model, hand).q, personal.predict(unseen[0].model, hand).q
    )
    # the method reading it marks only those tasks of that arm as training data
    from rhubm_qp.evaluate.results import TrialKey
    from rhubm_qp.ik import get_method

    method = get_method("qp_human", prior=str(path))
    assert method.training_participants == ("P0", "P1", "P2")
    assert ("P9", "R", "d") not in method.personal_trials
    assert ("P9", "R", "a") in method.personal_trials
    key = TrialKey("P9", "d", 1, "R")
    assert key.participant not in method.training_participants


def test_personalising_needs_one_person_and_usable_frames(shared, person):
    with pytest.raises(PriorError, match="one participant"):
        personalise_prior(shared, [*person[:2], _trial("P1", person[0].model, "a")])
    with pytest.raises(PriorError, match="one participant"):
        personalise_prior(shared, [])
    nan = TrainingTrial("P9", person[0].model, np.full((5, 10), np.nan), "a")
    with pytest.raises(PriorError, match="no usable frame"):
        personalise_prior(shared, [nan])
    with pytest.raises(PriorError, match="unknown candidate"):
        personalise_prior(shared, person, choices=[("spline", 1.0)])
    one = personalise_prior(shared, person[:1])  # one trial: nothing to choose on
    assert (personal_record(one)["choice"], personal_record(one)["value"]) == ("ridge", 1.0)


def test_other_tasks_never_sees_the_scored_task_and_the_leak_check_holds(shared, person, tmp_path):
    from rhubm_qp.evaluate.crossval import _check_no_leak
    from rhubm_qp.evaluate.personal import OtherTasks, personal_specs
    from rhubm_qp.evaluate.results import MethodOutcome, TrialKey, TrialOutcome
    from rhubm_qp.evaluate.specs import parse_methods

    base = tmp_path / "shared.npz"
    shared.save(base)
    specs = tuple(parse_methods(f"ln,qp_human:prior={base},lookup"))
    assert [s.label for s in personal_specs(specs)][-1].endswith("+personal")
    personaliser = OtherTasks(person, tmp_path / "personal")
    key = TrialKey("P9", "c", 1, "R")
    got = personaliser(key, specs)
    assert [s.label for s in got[3:]] == [f"qp_human[prior={base}]+personal"]
    path = dict(got[3].options)["prior"]
    assert personaliser(TrialKey("P9", "c", 2, "R"), specs)[3] == got[3]  # made once per task
    record = personal_record(load_prior(path))
    assert record["tasks"] == ["a", "b", "d"] and all(" c " not in t for t in record["trials"])
    assert "P9 R for c" in personaliser.notes[0]
    # a result whose personal prior saw the scored task is a leak
    zeros = np.zeros(1)
    outcome = MethodOutcome(
        "x+personal", np.zeros(10), np.zeros((1, 10)), np.ones(1, bool), np.zeros(1, bool),
        zeros, zeros, np.zeros(1, int), np.zeros((1, 3, 10)), 0.0,
        training_participants=("P0",), personal_trials=(("P9", "R", "a"),),
    )  # fmt: skip
    assert not outcome.learned_from(key) and outcome.learned_from(TrialKey("P9", "a", 1, "R"))
    assert not outcome.learned_from(TrialKey("P9", "a", 1, "L"))  # the other arm: not seen
    _check_no_leak([TrialOutcome(key, methods=(outcome,))])
    with pytest.raises(RhubmError, match=r"leak: x\+personal .* adapted on P9 R a"):
        _check_no_leak([TrialOutcome(TrialKey("P9", "a", 2, "R"), methods=(outcome,))])


@pytest.mark.slow
def test_evaluate_and_fit_personalise_on_a_held_out_person(tmp_path):
    """ADL003's right arm, forward reach, with the demo's prior (trained without ADL003):
    ``evaluate --personalise other-tasks`` adds ``qp_human+personal`` rows, held out (its prior
    saw ADL003's other tasks only), and the summary answers whether it helps; ``fit
    --personalise`` writes ADL003's prior from their trials."""
    import csv

    from rhubm_testing import UE_ADL, require_data

    from rhubm_qp.cli import main
    from rhubm_qp.prior.shipped import DEMO_PRIOR

    data = require_data(UE_ADL)
    out = tmp_path / "report"
    args = ["evaluate", str(data), "--out", str(out), "--methods", "qp_cwm,qp_human"]
    args += ["--prior", str(DEMO_PRIOR), "--personalise", "other-tasks", "--participants"]
    args += ["ADL003", "--sides", "R", "--tasks", "forward_reach", "--figures", "none"]
    assert main([*args, "--quiet"]) == 0
    with (out / "measures.csv").open() as handle:
        rows = {(r["method"], r["trial"]): r for r in csv.DictReader(handle)}
    assert {m for m, _ in rows} == {"qp_cwm", "qp_human", "qp_human+personal"}
    for n in ("1", "2"):
        personal, shared = rows[("qp_human+personal", n)], rows[("qp_human", n)]
        assert personal["training_data"] == "0" and personal["frames_over_speed"] == "0"
        assert float(personal["arm_rms_deg"]) != float(shared["arm_rms_deg"])
        assert float(personal["wrist_rms_mm"]) < 5.0  # the hand is tracked all the same
    with (out / "rms.csv").open() as handle:
        methods = {r["method"] for r in csv.DictReader(handle)}
    assert "qp_human+personal" in methods
    summary = (out / "summary.md").read_text()
    assert "Does personalising help `qp_human` on forward_reach (right arm)?" in summary
    assert "ADL003 R for forward_reach:" in summary and "comb_hair, drink, reach_across" in summary
    prior = tmp_path / "adl003.npz"
    fit = ["fit", str(data), "--out", str(prior), "--personalise", "ADL003", "--base"]
    assert main([*fit, str(DEMO_PRIOR), "--sides", "R", "--quiet"]) == 0
    record = personal_record(load_prior(prior))
    assert record["participant"] == "ADL003" and len(record["trials"]) == 8
    assert record["tasks"] == ["comb_hair", "drink", "forward_reach", "reach_across"]
    assert main([*fit, str(DEMO_PRIOR), "--participants", "ADL004", "--overwrite"]) == 2
