"""The chapter-4 and chapter-5 analyses' smaller parts against answers worked out by hand:
interval arithmetic of SPM clusters, the goal orientation, which participants a dominance
analysis learns from, the extrema survey's counts and percentiles, and the payload in GL."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from rhubm_qp.evaluate.analysis._intervals import intersect, length, union
from rhubm_qp.evaluate.analysis.normalisation import prepare_series
from rhubm_qp.evaluate.analysis.schedule_learning import DominanceSettings, task_dominance
from rhubm_qp.evaluate.analysis.self_motion_survey import FramePath, summarise
from rhubm_qp.evaluate.analysis.trial_phases import PhaseTrial
from rhubm_qp.ik.phases import RULES, Segmentation


def test_interval_union_intersection_and_length():
    assert union([(30.0, 40.0), (0.0, 10.0), (5.0, 20.0)]) == [(0.0, 20.0), (30.0, 40.0)]
    assert union([(0.0, 10.0), (10.0, 15.0)]) == [(0.0, 15.0)]  # touching clusters merge
    x = [(0.0, 20.0), (30.0, 40.0), (60.0, 90.0)]
    y = [(10.0, 35.0), (38.0, 65.0), (70.0, 75.0), (80.0, 100.0)]
    both = [(10.0, 20.0), (30.0, 35.0), (38.0, 40.0), (60.0, 65.0), (70.0, 75.0), (80.0, 90.0)]
    assert intersect(x, y) == both
    assert intersect(y, x) == both
    assert length(both) == pytest.approx(10 + 5 + 2 + 5 + 5 + 10)
    assert intersect(x, []) == [] and intersect([(0.0, 1.0)], [(2.0, 3.0)]) == []


def test_goal_orientation_flips_only_the_minimised_criterion():
    f = np.array([2.0, 4.0, 3.0, 6.0])
    normalised = (f - 2.0) / 4.0  # min-max by hand
    np.testing.assert_allclose(prepare_series("LM", f, "trial", "value"), normalised)
    np.testing.assert_allclose(prepare_series("LM", f, "trial", "goal"), normalised)  # maximised
    np.testing.assert_allclose(prepare_series("GL", f, "trial", "goal"), 1.0 - normalised)
    np.testing.assert_allclose(prepare_series("GL", f, "none", "value"), f)


def _drink(participant: str, number: int, rng: np.random.Generator, lead: str) -> PhaseTrial:
    """A drink trial whose criterion ``lead`` is high at the movement's ends, AVR in its middle."""
    n = 240
    starts = (0, 50, 100, 140, 190)
    seg = Segmentation("drink", RULES["drink"].phase_names, starts, n, 10, 230)
    m = seg.offset - seg.onset + 1
    t = np.linspace(0.0, 1.0, m)
    ends = np.cos(2 * np.pi * t)
    criteria = {
        "LM": 0.3 + gaussian_filter1d(rng.normal(size=m), 4) * 0.1,
        "AVR": -ends + gaussian_filter1d(rng.normal(size=m), 4) * 0.1,
        "GL": 0.3 + gaussian_filter1d(rng.normal(size=m), 4) * 0.1,
    }
    criteria[lead] = ends + gaussian_filter1d(rng.normal(size=m), 4) * 0.1
    return PhaseTrial(
        participant,
        "drink",
        number,
        segmentation=seg,
        time=np.arange(n) / 100.0,
        criteria=criteria,
        payload=0.02,
    )


def test_task_dominance_uses_only_the_given_participants():
    """Six participants lead with LM at the ends of the movement; a seventh, with GL there, is
    held out: the analysis of the six alone finds LM, with the seventh's trials nowhere."""
    rng = np.random.default_rng(5)
    trials = [_drink(f"P{p}", k, rng, "LM") for p in range(6) for k in (1, 2)]
    held_out = [_drink("X", k, rng, "GL") for k in (1, 2)]
    settings = DominanceSettings(rule="mean_pairwise", criteria=("LM", "AVR", "GL"))
    training = [f"P{p}" for p in range(6)]
    result = task_dominance([*trials, *held_out], "drink", participants=training, settings=settings)
    assert result.participants == tuple(training)
    assert all(t.participant != "X" for t in result.trials)
    assert result.dominance.subjects == tuple(training)
    assert result.dominance.dominant["reach"] == "LM"
    everyone = task_dominance([*trials, *held_out], "drink", settings=settings)
    assert "X" in everyone.participants  # without the filter it would be there


def _path(values: list[float], n_index: int) -> FramePath:
    distance = 0.05 * (np.arange(len(values)) - n_index)
    return FramePath("P01", "drink", 1, 0, distance, {"LM": np.array(values, float)})


def test_extrema_survey_counts_and_percentiles():
    """Three paths of five configurations with N in the middle: a maximum at N, a minimum at N,
    and a slope; percentile = configurations below N / (K - 1); the baseline counts the other
    interior configurations only (indices 1 and 3)."""
    paths = [
        _path([1.0, 2.0, 5.0, 3.0, 4.0], 2),  # N a local max; index 3 a local min
        _path([5.0, 4.0, 1.0, 2.0, 3.0], 2),  # N a local min (and the path's lowest)
        _path([1.0, 2.0, 3.0, 4.0, 5.0], 2),  # a slope: no extremum anywhere
        _path([1.0, 2.0, 3.0], 0),  # N at the path's end: not usable
    ]
    assert [p.percentile("LM") for p in paths[:3]] == [1.0, 0.0, 0.5]
    (lm,) = summarise(paths, criteria=("LM",))
    assert lm.frames == 3
    assert lm.at_max == pytest.approx(1 / 3) and lm.at_min == pytest.approx(1 / 3)
    # other interior configurations: (2, 3) of path 1 -> index 3 a min; path 2: none; path 3:
    # none -> 6 configurations, 0 maxima, 1 minimum
    assert lm.baseline_max == 0.0 and lm.baseline_min == pytest.approx(1 / 6)
    assert lm.mean_percentile == pytest.approx(0.5)


def test_phase_trial_carries_the_tasks_payload_into_gl():
    """The chapter-5 GL of a drink holds the cup (Table 3.3: 0.02 kg), its payload."""
    from rhubm_qp.criteria import GL, CriterionContext
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.sample import sample_folder
    from rhubm_qp.evaluate.analysis.trial_phases import phase_trial

    trial = open_dataset(sample_folder()).load("ADL003", "drink", 1)
    found = phase_trial(trial)
    assert found.payload == pytest.approx(0.02)
    window = slice(found.segmentation.onset, found.segmentation.offset + 1)
    q = trial.q[window]
    with_cup = GL.value(trial.model, q, CriterionContext(payload=0.02))
    without = GL.value(trial.model, q, CriterionContext(payload=0.0))
    np.testing.assert_allclose(found.criteria["GL"], with_cup, rtol=1e-12)
    assert np.abs(with_cup - without).max() > 1e-3  # the cup's torque shows
