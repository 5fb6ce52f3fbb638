"""The two analyses: null-space configurations (chapter 4) and SPM phase dominance (chapter 5)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

import rhubm_qp
from rhubm_qp.criteria import AVR, CRITERIA, LMA, LVR, CriterionContext
from rhubm_qp.evaluate.analysis import (
    criterion_series,
    normalise_minmax,
    null_space_configurations,
    phase_dominance,
    time_normalise,
)
from rhubm_qp.exceptions import CriterionError, InvalidConfigurationError, ScheduleError
from rhubm_qp.ik.phases import Phase, Schedule

#: A natural pose near the mouth (drinking): plane of elevation 60, elevation 50, elbow 100 deg.
Q_NATURAL = np.deg2rad([2.0, 10.0, 5.0, 60.0, 50.0, -20.0, 100.0, 30.0, 10.0, 5.0])
CONTEXT = CriterionContext(direction=[0.0, 0.3, 0.1, 0.0, 0.0, 1.0], payload=0.02)


# ------------------------------------------------------------------ null space
@pytest.fixture(scope="module", params=["swivel", "null"])
def configurations(request, model):
    return null_space_configurations(model, Q_NATURAL, CONTEXT, direction=request.param)


def _angle_between(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Rotation angle [rad] between stacks of rotations (scipy, independent of rotations.py)."""
    return Rotation.from_matrix(np.swapaxes(r1, -1, -2) @ r2).magnitude()


def test_null_space_motion_keeps_the_hand_pose(model, configurations):
    hand_n = model.hand_pose(Q_NATURAL)
    hands = model.hand_pose(configurations.q)  # batch FK: not the integrator's kinematics
    assert np.max(np.linalg.norm(hands[:, :3, 3] - hand_n[:3, 3], axis=1)) < 1e-9
    assert np.max(_angle_between(hands[:, :3, :3], hand_n[None, :3, :3])) < 1e-9
    assert np.all(configurations.hand_drift < 1e-9)
    assert np.all(model.within_limits(configurations.q))


def test_configurations_differ_and_are_ordered(model, configurations):
    r = configurations
    assert r.labels == ("A", "B", "N", "C", "D", "E")
    np.testing.assert_array_equal(r.q[r.index("N")], Q_NATURAL)
    # the configurations are 0.15 rad of joint-space path apart, measured on the path: the
    # chord between neighbours is at most the arc, and close to it
    chords = np.linalg.norm(np.diff(r.q, axis=0), axis=1)
    assert np.all((0.149 < chords) & (chords <= 0.15 + 1e-12))
    assert np.all(np.diff(r.distance) > 0.0) and r.distance[r.index("N")] == 0.0
    elbow = model.landmarks(r.q)["elbow"]
    assert np.linalg.norm(elbow[r.index("A")] - elbow[r.index("E")]) > 0.01
    assert np.all(np.diff(elbow[:, 1]) > 0.0)  # the elbow rises from A to E
    assert np.all(np.linalg.norm(np.diff(r.q, axis=0), axis=1) > 0.1)
    assert not r.stopped_at_limit.any() and r.messages == ()


def test_criteria_values_equal_direct_calls(model, configurations):
    r = configurations
    assert tuple(r.criteria) == tuple(CRITERIA)
    for name, criterion in CRITERIA.items():
        direct = [criterion.value(model, q, CONTEXT) for q in r.q]
        np.testing.assert_allclose(r.criteria[name], direct, rtol=1e-12, atol=0.0)
    assert len(set(np.round(r.criteria["GL"], 9))) == len(r.labels)  # the criteria change


def test_swivel_turns_the_elbow_about_the_shoulder_wrist_line(model):
    r = null_space_configurations(model, Q_NATURAL, CONTEXT, direction="swivel")
    np.testing.assert_allclose(r.q[:, :3], np.broadcast_to(Q_NATURAL[:3], (6, 3)), atol=1e-12)
    points = model.landmarks(r.q)
    for a, b in (("shoulder", "elbow"), ("elbow", "wrist"), ("shoulder", "wrist")):
        length = np.linalg.norm(points[a] - points[b], axis=1)
        np.testing.assert_allclose(length, length[0], atol=1e-9)
    np.testing.assert_allclose(r.q[:, 6], Q_NATURAL[6], atol=1e-9)  # elbow angle kept
    # the path lengths claimed are the arc: the chords of the same path sampled every 0.01 rad
    # add up to them, and its configurations 15, 30, 45 are C, D, E
    fine = null_space_configurations(
        model, Q_NATURAL, CONTEXT, direction="swivel", before=0, after=45, spacing=0.01
    )
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine.q, axis=0), axis=1))])
    np.testing.assert_allclose(r.distance[3:], arc[[15, 30, 45]], atol=1e-4)
    np.testing.assert_allclose(r.q[3:], fine.q[[15, 30, 45]], atol=1e-9)


