"""Closed-form numbers and documented guards the other tests left open (issue 26): the MATLAB
map away from 180 deg, the joint groups of the IK gains, the measure folder's counts and frame
order, the trial cache's key and its "off" words, the first point's time step, the option
types, and the guards of the prior file's version, the folds, the posture gain and the speed
limits."""

from __future__ import annotations

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest
from rhubm_testing import tiny_prior

import rhubm_qp
from rhubm_qp.body import conventions
from rhubm_qp.exceptions import DataFormatError, PriorError, RhubmError, TaskDefinitionError


# ------------------------------------------------------------------------ the MATLAB map
def test_to_matlab_is_table_3_6_on_postures_built_by_hand():
    """Postures whose OpenSim coordinates are known by construction: the torso ``Rx(q1)
    Rz(-q2) Ry(q3)`` and the humerus ``Ry(q4) Rx(-q5) Ry(q6)`` with one or two angles set are
    OpenSim's ``Rz Rx Ry`` with ``lumbar_bending = q1``, ``lumbar_extension = -q2``,
    ``lumbar_rotation = q3``, ``arm_add_r = -q5``, ``arm_rot_r = q6``; then Table 3.6 (with the
    module's corrections) by hand. Angles well away from 180 deg, where a sign shows."""
    q_deg = np.array([0.0, 0.0, 25.0, 0.0, 30.0, 69.11, 50.0, 20.0, 15.0, -8.0])
    expected = [90.0, 90.0, 270.0 - 25.0, 0.0, -30.0, 180.0 - 69.11, 130.0, 70.0, 75.0, 172.0]
    np.testing.assert_allclose(
        np.rad2deg(conventions.to_matlab(np.deg2rad(q_deg))), expected, atol=1e-9
    )
    alone = np.deg2rad([12.0, 0, 0, 0, 40.0, -35.0, 90.0, 0, 0, 0])
    m = np.rad2deg(conventions.to_matlab(alone))
    np.testing.assert_allclose(m[[0, 1, 4, 5, 6]], [78.0, 90.0, -40.0, 215.0, 90.0], atol=1e-9)
    flexed = np.rad2deg(conventions.to_matlab(np.deg2rad([0, -9.0, 0, 0, 40, 0, 0, 0, 0, 0])))
    assert flexed[1] == pytest.approx(99.0, abs=1e-9)  # lumbar_extension = -q2 = 9 deg
    # and back: from_matlab inverts it, also where the torso angles mix
    bent = np.deg2rad([12.0, -9.0, 7.0, 20.0, 40.0, -35.0, 90.0, 10.0, 5.0, 3.0])
    back = conventions.from_matlab(conventions.to_matlab(bent))
    np.testing.assert_allclose(back, bent, atol=1e-9)


# --------------------------------------------------------------------- the IK gain groups
def test_a_weight_group_sets_exactly_its_joints():
    from rhubm_qp.prior.gains import DEFAULT_GAINS, WEIGHT_GROUPS

    defaults = [60.0, 60.0, 60.0, 1.0, 1.0, 1.0, 4.0, 0.01, 5.0, 5.0]  # the module docstring
    assert list(DEFAULT_GAINS.weights) == defaults
    members = {"torso": [0, 1, 2], "shoulder": [3, 4, 5], "elbow": [6], "forearm": [7]}
    members["wrist"] = [8, 9]
    for group, joints in members.items():
        weights = DEFAULT_GAINS.with_group_weight(group, 7.0).weights
        assert [j for j in range(10) if weights[j] != defaults[j]] == joints, group
        assert all(weights[j] == 7.0 for j in joints)
    assert sorted(j for g in WEIGHT_GROUPS.values() for j in g) == list(range(10))


# -------------------------------------------------------------------- the measure folder
def _measured_trial(flagged):
    from rhubm_qp.datasets.measured import FrameFit

    n = 50
    flags = np.zeros(n, bool)
    flags[list(flagged)] = True
    residual = np.arange(n) / 1000.0
    return SimpleNamespace(
        participant="P07",
        task="reach",
        number=2,
        side="R",
        subject=rhubm_qp.Subject(height=1.7, mass=65.0, name="P07"),
        time=np.arange(n) / 100.0,
        q=np.zeros((n, 10)) + np.deg2rad(10.0),
        flags=flags,
        fit=FrameFit(residual, 2 * residual, 3 * residual, residual / 10),
        metadata={"flag_reasons": ["a gap"]},
    )


