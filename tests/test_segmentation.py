"""Phases from the motion: the per-task rules on synthetic hand paths with known phases, the
fallback, the schedule that carries per-trial phases, and every shipped drink trial."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import require_data

from rhubm_qp.exceptions import ScheduleError
from rhubm_qp.ik.phases import (
    RULES,
    Schedule,
    Segmentation,
    hand_kinematics,
    load_schedule,
    schedule_for_trial,
    segment,
)
from rhubm_qp.ik.phases.segmentation import fallback_segmentation

RATE = 100.0
DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "ue_adl"


def _min_jerk(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    tau = np.linspace(0.0, 1.0, n)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return a + s[:, None] * (b - a)


def _path(start, legs):
    """Positions (N, 3) of minimum-jerk legs ``(target, seconds)`` (target None: a pause) and
    the first frame of each leg."""
    here = np.asarray(start, float)
    chunks, starts, frame = [], [], 0
    for target, seconds in legs:
        n = round(seconds * RATE)
        starts.append(frame)
        if target is None:
            chunks.append(np.repeat(here[None], n, axis=0))
        else:
            chunks.append(_min_jerk(here, np.asarray(target, float), n))
            here = np.asarray(target, float)
        frame += n
    return np.vstack(chunks), starts


def _time(n: int) -> np.ndarray:
    return np.arange(n) / RATE


START, CUP, MOUTH = (0.0, 0.0, 0.0), (0.28, 0.02, 0.05), (0.05, 0.42, -0.15)


def _drink_path():
    return _path(
        START,
        [
            (None, 0.6),  # 0 rest
            (CUP, 0.8),  # 1 reach
            (None, 0.3),  # 2 grasp
            (MOUTH, 1.0),  # 3 forward transport
            ((0.06, 0.42, -0.15), 0.5),  # 4 tilt (1 cm) ...
            (MOUTH, 0.5),  # 5 ... and back: the drink
            (CUP, 1.0),  # 6 back transport
            (None, 0.3),  # 7 release
            (START, 0.8),  # 8 return
            (None, 0.6),  # 9 rest
        ],
    )


def test_drink_rule_finds_the_phases_of_a_known_drink():
    pos, legs = _drink_path()
    seg = segment("drink", pos, _time(len(pos)))
    assert not seg.fallback, seg.reason
    assert seg.phases == ("reach", "forward_transport", "drink", "back_transport", "return")
    grasp, at_mouth, leaves, release = seg.boundaries
    tol = 4  # frames: the 6 Hz low-pass spreads the pauses' edges a little
    assert legs[2] - tol <= grasp <= legs[3] + tol  # in the grasp pause
    assert legs[7] - tol <= release <= legs[8] + tol  # in the release pause
    # at the mouth: within 10 % of the start-mouth distance of the top, i.e. late in the
    # transport (a minimum-jerk leg covers its last 10 % of this leg in its last ~30 %)
    assert legs[3] + 0.5 * (legs[4] - legs[3]) < at_mouth <= legs[4]
    assert legs[6] <= leaves < legs[6] + 0.5 * (legs[7] - legs[6])
    # onset and offset at 2 % of the reach's and the return's peak speed
    assert legs[1] <= seg.onset <= legs[1] + 0.15 * (legs[2] - legs[1])
    assert legs[9] - 0.15 * (legs[9] - legs[8]) <= seg.offset <= legs[9] + tol
    assert seg.starts[0] == 0 and seg.n_frames == len(pos)


def test_comb_rule_finds_forehead_and_neck():
    forehead, top, neck = (0.05, 0.55, -0.10), (-0.05, 0.66, -0.08), (-0.22, 0.45, -0.05)
    pos, legs = _path(
        START,
        [
            (None, 0.5),
            (forehead, 0.7),  # 1 to the head, fast
            (None, 0.15),  # 2 palm on the forehead
            (top, 0.6),  # 3 over the top of the head
            (neck, 0.7),  # 4 down to the neck
            (None, 0.2),  # 5 at the neck
            (START, 0.8),  # 6 return
            (None, 0.5),
        ],
    )
    seg = segment("comb_hair", pos, _time(len(pos)))
    assert not seg.fallback, seg.reason
    assert seg.phases == ("to_head", "comb", "return")
    b_forehead, b_neck = seg.boundaries
    assert legs[2] - 4 <= b_forehead <= legs[3] + 4
    assert legs[5] - 4 <= b_neck <= legs[6] + 4
    assert legs[1] <= seg.onset < legs[2] and legs[6] < seg.offset <= legs[7] + 4


@pytest.mark.parametrize("task", ["reach_across", "forward_reach"])
def test_reach_rules_split_at_the_peak_speed(task):
    pos, legs = _path(START, [(None, 0.7), ((0.35, 0.05, -0.25), 1.0), (None, 1.5)])
    seg = segment(task, pos, _time(len(pos)))
    assert not seg.fallback and seg.phases == ("acceleration", "deceleration")
    (peak,) = seg.boundaries
    assert abs(peak - (legs[1] + 50)) <= 2  # a minimum-jerk leg peaks at its middle
    assert legs[1] <= seg.onset <= legs[1] + 15 and legs[2] - 15 <= seg.offset <= legs[2] + 4


def test_a_trial_the_rule_cannot_read_falls_back_flagged():
    pos, _ = _path(START, [(None, 0.5), ((0.35, 0.05, -0.25), 1.0), (None, 0.5)])
    seg = segment("drink", pos, _time(len(pos)))  # a reach: the hand never rises to the mouth
    n = len(pos)
    assert seg.fallback and "rises only" in seg.reason
    assert seg.starts == tuple(int(np.floor(k / 5 * n + 0.5)) for k in range(5))
    assert (seg.onset, seg.offset) == (0, n - 1)
    given = segment("drink", pos, _time(n), fallback_fractions=[0, 0.1, 0.2, 0.3, 0.4, 1.0])
    assert given.fallback and given.starts == (0, 20, 40, 60, 80)
    still = segment("reach_across", np.zeros((200, 3)), _time(200))
    assert still.fallback  # no movement at all


def test_bad_input_is_a_schedule_error():
    with pytest.raises(ScheduleError, match="unknown segmentation rule"):
        segment("gardening", np.zeros((50, 3)), _time(50))
    with pytest.raises(ScheduleError, match="positions"):
        hand_kinematics(np.zeros((50, 2)), _time(50))
    with pytest.raises(ScheduleError, match="increasing"):
        hand_kinematics(np.zeros((50, 3)), np.zeros(50))
    with pytest.raises(ScheduleError, match="do not fit"):
        Segmentation("drink", ("a", "b"), (0, 10), 10, 0, 9)
    with pytest.raises(ScheduleError, match="cannot hold"):
        fallback_segmentation("drink", RULES["drink"].phase_names, 4, "short")


def test_gaps_are_bridged_before_filtering():
    pos, _ = _drink_path()
    holed = pos.copy()
    holed[300:305] = np.nan
    a, b = segment("drink", pos, _time(len(pos))), segment("drink", holed, _time(len(pos)))
    assert not b.fallback and np.max(np.abs(np.subtract(a.starts, b.starts))) <= 2


def test_a_schedule_with_a_rule_carries_each_trials_phases(tmp_path):
    pos, _ = _drink_path()
    names = RULES["drink"].phase_names
    text = 'name = "drink"\npayload = "cup"\nsegmentation = "drink"\n'
    for i, name in enumerate(names):
        text += (
            f'[[phases]]\nname = "{name}"\nstart = {i / 5}\nend = {(i + 1) / 5}\n'
            f'criterion = "{"LM" if i % 2 else "AVR"}"\n'
        )
    path = tmp_path / "drink.toml"
    path.write_text(text)
    schedule = load_schedule(path)
    assert isinstance(schedule, Schedule) and schedule.segmentation == "drink"
    tracked, seg = schedule_for_trial(schedule, pos, _time(len(pos)))
    assert seg is not None and not seg.fallback
    assert tracked.units == "frame" and tracked.segmentation is None  # nothing left to find
    table = tracked.phase_at(len(pos))
    assert [b[0] for b in table.bounds] == list(seg.starts)
    assert table.criteria[seg.boundaries[0]] == "LM"  # forward transport
    plain, none = schedule_for_trial(load_schedule("drink"), pos, _time(len(pos)))
    assert none is None and plain.units == "fraction"
    # a rule whose phases the file does not name is refused at the file
    path.write_text(text.replace('name = "reach"', 'name = "P1"'))
    with pytest.raises(ScheduleError, match="finds the phases"):
        load_schedule(path)
    path.write_text(text.replace('segmentation = "drink"', 'segmentation = "juggling"'))
    with pytest.raises(ScheduleError, match="segmentation"):
        load_schedule(path)


@pytest.mark.slow
def test_every_shipped_drink_trial_gets_its_phases():
    from rhubm_qp.evaluate.analysis.trial_phases import collect_phase_trials

    trials = collect_phase_trials(require_data(DATA), tasks=["drink"])
    assert len(trials) == 16 and all(t.ok for t in trials)
    for t in trials:
        seg = t.segmentation
        assert seg is not None and not seg.fallback, (t.key, seg and seg.reason)
        edges = [seg.onset, *seg.boundaries, seg.offset]
        assert np.all(np.diff(t.time[edges]) >= 0.1), (t.key, edges)  # every phase >= 0.1 s
        top = int(np.argmax(t.height))
        assert seg.boundaries[1] <= top < seg.boundaries[2]  # the drink holds the highest point
        assert t.height[top] > 0.2  # the mouth is well above the table
        assert all(v.shape == (seg.offset - seg.onset + 1,) for v in t.criteria.values())
