"""Both arms in one report, against answers computed here by hand (:mod:`known_answers`).

The data set of :mod:`known_answers` (right arms) plus left-arm trials of the same people, so
that every per-arm number a user reads follows in closed form: ``rms.csv``'s ``side`` rows,
:meth:`Evaluation.table` per arm and pooled, and the summary's per-arm tables and overview.
Edge cases on the left arm: a task with exactly two trials (the sample st.d. of two values),
and a trial whose reliable share is exactly the 80 % threshold (it counts).
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
from known_answers import (
    LEFT_OUT,
    OFFSETS,
    TRIALS,
    N,
    reliable,
    rms_of,
    sample_std,
    specs,
    table_rows,
    write_dataset,
)

from rhubm_qp.body.model import JOINT_NAMES
from rhubm_qp.evaluate import evaluate

#: (participant, task, trial) of the left arm -> (the jump at K [deg] per joint, flagged frames)
LEFT: dict[tuple[str, str, int], tuple[list[float], list[int]]] = {
    ("P01", "reach", 1): ([3, -2, 2, 4, -3, 2, 5, 1, -2, 3], []),
    # 8 of 40 frames flagged: exactly 80 % reliable, which counts
    ("P02", "reach", 1): ([-4, 5, 3, -6, 7, 4, -5, 6, 2, -3], list(range(25, 33))),
    ("P02", "lift", 1): ([1, 1, 2, 1, 3, 2, 1, 2, 2, 1], [0, 1]),
}


def _trials(side: str) -> dict[tuple[str, str, int], tuple[list[float], list[int]]]:
    if side == "L":
        return LEFT
    return {k: v for k, v in TRIALS.items() if k != LEFT_OUT}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from rhubm_qp.evaluate.report import write_report

    root = tmp_path_factory.mktemp("two_arms")
    evaluation = evaluate(write_dataset(root / "data", left=LEFT), specs())
    out = root / "out"
    write_report(evaluation, out, figures=False, animations="none")
    return evaluation, out


def test_rms_csv_has_each_arms_closed_form(report):
    evaluation, out = report
    assert evaluation.sides == ["R", "L"]
    with (out / "rms.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == (len(TRIALS) + len(LEFT)) * len(OFFSETS) * 10
    for row in rows:
        key = (row["participant"], row["task"], int(row["trial"]))
        trials = TRIALS if row["side"] == "R" else LEFT
        jump, gaps = trials[key]
        j = JOINT_NAMES.index(row["joint"])
        expected = rms_of(jump, gaps, row["method"])[j]
        assert float(row["rms_deg"]) == pytest.approx(expected, abs=5e-7), row
        counts = not (row["side"] == "R" and key == LEFT_OUT)
        assert row["included"] == str(int(counts)), row


@pytest.mark.parametrize("side", ["L", "R", None])
@pytest.mark.parametrize("task", ["reach", "lift"])
def test_tables_per_arm_and_pooled(report, side, task):
    """Per arm: over that arm's included trials; pooled (None): over both arms' together."""
    evaluation, _ = report
    sides = ["R", "L"] if side is None else [side]
    keys = [(s, k) for s in sides for k in _trials(s) if k[1] == task]
    frames = sum(np.count_nonzero(reliable(_trials(s)[k][1])) for s, k in keys)
    table = evaluation.table(task, side)
    for label in OFFSETS:
        values = np.array([rms_of(*_trials(s)[k], label) for s, k in keys])
        got = table[label]
        assert (got.trials, got.frames) == (len(keys), frames)
        np.testing.assert_allclose(got.mean, values.mean(axis=0), atol=1e-9)
        std = sample_std(values) if len(keys) > 1 else np.zeros(10)
        np.testing.assert_allclose(got.std, std, atol=1e-9)
    if (task, side) == ("reach", "L"):  # two trials: the st.d. is |a - b| / sqrt(2)
        a, b = (rms_of(*LEFT[k], "ln") for k in LEFT if k[1] == "reach")
        np.testing.assert_allclose(table["ln"].std, np.abs(a - b) / np.sqrt(2), atol=1e-9)


def test_summary_shows_each_arm_and_both(report):
    _, out = report
    text = (out / "summary.md").read_text()
    assert f"({len(TRIALS)} right arm trials, {len(LEFT)} left arm trials; 0 failed)" in text
    reach = text.split("## reach", 1)[1].split("## lift", 1)[0]
    left_keys = [k for k in LEFT if k[1] == "reach"]
    left_frames = sum(np.count_nonzero(reliable(LEFT[k][1])) for k in left_keys)
    assert f"### left arm: {len(left_keys)} trials, {left_frames} frames" in reach
    table = table_rows(reach, "### left arm")
    assert table["joint"] == [f"{label} (n={len(left_keys)})" for label in OFFSETS]
    for i, label in enumerate(OFFSETS):
        values = np.array([rms_of(*LEFT[k], label) for k in left_keys])
        mean, std = values.mean(axis=0), sample_std(values)
        for j, joint in enumerate(JOINT_NAMES):
            got_mean, _, got_std = table[joint][i].partition(" ± ")
            assert float(got_mean) == pytest.approx(mean[j], abs=0.0051), (label, joint)
            assert float(got_std) == pytest.approx(std[j], abs=0.0051), (label, joint)
    overview = text.split("## Mean RMS of the 7 arm joints [deg]", 1)[1]
    for task in ("reach", "lift"):
        for side, name in (("R", "right arm"), ("L", "left arm"), (None, "both arms")):
            sides = ["R", "L"] if side is None else [side]
            keys = [(s, k) for s in sides for k in _trials(s) if k[1] == task]
            line = next(
                row for row in overview.splitlines() if row.startswith(f"| {task} | {name} |")
            )
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert cells[2] == str(len(keys)), (task, name)
            for label, cell in zip(OFFSETS, cells[4:], strict=True):
                values = np.array([rms_of(*_trials(s)[k], label) for s, k in keys])
                arm = values.mean(axis=0)[3:].mean()
                assert float(cell) == pytest.approx(arm, abs=0.0051), (task, name, label)
    left_out = text.split("Trials left out of the means", 1)[-1].split("\n## ", 1)[0]
    assert "P02 reach #1 (L)" not in left_out


def test_a_share_of_exactly_the_threshold_counts(report):
    evaluation, _ = report
    outcome = next(
        o
        for o in evaluation.outcomes
        if (o.key.participant, o.key.number, o.key.side) == ("P02", 1, "L")
        and o.key.task == "reach"
    )
    assert np.count_nonzero(~np.asarray(outcome.measured_flags)) / N == 0.8
    assert evaluation.included(outcome)
