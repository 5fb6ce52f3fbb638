"""The analyses on real trials, end to end: ``analyse dominance``, ``evaluate --schedules``,
``crossval``, ``analyse nullspace`` and ``analyse extrema`` on small subsets of the shipped
data (a few participants, one task)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import require_data

from rhubm_qp.cli import main
from rhubm_qp.criteria import CRITERIA
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.crossval import crossval, lopo_folds
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.ik.phases import RULES, load_schedule

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "ue_adl"


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def dominance_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("dominance")
    args = ["analyse", "dominance", str(require_data(DATA)), "--out", str(out), "--quiet"]
    assert main([*args, "--participants", "ADL003,ADL004,ADL006", "--tasks", "drink"]) == 0
    return out


def test_dominance_writes_the_table_the_schedule_and_the_figures(dominance_out):
    rows = _rows(dominance_out / "dominance.csv")
    assert list(rows[0]) == ["task", "phase", "criterion", "score", "dominant"]
    phases = RULES["drink"].phase_names
    assert [(r["phase"], r["criterion"]) for r in rows] == [
        (p, c) for p in phases for c in CRITERIA
    ]
    schedule = load_schedule(dominance_out / "schedules" / "drink.toml")
    assert schedule.segmentation == "drink" and schedule.payload == "cup"
    assert schedule.analysis["participants"] == ["ADL003", "ADL004", "ADL006"]
    for phase in phases:
        mine = [r for r in rows if r["phase"] == phase]
        assert all(0.0 <= float(r["score"]) <= 1.0 for r in mine)
        winners = [r["criterion"] for r in mine if r["dominant"] == "true"]
        assert len(winners) <= 1
        criterion = next(p.criterion for p in schedule.phases if p.name == phase)
        assert winners == ([criterion] if criterion else [])  # the table and the schedule agree
        if winners:  # the dominant criterion has the phase's best score
            best = max(float(r["score"]) for r in mine)
            assert float(next(r["score"] for r in mine if r["dominant"] == "true")) == best
    trials = _rows(dominance_out / "phases.csv")
    assert len(trials) == 6 * len(phases) and {r["fallback"] for r in trials} == {"false"}
    for name in ("phases_drink", "phases_drink_all", "criteria_drink", "spm_drink"):
        assert (dominance_out / "figures" / f"{name}.png").stat().st_size > 10_000
    assert "## drink" in (dominance_out / "dominance.md").read_text()


def test_evaluate_uses_the_learned_schedule_with_each_trials_phases(dominance_out):
    folder = dominance_out / "schedules"
    ev = evaluate(
        require_data(DATA),
        f"wln_cwm,wln_cwm:schedules={folder}",
        participants=["ADL003"],
        tasks=["drink"],
    )
    for outcome in ev.outcomes:
        shipped, learned = outcome.methods
        assert shipped.segmentation is None and shipped.schedule == "shipped:drink"
        assert learned.schedule == str(folder / "drink.toml")
        seg = learned.segmentation
        assert seg is not None and not seg.fallback and seg.n_frames == outcome.time.size
        assert np.all(np.isfinite(learned.rms_deg)) and not np.allclose(
            learned.rms_deg, shipped.rms_deg
        )
        for method in (shipped, learned):  # both track the hand: few flagged frames
            assert method.flags.mean() < 0.05 and not outcome.measured_flags.any()
    with pytest.raises(RhubmError, match="not a folder"):
        evaluate(require_data(DATA), "wln_cwm", participants=["ADL003"], schedules=folder / "x")


def test_evaluate_cli_takes_a_schedules_folder(dominance_out, tmp_path):
    out = tmp_path / "ev"
    args = ["evaluate", str(require_data(DATA)), "--out", str(out), "--methods", "wln_cwm"]
    args += [
        "--participants",
        "ADL004",
        "--tasks",
        "drink",
        "--sides",
        "R",
        "--no-figures",
        "--quiet",
    ]
    assert main([*args, "--schedules", str(dominance_out / "schedules")]) == 0
    assert len(_rows(out / "rms.csv")) == 2 * 10
    summary = (out / "summary.md").read_text()
    assert "schedules/drink.toml (phases from the motion on 2 trials, 0 fell back)" in summary


def test_lopo_folds_and_a_training_callback():
    folds = lopo_folds(["A", "B", "C"])
    assert [(f.number, f.held_out, f.training) for f in folds] == [
        (1, "A", ("B", "C")),
        (2, "B", ("A", "C")),
        (3, "C", ("A", "B")),
    ]
    with pytest.raises(RhubmError, match="at least 2"):
        lopo_folds(["A"])
    seen = []

    def train(fold):
        seen.append(fold)
        return "ln"

    result = crossval(
        require_data(DATA),
        train,
        participants=["ADL003", "ADL004"],
        tasks=["forward_reach"],
    )
    assert [f.held_out for f in seen] == ["ADL003", "ADL004"]
    assert all(f.held_out not in f.training for f in seen)
    rows = result.rms_rows()
    assert {(r["participant"], r["fold"]) for r in rows} == {("ADL003", 1), ("ADL004", 2)}
    # both arms, like evaluate: 2 participants x 2 trials x 2 sides x 10 joints, a person's two
    # arms in the same fold
    assert len(rows) == 2 * 2 * 2 * 10
    assert {(r["participant"], r["side"], r["fold"]) for r in rows} >= {("ADL003", "L", 1)}
    for outcome in result.evaluation.outcomes:  # every held-out trial tracked, few flags
        assert outcome.ok and not outcome.measured_flags.any()
        assert all(m.flags.mean() < 0.05 for m in outcome.methods)

    def inconsistent(fold):
        return "ln" if fold.number == 1 else "wln"

    with pytest.raises(RhubmError, match="labels must match"):
        crossval(require_data(DATA), inconsistent, participants=["ADL003", "ADL004"])


@pytest.mark.slow
def test_crossval_learns_schedules_without_the_held_out_participant(tmp_path):
    out = tmp_path / "cv"
    args = ["crossval", str(require_data(DATA)), "--out", str(out), "--quiet"]
    args += ["--participants", "ADL003,ADL004,ADL006", "--tasks", "forward_reach"]
    assert main([*args, "--methods", "wln_cwm", "--learn", "schedules"]) == 0
    rows = _rows(out / "rms.csv")
    assert list(rows[0]) == [
        "participant", "side", "task", "trial", "method", "joint", "rms_deg", "training_data",
        "included", "fold"
    ]  # fmt: skip
    assert {r["method"] for r in rows} == {"wln_cwm", "wln_cwm+learned"}
    folds = {r["participant"]: r["fold"] for r in rows}
    assert folds == {"ADL003": "1", "ADL004": "2", "ADL006": "3"}
    for number, held_out in ((1, "ADL003"), (2, "ADL004"), (3, "ADL006")):
        fold = out / "folds" / f"{number}_{held_out}" / "mean_pairwise"
        schedule = load_schedule(fold / "forward_reach.toml")
        assert held_out not in schedule.analysis["participants"]
        assert len(schedule.analysis["participants"]) == 2
    text = (out / "crossval.md").read_text()
    assert "## forward_reach" in text and "`wln_cwm+learned`" in text


def test_nullspace_of_a_measured_frame(tmp_path):
    from rhubm_qp.criteria import CriterionContext
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.evaluate.analysis import null_space_configurations

    out = tmp_path / "ns"
    args = ["analyse", "nullspace", str(sample_folder()), "--participant", "ADL003"]
    args += ["--task", "drink", "--trial", "1", "--frame", "300", "--out", str(out)]
    assert main(args) == 0
    table = _rows(out / "nullspace.csv")
    assert list(table[0]) == ["criterion", "A", "B", "N", "C", "D", "E"]
    values = {r["criterion"]: r for r in table}
    trial = open_dataset(sample_folder()).load("ADL003", "drink", 1)
    at_n = null_space_configurations(
        trial.model,
        trial.q[300],
        CriterionContext(payload=0.02),
        criteria=("LM", "AM", "GL"),
        before=0,
        after=0,
    )
    # LM, AM and GL need no direction: N's value is the measured posture's own (cup: 0.02 kg)
    for name in ("LM", "AM", "GL"):
        assert float(values[name]["N"]) == pytest.approx(at_n.criteria[name][0], rel=1e-5)
    assert float(values["path_length_rad"]["N"]) == 0.0
    assert float(values["path_length_rad"]["E"]) == pytest.approx(0.45)
    assert all(float(v) < 1e-6 for k, v in values["hand_drift_mm"].items() if k != "criterion")
    # configurations.csv: the joint angles in degrees; N is the measured frame, and every
    # configuration read back from the file holds N's hand pose (to the file's 4 decimals)
    rows = _rows(out / "configurations.csv")
    assert list(rows[0]) == ["configuration", *trial.model.joint_names]
    read = {
        r["configuration"]: np.deg2rad([float(r[j]) for j in trial.model.joint_names]) for r in rows
    }
    np.testing.assert_allclose(read["N"], trial.q[300], atol=1e-6)
    hands = trial.model.hand_pose(np.array(list(read.values())))
    assert np.abs(hands[:, :3, 3] - trial.hand[300, :3, 3]).max() < 1e-5
    assert (out / "arm_configurations.png").stat().st_size > 10_000
    assert "| criterion | N along its self-motion |" in (out / "nullspace.md").read_text()
    assert main([*args[:9], "--frame", "99999", "--out", str(tmp_path / "bad")]) == 2


def test_extrema_survey_on_a_few_frames(tmp_path):
    out = tmp_path / "ex"
    args = ["analyse", "extrema", str(sample_folder()), "--out", str(out), "--quiet"]
    assert main([*args, "--tasks", "forward_reach", "--samples", "4", "--steps", "3"]) == 0
    rows = _rows(out / "extrema.csv")
    assert len(rows) % len(CRITERIA) == 0 and 0 < len(rows) <= 4 * len(CRITERIA)
    for r in rows:
        assert not (r["local_max"] == "true" and r["local_min"] == "true")
        assert 0.0 <= float(r["percentile"]) <= 1.0 and r["configurations"] == "7"
    assert "N local max" in (out / "extrema.md").read_text()


def test_trials_kept_from_the_learning_pass_give_the_same_results(tmp_path, monkeypatch):
    from rhubm_qp.datasets import UEADL
    from rhubm_qp.evaluate.analysis.trial_phases import collect_phase_trials

    data = require_data(DATA)
    people = dict(participants=["ADL003", "ADL004"], tasks=["reach_across"])
    collect_phase_trials(data, **people, cache=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 4

    def train(fold):
        return "wln_cwm"

    read = crossval(data, train, **people, sides="R").rms_rows()

    def no_reading(*args, **kwargs):
        raise AssertionError("the markers were read again")

    monkeypatch.setattr(UEADL, "load", no_reading)
    kept = crossval(data, train, **people, sides="R", cache=tmp_path)
    assert not kept.evaluation.failed
    assert kept.rms_rows() == read  # bit for bit


@pytest.mark.parametrize(
    "command",
    [["crossval"], ["analyse"], ["analyse", "dominance"], ["analyse", "nullspace"],
     ["analyse", "extrema"]],
)  # fmt: skip
def test_analysis_commands_have_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([*command, "--help"])
    assert info.value.code == 0 and "usage: rhubm-qp" in capsys.readouterr().out


def test_analysis_commands_refuse_bad_input_clearly(tmp_path, capsys):
    data = str(sample_folder())
    out = str(tmp_path / "o")
    assert main(["analyse", "dominance", data, "--out", out, "--rule", "majority"]) == 2
    assert "--rule" in capsys.readouterr().err
    assert main(["analyse", "dominance", data, "--out", out, "--alpha", "2"]) == 2
    assert "alpha" in capsys.readouterr().err
    assert main(["analyse", "dominance", data, "--out", out, "--tasks", "juggling"]) == 2
    assert "unknown task" in capsys.readouterr().err
    assert main(["crossval", data, "--out", out, "--methods", "foo"]) == 2
    assert "unknown method" in capsys.readouterr().err
    assert main(["crossval", data, "--out", out, "--learn", "none", "--methods", "ln"]) == 2
    assert "at least 2 participants" in capsys.readouterr().err
    args = ["evaluate", data, "--out", out, "--schedules", str(tmp_path / "missing")]
    assert main(args) == 2
    assert "not a folder" in capsys.readouterr().err
