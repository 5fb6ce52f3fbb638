"""A user's Task and Limit (``tests/user_terms.py``, nowhere in the package) through
``rhubm_qp.track``, through ``evaluate`` and through ``rhubm-qp evaluate --methods
user_terms:elbow_table`` (a subprocess with the test module importable), on the shipped trial
ADL003 drink 1.

The recipe is the WLN twin (link weights, hard hand task, hard joint limits) plus "keep the
elbow away from the torso" (a cost pulling the elbow's distance from the torso axis toward
0.4 m) and "the hand above a table plane" (y >= TABLE). The baseline is the same QP without them
(``qp_wln``). What must show: the elbow is farther from the torso than the baseline's; the hand
never goes below the plane once above it (the baseline does: it tracks the targets below it);
every frame whose target is above the plane converges within the tolerances; the frames whose
target is below are flagged (the relaxed-hand fallback), the hand held on the plane.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import user_terms

import rhubm_qp
from rhubm_qp.datasets import UEADL
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import evaluate
from rhubm_qp.exceptions import MethodError
from rhubm_qp.ik import Status, get_method, register_method

TESTS = Path(__file__).resolve().parent
#: The table plane [m] (base frame y, up): the hand rests on the real table at about 0.271 m
#: at the start and 0.272 m at the end of the trial and lifts the cup to 0.80 m.
TABLE = 0.275
#: The plane is a linearised inequality per step: q + dq may end below it by the second-order
#: remainder of the last step [m].
BELOW_TOL = 1e-4
METHOD = f"user_terms:elbow_table:table={TABLE}"


@pytest.fixture(scope="module")
def trial():
    return UEADL(sample_folder()).load("ADL003", "drink", 1)


def elbow_distances(model, q):
    kinematics = model.single_kinematics()
    return np.array([user_terms.elbow_distance(kinematics.at(x)) for x in q])


def check(model, targets, q, base_q, converged, position_error, angle_error, flags):
    """The assertions of the module docstring, for frames whose results are given."""
    target_y = targets[:, 1, 3]
    y, y_base = model.hand_pose(q)[:, 1, 3], model.hand_pose(base_q)[:, 1, 3]
    # The Limit: once above the plane (a start below it is left until a step is taken), never
    # below again; the baseline goes well below it.
    first = int(np.argmax(y >= TABLE - BELOW_TOL))
    assert np.all(y[first:] >= TABLE - BELOW_TOL), (y[first:] - TABLE).min()
    assert (y_base[first:] - TABLE).min() < -2e-3
    # The Task: the elbow farther from the torso, at (nearly) every frame and on average.
    d, d_base = elbow_distances(model, q), elbow_distances(model, base_q)
    assert np.mean(d - d_base) > 0.02
    assert np.mean(d > d_base + 1e-3) > 0.9
    # The hand still tracks wherever the plane allows it: converged, within 1 mm and 1 deg.
    above = target_y > TABLE + 1e-3
    assert above.sum() > 400
    assert converged[above].all()
    assert np.all(position_error[above] <= 1e-3) and np.all(angle_error[above] <= np.radians(1))
    below = np.zeros_like(above)
    below[first:] = target_y[first:] < TABLE - 1.5e-3  # beyond the 1 mm tolerance
    assert below.sum() > 50 and flags[below].all()
    assert flags[~below].mean() < 0.01  # flagged where the plane stops the hand, not elsewhere
    np.testing.assert_allclose(y[below], TABLE, atol=2e-3)  # held on the plane


def test_user_terms_through_track(trial):
    model = trial.model
    k0 = int(np.argmax(trial.hand[:, 1, 3] > TABLE + 0.02))  # start with the hand lifted
    hand, q0 = trial.hand[k0:], trial.q[k0]
    base = rhubm_qp.track(model, hand, q0, method="qp_wln")
    ours = rhubm_qp.track(model, hand, q0, method=METHOD)
    assert ours.method == "elbow_table"
    assert Status.QP_FAILED_FALLBACK in ours.status and base.all_converged
    check(
        model,
        hand,
        ours.q,
        base.q,
        ours.converged,
        ours.position_error,
        ours.angle_error,
        ours.flags,
    )
    assert int(np.argmax(model.hand_pose(ours.q)[:, 1, 3] >= TABLE - BELOW_TOL)) == 0
    # The same through a registered name, the recipe's options as Python values or text.
    register_method("elbow_table_test", user_terms.elbow_table, replace=True)
    again = rhubm_qp.track(model, hand[:60], q0, method="elbow_table_test", table=TABLE)
    np.testing.assert_array_equal(again.q, ours.q[:60])
    again = rhubm_qp.track(model, hand[:60], q0, method=f"elbow_table_test:table={TABLE}")
    np.testing.assert_array_equal(again.q, ours.q[:60])


def test_user_recipe_options_are_checked_up_front():
    with pytest.raises(MethodError, match="option 'table': expected a number, got 'high'"):
        get_method("user_terms:elbow_table:table=high")
    with pytest.raises(MethodError, match="unknown option 'height'"):
        get_method("user_terms:elbow_table", height=1.0)
    with pytest.raises(MethodError, match=r"user_terms:elbow_table.*clearance must be > 0"):
        get_method("user_terms:elbow_table:clearance=-0.1")
    with pytest.raises(MethodError, match="has no 'nope'"):
        get_method("user_terms:nope")
    with pytest.raises(MethodError, match="cannot import module 'no_such_module'"):
        get_method("no_such_module:recipe")


@pytest.fixture(scope="module")
def evaluation():
    return evaluate(sample_folder(), ["qp_wln", METHOD], tasks=["drink"])


def test_user_terms_through_evaluate(trial, evaluation):
    (outcome,) = evaluation.outcomes
    assert outcome.ok, outcome.error
    base, ours = outcome.method("qp_wln"), outcome.method(f"user_terms:elbow_table[table={TABLE}]")
    assert np.all(np.isfinite(ours.rms_deg))
    check(
        trial.model,
        trial.hand,
        ours.q,
        base.q,
        ours.converged,
        ours.position_error,
        ours.angle_error,
        ours.flags,
    )


def test_user_terms_through_the_cli(tmp_path, evaluation):
    """``rhubm-qp evaluate --methods qp_wln,user_terms:elbow_table:table=...`` in a subprocess
    (tests/ on PYTHONPATH, run from elsewhere): the same RMS as the in-process evaluation."""
    out = tmp_path / "report"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), *sys.path]))
    command = [
        sys.executable,
        "-m",
        "rhubm_qp.cli",
        "evaluate",
        str(sample_folder()),
        "--out",
        str(out),
        "--methods",
        f"qp_wln,{METHOD}",
        "--tasks",
        "drink",
        "--no-figures",
        "--quiet",
    ]
    run = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with (out / "rms.csv").open() as f:
        rows = list(csv.DictReader(f))
    label = f"user_terms:elbow_table[table={TABLE}]"
    assert {r["method"] for r in rows} == {"qp_wln", label}
    (outcome,) = evaluation.outcomes
    for name in ("qp_wln", label):
        cli = np.array([float(r["rms_deg"]) for r in rows if r["method"] == name])
        np.testing.assert_allclose(cli, outcome.method(name).rms_deg, atol=1e-6)
    with (out / "frames.csv").open() as f:
        flagged = sum(int(r["flagged"]) for r in csv.DictReader(f) if r["method"] == label)
    assert flagged == int(outcome.method(label).flags.sum()) > 50
    # A bad option fails before any trial, with the method and the option named.
    bad = [*command[:4], str(sample_folder()), "--out", str(tmp_path / "bad"), "--quiet"]
    bad += ["--methods", "user_terms:elbow_table:table=up"]
    run = subprocess.run(bad, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 2
    assert "user_terms:elbow_table" in run.stderr and "'table'" in run.stderr


def test_recipes_reach_worker_processes():
    """With jobs=2 (spawned workers) a module recipe and a name registered here both resolve
    in the workers (a registered recipe travels as its module:function) and give the numbers
    of the built-in twin they equal."""
    from rhubm_testing import UE_ADL, require_data

    require_data(UE_ADL)
    register_method("user_baseline_test", user_terms.baseline, replace=True)
    evaluation = evaluate(
        UE_ADL,
        "qp_wln,user_terms:baseline,user_baseline_test",
        participants=["ADL001", "ADL002"],
        tasks=["drink"],
        jobs=2,
    )
    assert [s.method for s in evaluation.methods] == ["qp_wln", *["user_terms:baseline"] * 2]
    assert len(evaluation.outcomes) >= 2
    for outcome in evaluation.outcomes:
        assert outcome.ok, outcome.error
        twin, module, registered = (m.rms_deg for m in outcome.methods)
        np.testing.assert_array_equal(module, twin)
        np.testing.assert_array_equal(registered, twin)