def test_joint_limit_stops_a_branch(subject):
    lower, upper = rhubm_qp.default_ranges().lower.copy(), rhubm_qp.default_ranges().upper.copy()
    lower[5], upper[5] = Q_NATURAL[5] - np.deg2rad(6.0), Q_NATURAL[5] + np.deg2rad(9.0)
    tight = rhubm_qp.UpperBodyModel(subject, limits=(lower, upper))
    r = null_space_configurations(tight, Q_NATURAL, CONTEXT)
    assert np.all(tight.within_limits(r.q))
    assert r.stopped_at_limit[0] and r.stopped_at_limit[-1]
    assert r.stopped_at_limit.sum() == 2
    assert len(r.labels) < 6 and "N" in r.labels
    assert len(r.messages) == 2 and all("shoulder_rotation" in m for m in r.messages)
    assert np.max(r.hand_drift) < 1e-9
    free = null_space_configurations(
        tight, Q_NATURAL, CONTEXT, respect_limits=False, before=1, after=1
    )
    assert free.labels == ("A", "N", "B") and not free.stopped_at_limit.any()


def test_given_direction_counts_and_table(model):
    z = np.zeros(10)
    z[2] = 1.0  # torso rotation, projected onto the null space
    r = null_space_configurations(model, Q_NATURAL, CONTEXT, direction=z, before=1, after=2)
    assert r.labels == ("A", "N", "B", "C")
    assert r.q[r.index("C"), 2] > r.q[r.index("N"), 2] > r.q[r.index("A"), 2]
    rows = r.table(digits=3)
    assert rows[0] == ("criterion", "A", "N", "B", "C")
    assert [row[0] for row in rows[1:]] == list(CRITERIA)
    assert rows[1][2] == f"{r.criteria['LM'][1]:.3f}"
    assert "**" in r.markdown() and r.markdown().count("\n") == len(CRITERIA) + 1


def test_null_space_input_errors(model):
    with pytest.raises(InvalidConfigurationError, match="direction"):
        null_space_configurations(model, Q_NATURAL, CONTEXT, direction="elbow")
    with pytest.raises(CriterionError, match="direction"):
        null_space_configurations(model, Q_NATURAL, CriterionContext())
    with pytest.raises(InvalidConfigurationError, match="spacing"):
        null_space_configurations(model, Q_NATURAL, CONTEXT, spacing=0.0)


# ------------------------------------------------------------- phase dominance
def test_time_normalisation_is_exact_for_a_linear_signal():
    frames = np.arange(37, dtype=float)
    signal = 3.0 - 0.25 * frames
    np.testing.assert_allclose(
        time_normalise(signal, 101, start=5.0, end=29.5),
        3.0 - 0.25 * np.linspace(5.0, 29.5, 101),
        rtol=0,
        atol=1e-13,
    )
    whole = time_normalise(signal)
    assert whole.shape == (101,)
    np.testing.assert_allclose(np.diff(whole), -0.25 * 36 / 100, atol=1e-13)


def test_minmax_normalisation():
    np.testing.assert_allclose(normalise_minmax([2.0, 4.0, 3.0]), [0.0, 1.0, 0.5])
    np.testing.assert_array_equal(normalise_minmax([7.0, 7.0]), [0.0, 0.0])


def _synthetic_trials(rng, bump=0.25, subjects=8, repeats=2):
    """X and Y share a 0..1 wave; X is higher by ``bump`` sin^4 in the middle of phase P2."""
    trials, labels = [], []
    for s in range(subjects):
        for _ in range(repeats):
            n = int(rng.integers(150, 250))
            u = np.linspace(0.0, 1.0, n)
            base = 0.5 + 0.5 * np.cos(3.0 * np.pi * u)  # 1, 0, 1, 0 at the phase edges
            v = np.clip(3.0 * u - 1.0, 0.0, 1.0)  # position within P2
            extra = bump * np.sin(np.pi * v) ** 4
            noise = [gaussian_filter1d(rng.normal(size=n), 6) * 0.12 for _ in range(2)]
            trials.append({"X": base + extra + noise[0], "Y": base + noise[1]})
            labels.append(f"S{s}")
    return trials, labels


def test_spm_finds_the_built_in_difference(rng):
    import spm1d

    trials, labels = _synthetic_trials(rng)
    result = phase_dominance(trials, [0.0, 1 / 3, 2 / 3, 1.0], subjects=labels)
    assert result.subjects == tuple(f"S{s}" for s in range(8))
    assert result.curves["X"].shape == (8, 3, 101)
    middle = result.comparison("P2", "X", "Y")
    found = [c for c in middle.significant if c.higher == "X"]
    assert len(found) == 1 and found[0].lower == "Y" and found[0].p < 0.05
    assert 15.0 < found[0].start < 45.0 and 55.0 < found[0].end < 85.0
    assert not [c for c in middle.significant if c.higher == "Y"]
    assert result.dominant["P2"] == "X"
    assert result.summaries[1].regions["X"] == ((found[0].start, found[0].end),)
    assert result.dominant["P1"] is None and result.dominant["P3"] is None
    # the adapter against spm1d's own paired test and the paired t formula
    a, b = result.curves["X"][:, 1], result.curves["Y"][:, 1]
    reference = spm1d.stats.ttest_paired(a, b).inference(0.05, two_tailed=True)
    np.testing.assert_allclose(middle.t, reference.z, rtol=1e-10)
    assert middle.threshold == pytest.approx(reference.zstar)
    d = a - b
    np.testing.assert_allclose(middle.t, d.mean(0) / (d.std(0, ddof=1) / np.sqrt(8)), rtol=1e-6)
    assert result.table()[2][:3] == ("P2", "X", f"{100 * result.summaries[1].score:.0f}")


