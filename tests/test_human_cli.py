"""``rhubm-qp fit``, ``crossval --learn prior``, ``--prior``, the shipped prior and the report's
training-data marks, on small subsets of the real data (2-3 participants, one task)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

from rhubm_qp._plumbing.version import __version__
from rhubm_qp.body.joint_speeds import HUMAN_SPEED_LIMITS_DEG_S
from rhubm_qp.cli import main
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.crossval import crossval
from rhubm_qp.evaluate.priors import with_prior
from rhubm_qp.evaluate.report import write_report
from rhubm_qp.evaluate.report.writers import MEASURE_COLUMNS, RMS_COLUMNS
from rhubm_qp.exceptions import PriorError, RhubmError
from rhubm_qp.prior import load_prior
from rhubm_qp.prior.shipped import SHIPPED_PRIOR, cached_prior

SHIPPED_PEOPLE = tuple(f"ADL00{k}" for k in range(1, 9))
FAST = ["--stride", "20", "--centres", "30", "--quiet"]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_the_shipped_prior_says_what_it_is():
    """Trained on the 8 shipped participants, both arms; its velocity limits are the package's
    defaults (the same data, the same rule); small; it has gains and a lookup table."""
    prior = cached_prior()
    assert prior.participants == SHIPPED_PEOPLE
    assert prior.metadata["training_sides"] == ["L", "R"]
    assert len(prior.metadata["training_trials"]) == 128
    assert prior.metadata["package_version"]
    assert prior.metadata["command"].startswith("rhubm-qp fit ")
    assert prior.ik["velocity_limits_deg_s"] == list(HUMAN_SPEED_LIMITS_DEG_S)
    assert prior.ik["fit"]["free"] == ["alpha", "torso", "start_offset"]
    assert 0.0 <= prior.ik["start_offset"] <= 1.0  # fitted, not the default read of old files
    assert prior.lookup is not None and set(prior.lookup.participants) == set(SHIPPED_PEOPLE)
    assert SHIPPED_PRIOR.stat().st_size < 200_000


def test_with_prior_keeps_labels_and_checks_the_file(tmp_path):
    specs = with_prior("ln,qp_human,lookup:k=3", SHIPPED_PRIOR)
    assert [s.label for s in specs] == ["ln", "qp_human", "lookup[k=3]"]
    assert dict(specs[1].options)["prior"] == str(SHIPPED_PRIOR)
    assert "prior" not in dict(specs[0].options)
    own = with_prior("qp_human:prior=other.npz", SHIPPED_PRIOR)[0]
    assert dict(own.options)["prior"] == "other.npz"  # a method's own file wins
    (tmp_path / "bad.npz").write_text("not a prior")
    with pytest.raises(PriorError, match=r"bad\.npz"):
        with_prior("qp_human", tmp_path / "bad.npz")


def test_fit_writes_one_file_of_its_training_participants(tmp_path):
    data = require_data(UE_ADL)
    out = tmp_path / "prior.npz"
    args = ["fit", str(data), "--out", str(out), "--participants", "ADL003,ADL004"]
    assert main([*args, "--tasks", "forward_reach", *FAST]) == 0
    prior = load_prior(out)
    assert prior.participants == ("ADL003", "ADL004")
    assert prior.metadata["package_version"] == __version__
    assert prior.metadata["training_sides"] == ["L", "R"]
    assert len(prior.metadata["training_trials"]) == 8  # 2 people x 2 trials x 2 arms
    assert prior.metadata["hyperparameters"]["stride"] == 20
    assert prior.ik["fit"]["evaluations"] >= 3  # alpha and the torso weight were searched
    peaks = np.array(prior.ik["velocity"]["peaks_deg_s"])
    limits = np.array(prior.ik["velocity_limits_deg_s"])
    np.testing.assert_array_equal(limits[3:], np.round(1.5 * peaks[3:] / 10) * 10)
    assert np.all(limits[:3] >= 60.0)
    assert prior.lookup.tasks == ("forward_reach",)
    assert main([*args, "--tasks", "forward_reach", *FAST]) == 2  # exists: --overwrite


@pytest.mark.slow
def test_crossval_fits_the_prior_without_the_held_out_person(tmp_path):
    data = require_data(UE_ADL)
    out = tmp_path / "cv"
    args = ["crossval", str(data), "--out", str(out), "--participants", "ADL003,ADL004,ADL006"]
    args += ["--tasks", "forward_reach", "--gains", "default", *FAST]
    assert main(args) == 0
    rows = _rows(out / "rms.csv")
    assert list(rows[0]) == [*RMS_COLUMNS, "fold"]
    assert {r["method"] for r in rows} == {"ln", "wln_cwm", "qp_human", "wln_human", "lookup"}
    assert {(r["participant"], r["fold"]) for r in rows} == {
        ("ADL003", "1"),
        ("ADL004", "2"),
        ("ADL006", "3"),
    }
    assert {r["side"] for r in rows} == {"R", "L"}
    measures = _rows(out / "measures.csv")
    assert list(measures[0]) == [*MEASURE_COLUMNS, "fold"]
    assert all(r["training_data"] == "0" for r in measures)
    human = [r for r in measures if r["method"] == "qp_human"]
    assert all(r["frames_over_speed"] == "0" and r["frames_outside_limits"] == "0" for r in human)
    assert all(float(r["elbow_rms_mm"]) > 0 and float(r["swivel_rms_deg"]) > 0 for r in human)
    folds = json.loads((out / "folds.json").read_text())
    for held_out, fold in folds.items():
        prior = load_prior(out / fold["file"])  # relative to the report folder
        assert held_out not in prior.participants and len(prior.participants) == 2
    text = (out / "crossval.md").read_text()
    assert "Does qp_human beat wln_cwm on forward_reach?" in text
    assert "### forward_reach: left arm" in text and "swivel [deg]" in text


def test_crossval_refuses_a_method_that_saw_the_held_out_person():
    """The shipped prior was trained on every shipped participant: scoring it in a
    leave-one-participant-out run is a leak, refused with the names before any trial is
    tracked."""
    data = require_data(UE_ADL)
    tracked = []
    with pytest.raises(RhubmError, match="leak: qp_human in fold 1 learned from ADL003"):
        crossval(
            data,
            lambda fold: "qp_human",
            participants=["ADL003", "ADL004"],
            tasks=["forward_reach"],
            sides="R",
            progress=lambda done, total, outcome: tracked.append(outcome),
        )
    assert tracked == []


def test_evaluate_marks_training_data_and_reports_the_measures(tmp_path):
    """The shipped prior on a shipped participant is training data: the summary says so."""
    data = require_data(UE_ADL)
    ev = evaluate(
        data,
        "wln_cwm,qp_human,lookup",
        participants=["ADL003"],
        tasks=["forward_reach"],
        sides="R",
    )
    assert ev.trained_on("qp_human") == ("ADL003",) and ev.trained_on("wln_cwm") == ()
    summary = write_report(
        ev, tmp_path, figures=False, mot=False, animations="none", trajectory_figures="none"
    ).read_text()
    assert "**Training data, not accuracy: `qp_human`.**" in summary
    overview = summary.split("## Mean RMS of the 7 arm joints [deg]", 1)[1].split("\n## ")[0]
    row = next(line for line in overview.splitlines() if line.startswith("| forward_reach |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert [c.endswith("*(training data)*") for c in cells[4:]] == [False, True, True]
    assert "Does qp_human beat wln_cwm?" in summary and "lookup does not track the hand" in summary
    assert "Largest per-frame joint change" in summary and "swivel" in summary
    frames = _rows(tmp_path / "frames.csv")
    assert {"joint_change_deg", "speed_ratio", "outside_limits"} <= set(frames[0])
    human = [r for r in frames if r["method"] == "qp_human" and r["speed_ratio"] != "nan"]
    assert max(float(r["speed_ratio"]) for r in human) <= 1.0 + 1e-6
    measures = {r["method"]: r for r in _rows(tmp_path / "measures.csv") if r["trial"] == "1"}
    assert (
        measures["qp_human"]["training_data"] == "1" and measures["wln_cwm"]["training_data"] == "0"
    )
    # the measures against the measured posture, recomputed from the predicted angles
    from rhubm_qp.body.swivel import arm_landmarks, elbow_error

    outcome = next(o for o in ev.outcomes if o.key.number == 1)
    m = outcome.method("qp_human")
    ok = ~outcome.measured_flags
    e_meas = arm_landmarks(outcome.model, outcome.q_measured[ok])[1]
    e_pred = arm_landmarks(outcome.model, m.q[ok])[1]
    rms = np.sqrt(np.mean(elbow_error(e_meas, e_pred) ** 2)) * 1e3
    assert float(measures["qp_human"]["elbow_rms_mm"]) == pytest.approx(rms, abs=1e-3)


#: What the code before the folds were fitted together (the surrogate's kept frames and the
#: kept trial rows; branch ``prior`` at 23179bc, with the start offset a third fitted gain)
#: chose and fitted in the three folds of
#: :func:`test_the_folds_fitted_on_workers_are_the_folds_fitted_here`, each fold fitted alone:
#: RBF width, penalty, alpha, torso weight, start offset, the first coefficient and the sum of
#: the coefficients' magnitudes (the prior's coefficients are those main had at 94268bf: the
#: offset is a gain, not a feature). Recorded on the development machine; another BLAS may
#: round the last digits differently.
MAIN_FOLDS = {
    "ADL003": (5.0, 1e-4, 0.10000000000000002, 59.999999999999986, 0.5, -0.01083634644197406,
               59.5476497693205),
    "ADL004": (5.0, 1e-4, 0.10000000000000002, 59.999999999999986, 0.5, 0.007368337693945923,
               60.1491883313995),
    "ADL006": (1.0, 1e-4, 0.10000000000000002, 59.999999999999986, 0.5, 0.022954048235094962,
               95.0079731628204),
}  # fmt: skip


def test_the_folds_fitted_on_workers_are_the_folds_fitted_here(tmp_path):
    """``crossval --jobs 2`` fits the folds' priors on the workers (PriorLearner.train_folds,
    the folds of a worker together: their gain searches in lockstep): the same prior files,
    byte for byte but the timings, and the same notes as fitting each fold alone in this
    process, the fitted gains included; and what ``main`` chose and fitted (:data:`MAIN_FOLDS`)."""
    from rhubm_qp._plumbing.parallel import Workers
    from rhubm_qp.evaluate.crossval import lopo_folds
    from rhubm_qp.evaluate.learned_priors import PriorLearner
    from rhubm_qp.evaluate.training_data import collect_training_trials
    from rhubm_qp.prior.fit import FitSettings

    people = ["ADL003", "ADL004", "ADL006"]
    trials, _ = collect_training_trials(
        require_data(UE_ADL), participants=people, tasks=["forward_reach"], cache=False
    )
    settings = FitSettings(stride=20, n_centres=30, max_evaluations=4)
    folds = lopo_folds(people)
    here = PriorLearner(trials, tmp_path / "here", "ln,qp_human", settings)
    specs_here = {fold.number: here(fold) for fold in folds}
    there = PriorLearner(trials, tmp_path / "there", "ln,qp_human", settings)
    with Workers(2) as workers:
        specs_there = there.train_folds(folds, workers)
    assert here.notes == there.notes and sorted(there.notes) == [1, 2, 3]
    for fold in folds:
        a, b = specs_here[fold.number], specs_there[fold.number]
        assert [s.label for s in a] == [s.label for s in b] == ["ln", "qp_human"]
        name = f"{fold.number}_{fold.held_out}/prior.npz"
        mine, theirs = load_prior(tmp_path / "here" / name), load_prior(tmp_path / "there" / name)
        assert mine.ik["alpha"] == theirs.ik["alpha"] and mine.ik["weights"] == theirs.ik["weights"]
        assert mine.metadata["hyperparameters"] == theirs.metadata["hyperparameters"]
        np.testing.assert_array_equal(mine.regressor.coef, theirs.regressor.coef)
        assert fold.held_out not in theirs.participants
        gamma, lam, alpha, torso, offset, first, total = MAIN_FOLDS[fold.held_out]
        hyper = theirs.metadata["hyperparameters"]
        assert (hyper["gamma"], hyper["lam"]) == (gamma, lam)
        assert theirs.ik["alpha"] == pytest.approx(alpha, rel=1e-12)
        assert theirs.ik["weights"][0] == pytest.approx(torso, rel=1e-12)
        assert theirs.ik["start_offset"] == pytest.approx(offset, rel=1e-12)
        assert theirs.regressor.coef[0, 0] == pytest.approx(first, rel=1e-9)
        assert np.abs(theirs.regressor.coef).sum() == pytest.approx(total, rel=1e-12)