def test_trials_csv_counts_the_flagged_frames_and_fit_csv_holds_them_in_frame_order(tmp_path):
    from rhubm_qp.datasets.measured import MeasuredWriter, read_fit

    writer = MeasuredWriter(tmp_path)
    writer.add(_measured_trial([4, 17, 33]))
    writer.close()
    with (tmp_path / "trials.csv").open(newline="") as handle:
        (row,) = list(csv.DictReader(handle))
    assert (row["frames"], row["flagged_frames"]) == ("50", "3")
    record = read_fit(tmp_path / "fit.csv")[("P07", "R", "reach", 2)]
    assert list(np.nonzero(record.flags)[0]) == [4, 17, 33]
    np.testing.assert_array_equal(record.fit.wrist_error, 2 * np.arange(50) / 1000.0)


def test_a_fit_csv_with_its_frames_out_of_order_is_refused(tmp_path):
    from rhubm_qp.datasets.measured import MeasuredWriter, read_fit

    writer = MeasuredWriter(tmp_path)
    writer.add(_measured_trial([4]))
    writer.close()
    path = tmp_path / "fit.csv"
    lines = path.read_text().splitlines(keepends=True)
    lines[5], lines[6] = lines[6], lines[5]  # frames 4 and 5 swapped: the flag would move
    path.write_text("".join(lines))
    with pytest.raises(DataFormatError, match="in order"):
        read_fit(path)


def test_a_fit_csv_with_a_short_row_or_a_bad_number_is_refused_naming_the_line(tmp_path):
    from rhubm_qp.datasets.measured import MeasuredWriter, read_fit

    writer = MeasuredWriter(tmp_path)
    writer.add(_measured_trial([4]))
    writer.close()
    path = tmp_path / "fit.csv"
    good = path.read_text().splitlines(keepends=True)
    short = [*good[:7], ",".join(good[7].split(",")[:5]) + "\n", *good[8:]]
    path.write_text("".join(short))
    with pytest.raises(DataFormatError, match=r"fit\.csv.*line 8.*5 cells, expected 10"):
        read_fit(path)
    cells = good[9].split(",")
    cells[7] = "'=1+1"  # an escaped formula where a residual belongs
    path.write_text("".join([*good[:9], ",".join(cells), *good[10:]]))
    with pytest.raises(DataFormatError, match=r"line 2.*convert string to float: '=1\+1'"):
        read_fit(path)
    path.write_text("".join([*good[:9], "\n", *good[9:], "\n"]))  # blank lines: skipped
    blank = read_fit(path)[("P07", "R", "reach", 2)]
    np.testing.assert_array_equal(np.nonzero(blank.flags)[0], [4])
    cells = good[12].split(",")
    cells[4] = "9" * 20  # a frame number beyond any integer type
    path.write_text("".join([*good[:12], "\n", ",".join(cells), *good[13:]]))
    with pytest.raises(DataFormatError, match=r"line 2:.*too large"):
        read_fit(path)


# ---------------------------------------------------------------------- the trial cache
KEY_A, KEY_B = "a" * 64, "b" * 64


def _cached(model):
    from rhubm_qp.datasets.mocap import FitWeights, ModelFit
    from rhubm_qp.datasets.trial_cache import CachedTrial

    n = 5
    zeros = np.zeros(n)
    fit = ModelFit(
        q=np.full((n, 10), 0.25),
        elbow_error=zeros,
        wrist_error=zeros,
        shoulder_error=zeros,
        hand_angle_error=zeros,
        humerus_angle_error=zeros,
        forearm_axis_error=zeros,
        cost=zeros,
        flags=np.zeros(n, bool),
        converged=np.ones(n, bool),
        iterations=1,
        torso_mode="prior",
        weights=FitWeights(),
    )
    return CachedTrial.of(
        SimpleNamespace(
            participant="P01",
            task="reach",
            number=1,
            side="R",
            subject=model.subject,
            model=model,
            time=np.arange(n) / 100.0,
            q=np.full((n, 10), 0.25),
            flags=np.zeros(n, bool),
            fit=fit,
            metadata={},
            path=None,
        )
    )


def test_an_entry_stored_under_another_keys_name_is_not_served(tmp_path, model):
    """Whatever the entry's files are, copied under another key's name they are that key's
    files with the first key inside: a miss, never the first key's trial."""
    from rhubm_qp.datasets.trial_cache import TrialCache

    store = TrialCache(tmp_path)
    store.put(KEY_A, _cached(model))
    np.testing.assert_array_equal(store.get(KEY_A).q, np.full((5, 10), 0.25))
    files = [p for p in tmp_path.iterdir() if p.name.startswith(KEY_A)]
    assert files
    for path in files:
        path.with_name(KEY_B + path.name[len(KEY_A) :]).write_bytes(path.read_bytes())
    assert store.get(KEY_B) is None
    assert store.get(KEY_A) is not None
    # the index rewritten to the new key (its hash of the .npz still right): the key stored
    # inside the checked .npz is the first key, so it is still a miss
    import json

    index = tmp_path / f"{KEY_B}.json"
    if index.is_file():
        record = json.loads(index.read_text())
        record["key"] = KEY_B
        index.write_text(json.dumps(record))
        assert store.get(KEY_B) is None