def test_identical_criteria_give_no_cluster(rng):
    trials, labels = _synthetic_trials(rng, repeats=1)
    same = [{"X": t["X"], "Y": t["X"].copy()} for t in trials]
    result = phase_dominance(same, [0.0, 0.5, 1.0], subjects=labels)
    for c in result.comparisons:
        assert c.clusters == () and not c.tested.any() and np.isnan(c.t).all()
    assert all(s.dominant is None and s.tied == () for s in result.summaries)
    unrelated = phase_dominance(_synthetic_trials(rng, bump=0.0)[0], [0.0, 0.5, 1.0])
    assert all(not c.significant for c in unrelated.comparisons)


def test_zero_variance_nodes_are_left_untested(rng):
    trials, labels = _synthetic_trials(rng, repeats=1)
    for t in trials:  # Y equals X over the first half of the trial
        half = len(t["X"]) // 2
        t["Y"][: half + 1] = t["X"][: half + 1]
        t["X"][:2] = t["Y"][:2] = (5.0, -5.0)  # same trial range: the same normalisation
    result = phase_dominance(trials, [0.0, 0.5, 1.0], subjects=labels)
    first, second = result.comparisons
    assert not first.tested.any() and first.clusters == ()
    assert second.tested[1:].all() and not second.tested[0]


def test_phase_boundaries_as_frames_and_schedule(rng):
    trials, _ = _synthetic_trials(rng, repeats=1)
    frames = [[0, (len(t["X"]) - 1) // 2, len(t["X"]) - 1] for t in trials]
    by_frames = phase_dominance(trials, frames, phase_names=["reach", "back"])
    assert by_frames.phases == ("reach", "back")
    odd = [i for i, t in enumerate(trials) if len(t["X"]) % 2 == 1]
    fractions = phase_dominance([trials[i] for i in odd], [0.0, 0.5, 1.0])
    np.testing.assert_allclose(fractions.curves["X"], by_frames.curves["X"][odd], atol=1e-12)
    schedule = Schedule(
        "test", "", None, (Phase("go", "LM", 0.0, 0.5), Phase("return", "AVR", 0.5, 1.0))
    )
    with_schedule = phase_dominance(trials, schedule)
    assert with_schedule.phases == ("go", "return")
    with pytest.raises(ScheduleError, match="0 to 1"):
        phase_dominance(trials, [0.1, 1.0])
    with pytest.raises(ScheduleError, match="boundary frames"):
        phase_dominance(trials, [[0, 10, 20]] * len(trials))
    with pytest.raises(CriterionError, match="2 subjects"):
        phase_dominance(trials, [0.0, 1.0], subjects=["one"] * len(trials))


def test_criterion_series_direction_from_finite_differences(model, rng):
    q_a, q_b = Q_NATURAL, Q_NATURAL + np.deg2rad([0, 5, 10, -20, 15, 10, -30, 20, 10, 5])
    s = np.linspace(0.0, 1.0, 40) ** 2
    q = np.concatenate([np.repeat(q_a[None], 3, axis=0), q_a + s[:, None] * (q_b - q_a)])
    rate = 100.0
    series = criterion_series(model, q, payload="cup", rate=rate)
    assert tuple(series.values) == tuple(CRITERIA) and series.payload == 0.02
    hand = model.hand_pose(q)
    for i in (10, 25):
        linear = (hand[i + 1, :3, 3] - hand[i - 1, :3, 3]) / 2.0 * rate
        turn = Rotation.from_matrix(hand[i + 1, :3, :3] @ hand[i - 1, :3, :3].T)
        angular = turn.as_rotvec() / 2.0 * rate
        np.testing.assert_allclose(series.linear_velocity[i], linear, rtol=1e-12)
        np.testing.assert_allclose(series.angular_velocity[i], angular, rtol=1e-9)
        context = CriterionContext(direction=np.concatenate([linear, angular]), payload=0.02)
        for name, criterion in CRITERIA.items():
            assert series.values[name][i] == pytest.approx(
                criterion.value(model, q[i], context), rel=1e-9
            )
    for criterion in (LVR, AVR, LMA):  # frame 1: neighbours identical, no motion
        assert series.values[criterion.name][1] == 0.0
    assert series.values["LM"][1] > 0.0


def test_importing_the_analysis_loads_neither_spm1d_nor_matplotlib():
    code = (
        "import sys, rhubm_qp, rhubm_qp.evaluate.analysis; "
        "print(sorted(m for m in ('spm1d', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
