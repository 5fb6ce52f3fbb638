"""Phase schedules as data (dissertation 6.2): shipped files, frame mapping, bad files."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from rhubm_qp.criteria import CRITERIA, PAYLOADS
from rhubm_qp.exceptions import ScheduleError
from rhubm_qp.ik.phases import Schedule, available_schedules, load_schedule

SHIPPED = {
    "brushing_hair",
    "drinking",
    "higher_cabinet",
    "jug_to_shelf",
    "jug_to_shelf_lma",
    "reach_across",
    "comb_hair",
    "drink",
    "forward_reach",
}

# The dominant criteria per phase that sections 6.2.1-6.2.4 state (and 5.4 for the LMA file).
DISSERTATION = {
    "brushing_hair": (("LM", "AVR", "AVR", "LM", "LM"), 0.02),
    "drinking": (("LM", "AVR", "AVR", "LM", "LM"), 0.02),
    "higher_cabinet": (("LM", "LVR", "LM", "LVR"), 0.0),
    "jug_to_shelf": (("LM", "LVR", "LM", "LVR"), 3.79),
    "jug_to_shelf_lma": (("LM", "LMA", "LMA", "LM"), 3.79),
    "drink": (("LM", "AVR", "AVR", "LM", "LM"), 0.02),
}


def test_shipped_schedules_load() -> None:
    assert SHIPPED <= set(available_schedules())
    for name in available_schedules():
        schedule = load_schedule(name)
        assert schedule.name == name and schedule.description
        assert schedule.units == "fraction"
        assert all(c is None or c in CRITERIA for c in schedule.criteria)
        assert schedule.payload is None or schedule.payload in PAYLOADS


@pytest.mark.parametrize("name", sorted(DISSERTATION))
def test_dissertation_criteria_and_payloads(name: str) -> None:
    criteria, payload = DISSERTATION[name]
    schedule = load_schedule(name)
    assert schedule.criteria == criteria
    assert schedule.payload_kg == pytest.approx(payload)
    assert [p.name for p in schedule.phases] == [f"P{i + 1}" for i in range(len(criteria))]
    fractions = np.diff([p.start for p in schedule.phases] + [1.0])
    np.testing.assert_allclose(fractions, 1.0 / len(criteria))  # equal fractions


@pytest.mark.parametrize("n_frames", [1, 2, 3, 7, 100, 1001])
def test_phases_cover_every_frame(n_frames: int) -> None:
    for name in available_schedules():
        schedule = load_schedule(name)
        table = schedule.phase_at(n_frames)
        assert len(table.names) == len(table.criteria) == table.index.size == n_frames
        assert np.all(np.diff(table.index) >= 0)  # in order, each frame once
        assert table.bounds[0][0] == 0 and table.bounds[-1][1] == n_frames
        for (_, end), (start, _) in itertools.pairwise(table.bounds):
            assert end == start
        for i, (start, end) in enumerate(table.bounds):
            assert all(table.names[k] == schedule.phases[i].name for k in range(start, end))


def test_equal_fractions_split_evenly() -> None:
    table = load_schedule("drinking").phase_at(100)
    assert [end - start for start, end in table.bounds] == [20] * 5
    assert table.criteria[0] == "LM" and table.criteria[30] == "AVR" and table.criteria[99] == "LM"


def test_with_frames_and_frame_files(tmp_path: Path) -> None:
    schedule = load_schedule("higher_cabinet").with_frames([0, 10, 40, 45])
    table = schedule.phase_at(60)
    assert table.bounds == ((0, 10), (10, 40), (40, 45), (45, 60))
    with pytest.raises(ScheduleError, match="strictly increasing"):
        load_schedule("higher_cabinet").with_frames([0, 10, 10, 20])
    with pytest.raises(ScheduleError, match="do not fit"):
        schedule.phase_at(45)
    path = tmp_path / "trial.toml"
    path.write_text(
        'name = "trial"\npayload = 0.5\n'
        '[[phases]]\nname = "a"\nstart_frame = 0\nend_frame = 30\ncriterion = "gl"\n'
        '[[phases]]\nname = "b"\nstart_frame = 30\nend_frame = 50\ncriterion = "none"\n'
    )
    trial = load_schedule(path)
    assert trial.units == "frame" and trial.criteria == ("GL", None) and trial.payload_kg == 0.5
    assert trial.phase_at(50).bounds == ((0, 30), (30, 50))
    with pytest.raises(ScheduleError, match="do not fit"):
        trial.phase_at(60)
    assert load_schedule(trial) is trial


GOOD_PHASE = '[[phases]]\nname = "P1"\nstart = 0.0\nend = 1.0\ncriterion = "LM"\n'


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("name = 'x'\n", "phases"),
        (GOOD_PHASE, "name"),
        ("name = 'x'\nphases = []\n", "phases"),
        ("name = 'x'\ncolour = 'red'\n" + GOOD_PHASE, "colour"),
        ("name = 'x'\npayload = 'anvil'\n" + GOOD_PHASE, "payload"),
        ("name = 'x'\npayload = -1.0\n" + GOOD_PHASE, "payload"),
        ("name = 'x'\n" + GOOD_PHASE.replace('"LM"', '"XYZ"'), "phases[0].criterion"),
        ("name = 'x'\n" + GOOD_PHASE.replace('criterion = "LM"\n', ""), "phases[0].criterion"),
        ("name = 'x'\n" + GOOD_PHASE.replace("criterion", "critrion"), "phases[0].critrion"),
        ("name = 'x'\n" + GOOD_PHASE.replace("end = 1.0", "end = 0.8"), "phases[0].end"),
        ("name = 'x'\n" + GOOD_PHASE.replace("start = 0.0", "start = 0.1"), "phases[0].start"),
        ("name = 'x'\n" + GOOD_PHASE.replace("end = 1.0", "end = 1.5"), "phases[0].end"),
        ("name = 'x'\n" + GOOD_PHASE.replace("end = 1.0", "end = 'all'"), "phases[0].end"),
        (
            "name = 'x'\n"
            + GOOD_PHASE.replace("end = 1.0", "end = 0.5")
            + GOOD_PHASE.replace("P1", "P2").replace("start = 0.0", "start = 0.6"),
            "phases[1].start",
        ),
        (
            "name = 'x'\n"
            + GOOD_PHASE.replace("end = 1.0", "end = 0.5")
            + GOOD_PHASE.replace("start = 0.0", "start = 0.5"),
            "phases",
        ),
        (
            "name = 'x'\n"
            + GOOD_PHASE.replace("end = 1.0", "end = 0.5")
            + '[[phases]]\nname = "P2"\nstart_frame = 5\ncriterion = "LM"\n',
            "phases",
        ),
        (
            "name = 'x'\n[[phases]]\nname = 'a'\nstart_frame = 2\ncriterion = 'LM'\n",
            "phases[0].start_frame",
        ),
        (
            "name = 'x'\n[[phases]]\nname = 'a'\nstart_frame = -1\ncriterion = 'LM'\n",
            "phases[0].start_frame",
        ),
        ("name = 'x'\nphases = [ { name = 'a'", "not valid TOML"),
    ],
)
def test_malformed_files_name_the_file_and_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScheduleError) as info:
        load_schedule(path)
    message = str(info.value)
    assert str(path) in message and key in message, message


def test_unknown_name_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScheduleError, match=r"unknown schedule.*drinking"):
        load_schedule("gardening")
    with pytest.raises(ScheduleError, match="cannot read"):
        load_schedule(tmp_path / "missing.toml")
    with pytest.raises(ScheduleError, match="n_frames"):
        load_schedule("drinking").phase_at(0)


def test_schedule_is_a_frozen_value() -> None:
    schedule = load_schedule("drinking")
    assert isinstance(schedule, Schedule)
    with pytest.raises(AttributeError):
        schedule.name = "other"  # type: ignore[misc]