@pytest.mark.parametrize("word", ["OFF", "Off", "False", "NO", " none ", "0", ""])
def test_the_cache_is_off_for_every_off_word_in_any_case(word, monkeypatch):
    from rhubm_qp.datasets.trial_cache import default_cache_dir, resolve_cache

    monkeypatch.setenv("RHUBM_QP_CACHE", word)
    assert default_cache_dir() is None
    assert resolve_cache(None) is None


# ------------------------------------------------------------- the first point's time step
class _Recording:
    """``ln``'s step, recording the time step each point hands it."""

    name = "recording"
    uses_criterion = False
    hard_limits = False

    def __init__(self):
        from rhubm_qp.ik import get_method

        self.inner = get_method("ln")
        self.dt = {}

    def step(self, model, q, error6, state):
        self.dt.setdefault(state.frame, state.frame_dt)
        return self.inner.step(model, q, error6, state)


def test_every_point_is_handed_the_time_from_the_previous_one_the_first_the_next(model):
    time = np.array([0.0, 0.02, 0.03, 0.06, 0.10])
    q = np.deg2rad([5, 0, 0, 30, 40, -10, 60, 30, 5, 0]) + np.outer(np.arange(5), np.full(10, 0.05))
    method = _Recording()
    result = rhubm_qp.track(model, model.hand_pose(q), q[0] + 0.1, method=method, time=time)
    assert result.converged.all()
    assert sorted(method.dt) == [0, 1, 2, 3, 4]  # every point took a step
    np.testing.assert_allclose([method.dt[k] for k in range(5)], [0.02, 0.02, 0.01, 0.03, 0.04])


# ------------------------------------------------------------------------ option types
def _recipe(x: int | float = 1.0, flag: bool | int = False, n: int | None = None):
    return (x, flag, n)


@pytest.mark.parametrize(
    ("option", "text", "value"),
    [
        ("x", "2", 2),
        ("x", "2.5", 2.5),
        ("flag", "1", True),
        ("flag", "0", False),
        ("flag", "7", 7),
        ("n", "none", None),
        ("n", "3", 3),
    ],
)
def test_a_union_option_takes_its_strictest_type_first(option, text, value):
    from rhubm_qp.ik.registry import typed_options

    converted = typed_options("test", _recipe, {option: text})[option]
    assert converted == value and type(converted) is type(value)


# --------------------------------------------------------------------------- the guards
def test_a_prior_file_one_format_version_newer_is_refused(tmp_path, model):
    from rhubm_qp.prior import load_prior
    from rhubm_qp.prior.io import FORMAT_VERSION

    path = tmp_path / "p.npz"
    tiny_prior(model).save(path)
    load_prior(path)  # ours reads
    with np.load(path) as data:
        members = {k: data[k] for k in data.files}
    meta = json.loads(str(members["meta"][()]))
    meta["format_version"] = FORMAT_VERSION + 1
    members["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "next.npz", **members)
    with pytest.raises(PriorError, match="newer"):
        load_prior(tmp_path / "next.npz")


def test_a_participant_listed_twice_is_refused_by_the_folds():
    from rhubm_qp.evaluate.crossval import lopo_folds

    with pytest.raises(RhubmError, match="twice"):
        lopo_folds(["A", "B", "A"])


def test_the_posture_gain_scales_the_step_it_asks_for(model):
    """The cost ``1/2 sum c_j^2 (dq_j + gain e_j)^2`` is least at ``dq = -gain e``."""
    from rhubm_qp.tasks import PostureTask

    q = np.deg2rad([5, 3, -4, 30, 40, -10, 60, 30, 5, 0])
    target = q + np.deg2rad([2, -3, 4, 10, -6, 8, -12, 20, 5, -7])
    cost = np.linspace(0.5, 2.0, 10)
    kinematics = model.single_kinematics()
    kinematics(q)
    for gain in (1.0, 0.5, 0.2):
        objective = PostureTask(target=target, cost=cost, gain=gain).objective(kinematics)
        dq = -np.linalg.solve(objective.H, objective.c)
        np.testing.assert_allclose(dq, gain * (target - q), atol=1e-12)


@pytest.mark.parametrize("speed", [0.0, -1.0, {"elbow_flexion": 0.0}, float("nan")])
def test_a_speed_limit_that_would_freeze_a_joint_is_refused(speed):
    from rhubm_qp.limits import FrameVelocityLimit

    with pytest.raises(TaskDefinitionError, match="> 0"):
        FrameVelocityLimit(max_velocity=speed)
