"""Chapter 5 with three criteria and both dominance rules, ties, the SPM threshold against
spm1d, and the learned schedule's TOML round trip."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from rhubm_qp.evaluate.analysis import phase_dominance
from rhubm_qp.evaluate.analysis._spm import critical_threshold
from rhubm_qp.evaluate.analysis.schedule_learning import (
    DominanceSettings,
    learned_schedule,
    task_dominance,
)
from rhubm_qp.evaluate.analysis.trial_phases import PhaseTrial
from rhubm_qp.ik.phases import (
    RULES,
    Phase,
    Schedule,
    Segmentation,
    available_schedules,
    load_schedule,
    schedule_toml,
    write_schedule,
)

N = 301  # frames; phases P1 0-100, P2 100-200, P3 200-300


def _bump(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    inside = (v >= lo) & (v <= hi)
    return np.where(inside, np.sin(np.pi * (v - lo) / (hi - lo)) ** 2, 0.0)


def _three_criteria(rng: np.random.Generator, subjects: int = 8):
    """A, B, C per subject (no normalisation):

    P1: A 0.9 > B 0.6 > C 0.3 throughout.
    P2: A == B (exactly) 0.8 > C 0.3: A and B tie.
    P3: A 0.5; B dips by 0.3 in the first half, C in the second half: A beats each other
        criterion in half the phase, never both at once.
    """
    u = np.arange(N) / 100.0  # phase P1 is 0..1, P2 1..2, P3 2..3
    trials = []
    for _ in range(subjects):
        noise = [gaussian_filter1d(rng.normal(size=N), 5) * 0.03 for _ in range(3)]
        a = np.where(u <= 1.0, 0.9, np.where(u <= 2.0, 0.8, 0.5)) + noise[0]
        b = np.where(u <= 1.0, 0.6, 0.8) + noise[1]
        c = np.full(N, 0.3) + noise[2]
        p3 = u >= 2.0
        b[p3] = 0.5 - 0.3 * _bump(u[p3] - 2.0, 0.0, 0.5) + noise[1][p3]
        c[p3] = 0.5 - 0.3 * _bump(u[p3] - 2.0, 0.5, 1.0) + noise[2][p3]
        p2 = (u >= 1.0) & (u <= 2.0)
        b[p2] = a[p2]  # identical: the difference has no variance, nothing to test
        trials.append({"A": a, "B": b, "C": c})
    return trials


@pytest.fixture(scope="module")
def results():
    trials = _three_criteria(np.random.default_rng(7))
    frames = [[0, 100, 200, 300]] * len(trials)
    return {
        rule: phase_dominance(trials, frames, normalisation="none", rule=rule)
        for rule in ("all_others", "mean_pairwise")
    }


def test_a_criterion_above_both_others_dominates_by_either_rule(results):
    for result in results.values():
        assert len(result.comparisons) == 3 * 3  # three pairs in three phases
        p1 = result.summaries[0]
        assert p1.dominant == "A" and p1.tied == ()
        assert p1.scores["C"] == 0.0  # below both others everywhere
    assert results["all_others"].summaries[0].score > 0.9
    assert results["all_others"].summaries[0].scores["B"] == 0.0  # above C, not above A
    mean_pairwise = results["mean_pairwise"].summaries[0]
    assert mean_pairwise.score > 0.9
    # B: 0 against A, about 1 against C
    assert mean_pairwise.scores["B"] == pytest.approx(
        results["mean_pairwise"].comparison("P1", "B", "C").fraction_higher("B") / 2.0
    )
    assert 0.4 < mean_pairwise.scores["B"] <= 0.5


def test_a_tie_leaves_the_phase_without_a_dominant_criterion(results):
    p2_all = results["all_others"].summaries[1]
    assert p2_all.dominant is None and p2_all.tied == ()  # nobody above both others
    assert not results["all_others"].comparison("P2", "A", "B").tested.any()
    p2_mean = results["mean_pairwise"].summaries[1]
    assert p2_mean.dominant is None and p2_mean.tied == ("A", "B")
    assert p2_mean.scores["A"] == p2_mean.scores["B"] > 0.4 and p2_mean.scores["C"] == 0.0
    row = results["mean_pairwise"].table()[2]
    assert row[0] == "P2" and row[1] == "tie: A, B"


def test_the_rules_differ_when_no_criterion_beats_all_others_at_once(results):
    p3_all, p3_mean = results["all_others"].summaries[2], results["mean_pairwise"].summaries[2]
    assert p3_all.dominant is None and p3_all.scores["A"] == 0.0
    assert p3_all.regions["A"] == ()  # A > B and A > C never overlap
    assert p3_mean.dominant == "A"
    ab = results["mean_pairwise"].comparison("P3", "A", "B").fraction_higher("A")
    ac = results["mean_pairwise"].comparison("P3", "A", "C").fraction_higher("A")
    assert 0.15 < ab < 0.5 and 0.15 < ac < 0.5  # each in its own half
    assert p3_mean.score == pytest.approx((ab + ac) / 2.0)
    assert p3_mean.scores["B"] < p3_mean.score and p3_mean.scores["C"] < p3_mean.score


def test_the_fast_threshold_is_spm1ds():
    import spm1d

    for df, resels in [(7, (1, 10.0)), (5, (1, 3.5)), (12, (1, 40.0)), (7, (2, 8.0))]:
        for a in (0.025, 0.005):
            ours = critical_threshold(a, df, resels, 101)
            theirs = float(spm1d.rft1d.t.isf_resels(a, df, resels, withBonf=True, nNodes=101))
            assert ours == pytest.approx(theirs, abs=1e-7), (df, resels, a)


def _phase_trial(participant: str, number: int, rng: np.random.Generator) -> PhaseTrial:
    n = 240
    starts = (0, 50, 100, 140, 190)
    seg = Segmentation("drink", RULES["drink"].phase_names, starts, n, 10, 230)
    m = seg.offset - seg.onset + 1
    t = np.linspace(0.0, 1.0, m)
    lm = np.cos(2 * np.pi * t) + gaussian_filter1d(rng.normal(size=m), 4) * 0.1
    avr = -np.cos(2 * np.pi * t) + gaussian_filter1d(rng.normal(size=m), 4) * 0.1
    gl = 0.3 + gaussian_filter1d(rng.normal(size=m), 4) * 0.1
    return PhaseTrial(
        participant,
        "drink",
        number,
        segmentation=seg,
        time=np.arange(n) / 100.0,
        criteria={"LM": lm, "AVR": avr, "GL": gl},
        payload=0.02,
    )


def test_learned_schedule_round_trips_through_toml(tmp_path):
    rng = np.random.default_rng(3)
    trials = [_phase_trial(f"P{p}", k, rng) for p in range(6) for k in (1, 2)]
    fallen = PhaseTrial(
        "P9",
        "drink",
        1,
        segmentation=Segmentation(
            "drink", RULES["drink"].phase_names, (0, 48, 96, 144, 192), 240, 0, 239, True, "test"
        ),
        criteria=trials[0].criteria,
    )
    settings = DominanceSettings(rule="mean_pairwise", criteria=("LM", "AVR", "GL"))
    result = task_dominance([*trials, fallen], "drink", settings=settings)
    assert result.participants == tuple(f"P{p}" for p in range(6))
    assert [t.key for t in result.left_out] == [fallen.key]
    # LM is high at both ends of the movement, AVR in its middle (reach / drink / return)
    dominant = result.dominance.dominant
    assert dominant["reach"] == "LM" and dominant["drink"] == "AVR" and dominant["return"] == "LM"
    schedule = learned_schedule(result)
    assert schedule.segmentation == "drink" and schedule.payload == "cup"
    assert schedule.phases[0].start == 0.0 and schedule.phases[-1].end == 1.0
    starts = [p.start for p in schedule.phases]
    np.testing.assert_allclose(starts, np.array((0, 50, 100, 140, 190)) / 240, atol=1e-6)
    assert schedule.analysis["participants"] == list(result.participants)
    path = write_schedule(schedule, tmp_path / "drink.toml", comments=["a comment"])
    again = load_schedule(path)
    assert again.phases == schedule.phases and again.payload == schedule.payload
    assert again.segmentation == "drink" and again.criteria == schedule.criteria
    assert again.analysis == schedule.analysis  # nested tables, lists, floats, booleans
    assert path.read_text().startswith("# a comment\n")


@pytest.mark.parametrize("name", available_schedules())
def test_every_shipped_schedule_round_trips(name, tmp_path):
    schedule = load_schedule(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(schedule_toml(schedule))
    again = load_schedule(path)
    assert again.phases == schedule.phases and again.payload == schedule.payload
    assert again.name == schedule.name and again.description == schedule.description


def test_frame_schedules_and_odd_strings_round_trip(tmp_path):
    schedule = Schedule(
        'odd "name" \\ ünïcode',
        "line one\nline two",
        1.25,
        (Phase("a", "GL", start_frame=0, end_frame=30), Phase("b", None, start_frame=30)),
        units="frame",
    )
    path = write_schedule(schedule, tmp_path / "x.toml")
    again = load_schedule(path)
    assert again.name == schedule.name and again.description == schedule.description
    assert again.phases == schedule.phases and again.payload_kg == 1.25


def test_two_criteria_above_all_others_in_mirrored_halves_tie(rng):
    """A leads in the first part of the phase, B (A mirrored in time) in the last: both are
    above all others over the same length, so neither dominates, by either rule."""
    v = np.linspace(0.0, 1.0, 201)
    trials = []
    for _ in range(8):
        noise = gaussian_filter1d(rng.normal(size=v.size), 5) * 0.03
        c_noise = gaussian_filter1d(rng.normal(size=v.size), 5) * 0.03
        a = 0.4 + 0.4 * _bump(v, 0.0, 0.45) + noise
        c = 0.2 + 0.5 * (c_noise + c_noise[::-1])
        trials.append({"A": a, "B": a[::-1].copy(), "C": c})
    for rule in ("all_others", "mean_pairwise"):
        result = phase_dominance(trials, [0.0, 1.0], normalisation="none", rule=rule)
        (summary,) = result.summaries
        assert summary.dominant is None and summary.tied == ("A", "B"), rule
        assert summary.scores["A"] == pytest.approx(summary.scores["B"], abs=1e-9)
        assert summary.scores["A"] > 0.1 and summary.scores["C"] < summary.scores["A"]
        assert summary.regions["A"] and summary.regions["B"]
