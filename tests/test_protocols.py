"""``evaluate --protocol`` and ``crossval --protocol``: a measured trial tracked as
``rhubm_qp.predict`` would track it from height and mass alone (``cold``), and without the hand
orientation (``position-only``), scored against the same measured angles."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

from rhubm_qp.cli import main
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.priors import with_prior
from rhubm_qp.evaluate.protocols import cold_subject, parse_protocols, with_protocols
from rhubm_qp.evaluate.specs import parse_methods
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.prior.shipped import DEMO_PRIOR, SHIPPED_PRIOR, cached_prior

ARM = slice(3, 10)


def test_protocol_labels_and_options():
    specs = with_protocols(parse_methods("ln,qp_human"), "measured,cold,position-only")
    assert [s.label for s in specs] == [
        "ln",
        "qp_human",
        "ln@cold",
        "qp_human@cold",
        "ln@position-only",
        "qp_human@position-only",
    ]
    assert specs[0] == parse_methods("ln")[0]  # measured: the spec itself, its label plain
    cold = dict(specs[2].options)
    assert cold == {"protocol": "cold", "protocol_prior": "shipped"}
    # the cold protocols' prior is the first prior option of the methods
    named = with_protocols(parse_methods(f"ln,qp_human:prior={DEMO_PRIOR}"), "cold")
    assert {dict(s.options)["protocol_prior"] for s in named} == {str(DEMO_PRIOR)}
    assert with_protocols(specs[:2], None) == specs[:2]
    for bad in ("warm", "cold,cold", ""):
        with pytest.raises(RhubmError, match="protocol"):
            parse_protocols(bad)


def test_cold_lengths_are_the_ratios_of_the_priors_people():
    """The shipped prior's lookup table holds its 16 training arms: the cold model's lengths are
    their mean length / height ratios, recomputed here from the data set's calibrated
    subjects (independent of the prior file); a prior without a table gives UE_ADL_RATIOS."""
    from rhubm_qp.body.stature import UE_ADL_RATIOS
    from rhubm_qp.body.subject import Subject
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    dataset = open_dataset(require_data(UE_ADL))
    arms = [
        load_trial(dataset, p, "drink", 1, side, resolve_cache(None)).subject
        for p in sorted(dataset.participants)
        for side in ("R", "L")
    ]
    person = Subject(1.70, 65.0, name="x")
    made, note = cold_subject(person, cached_prior(SHIPPED_PRIOR))
    assert "16 training arms" in note
    for f in ("shoulder_offset", "upper_arm", "forearm", "hand"):
        expected = np.mean([getattr(s, f) / s.height for s in arms]) * 1.70
        assert getattr(made, f) == pytest.approx(expected, rel=1e-9), f
    demo, note = cold_subject(person, cached_prior(DEMO_PRIOR))
    assert "no lookup table" in note
    assert demo.upper_arm == pytest.approx(UE_ADL_RATIOS["upper_arm"] * 1.70)
    assert (made.height, made.mass) == (1.70, 65.0)


def _evaluate(methods: str, protocol: str | None, prior=DEMO_PRIOR):
    return evaluate(
        require_data(UE_ADL),
        with_prior(methods, prior),
        participants=["ADL003"],
        tasks=["drink"],
        sides="R",
        protocol=protocol,
    )


def test_cold_protocol_is_predict_from_height_and_mass():
    """``qp_human@cold`` on a measured trial gives the angles ``rhubm_qp.predict`` gives for
    the trial's hand pose, height and mass (same prior, the same ratios: the demo prior, which
    never saw ADL003), and the measured protocol's rows are those of a run without protocols."""
    from rhubm_qp.prediction import hand_path, predict

    both = _evaluate("qp_human", "measured,cold")
    plain = _evaluate("qp_human", None)
    assert [m.label for m in both.outcomes[0].methods] == ["qp_human", "qp_human@cold"]
    assert [r for r in both.rms_rows() if r["method"] == "qp_human"] == plain.rms_rows()
    outcome = both.outcomes[0]
    cold = outcome.methods[1]
    start = int(np.argmax(~outcome.measured_flags))
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    trial = load_trial(
        open_dataset(require_data(UE_ADL)), "ADL003", "drink", 1, "R", resolve_cache(None)
    )
    h = trial.hand[start:]
    path = hand_path(trial.time[start:], h[:, :3, 3], rotation=h[:, :3, :3])
    pred = predict(
        path,
        height=trial.subject.height,
        mass=trial.subject.mass,
        prior=str(DEMO_PRIOR),
        allow_unreachable=True,
        task="drink",
    )
    np.testing.assert_allclose(cold.q[start:], pred.q, atol=1e-9)
    assert cold.converged[start:].mean() >= 0.99
    assert not np.allclose(cold.q[start:], outcome.methods[0].q[start:], atol=1e-3)
    assert any("cold protocol" in n and "start posture from the prior" in n for n in outcome.notes)


def test_position_only_protocol_estimates_the_orientation():
    """Under ``position-only`` the palm is reached but the measured hand orientation is not
    given: with the shipped prior the estimate comes from its lookup table (the note says so),
    and ``ln`` tracks it."""
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.prediction.hand_input import angle_between

    ev = _evaluate("ln", "cold,position-only", prior=None)
    outcome = ev.outcomes[0]
    cold, m = outcome.methods
    assert m.label == "ln@position-only"
    start = int(np.argmax(~outcome.measured_flags))
    assert m.converged[start:].mean() >= 0.99
    assert np.nanmax(m.position_error[start:]) < 1.05e-3
    # the hand's orientation: the measured one under cold, an estimate under position-only
    made, _ = cold_subject(outcome.model.subject, cached_prior(SHIPPED_PRIOR))
    model = UpperBodyModel(made)
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    trial = load_trial(
        open_dataset(require_data(UE_ADL)), "ADL003", "drink", 1, "R", resolve_cache(None)
    )
    measured = trial.hand[start:, :3, :3]
    for q, low, high in ((cold.q, 0.0, 1.05), (m.q, 5.0, 90.0)):
        got = np.rad2deg(angle_between(model.hand_pose(q[start:])[:, :3, :3], measured))
        assert low <= np.median(got) <= high
    assert any("lookup table" in n for n in outcome.notes)
    # training participants: the shipped prior's (the report marks them as seen)
    assert "ADL003" in m.training_participants
    assert np.isfinite(m.rms_deg).all()


def test_crossval_refuses_a_protocol_whose_prior_saw_the_held_out_person():
    from rhubm_qp.evaluate.crossval import crossval

    with pytest.raises(RhubmError, match="cross-validation leak: ln@cold in fold 1"):
        crossval(
            require_data(UE_ADL),
            lambda fold: ["ln"],
            participants=["ADL003", "ADL004"],
            tasks=["drink"],
            protocol="cold",
        )


def test_evaluate_cli_takes_protocols(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["evaluate", require_data(UE_ADL), "--out", str(out), "--methods", "ln"]
    argv += ["--participants", "ADL003", "--tasks", "drink", "--sides", "R"]
    code = main([*map(str, argv), "--protocol", "measured,cold", "--figures", "none", "--quiet"])
    assert code == 0, capsys.readouterr().err
    with (out / "rms.csv").open() as handle:
        methods = {r["method"] for r in csv.DictReader(handle)}
    assert methods == {"ln", "ln@cold"}
    assert "ln@cold" in (out / "summary.md").read_text()
    capsys.readouterr()
    code = main([*map(str, argv), "--protocol", "lukewarm", "--out", str(tmp_path / "x")])
    assert code == 2
    assert "protocol" in capsys.readouterr().err
