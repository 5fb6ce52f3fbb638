"""Every number a user reads in a report, against answers computed here by hand.

The data set and the methods of :mod:`known_answers` (a ``.mot`` folder written by the test,
with gaps at the start, in the middle and at the end, one trial with too few reliable frames,
and test-only methods whose output is known frame by frame): every RMS, mean, standard
deviation (ddof = 1), verdict, frame flag, fit row and ``.mot`` value follows in closed form.
Then a real trial with frames flagged on purpose, its marker-fit residuals recomputed, the
dissertation's printed tables and the Table 3.8 limits converted by hand. Nothing expected
here is computed by the package.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from known_answers import (
    A_DEG,
    OFFSETS,
    SUBJECTS,
    TRIALS,
    K,
    N,
    as_option,
    expected_rms,
    included,
    measured_deg,
    method_deg,
    sample_std,
    specs,
    table_rows,
    task_keys,
    valid,
    write_dataset,
)
from scipy.spatial.transform import Rotation

from rhubm_qp.body.model import JOINT_NAMES, UpperBodyModel
from rhubm_qp.body.subject import Subject
from rhubm_qp.datasets.io import write_mot
from rhubm_qp.evaluate import MethodSpec, evaluate


@dataclass(frozen=True)
class Report:
    folder: Path
    out: Path
    evaluation: object

    def rows(self, name: str) -> list[dict[str, str]]:
        with (self.out / name).open() as handle:
            return list(csv.DictReader(handle))

    @property
    def summary(self) -> str:
        return (self.out / "summary.md").read_text()


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Report:
    from rhubm_qp.evaluate.report import write_report

    root = tmp_path_factory.mktemp("known")
    folder = write_dataset(root / "data")
    evaluation = evaluate(folder, specs())
    out = root / "out"
    write_report(evaluation, out, figures=False, animations="none")
    return Report(folder, out, evaluation)


# ----------------------------------------------------------------------------- rms.csv
def test_rms_csv_is_the_closed_form_for_every_trial_method_and_joint(report):
    rows = report.rows("rms.csv")
    assert len(rows) == len(TRIALS) * len(OFFSETS) * 10  # the left-out trial is kept
    seen = set()
    for row in rows:
        key = (row["participant"], row["task"], int(row["trial"]))
        j = JOINT_NAMES.index(row["joint"])
        expected = expected_rms(key, row["method"])[j]
        assert float(row["rms_deg"]) == pytest.approx(expected, abs=2e-6), row
        assert row["side"] == "R"
        assert row["included"] == ("1" if included(key) else "0"), row
        seen.add((key, row["method"], row["joint"]))
    assert len(seen) == len(rows)


def test_a_flagged_frame_is_left_out_of_the_rms_not_turned_into_nan(report):
    # the middle gap (5 frames) and the gaps at both ends: every RMS finite, over 35 / 34 frames
    for key in (("P01", "reach", 2), ("P02", "reach", 1)):
        outcome = next(
            o
            for o in report.evaluation.outcomes
            if (o.key.participant, o.key.task, o.key.number) == key
        )
        assert outcome.scored_frames == np.count_nonzero(valid(key))
        for label in OFFSETS:
            np.testing.assert_allclose(
                outcome.method(label).rms_deg, expected_rms(key, label), atol=1e-9
            )


# ------------------------------------------------------------------ means and st.d.
def test_means_and_sample_standard_deviations_leave_out_the_unreliable_trial(report):
    for task in ("reach", "lift"):
        table = report.evaluation.table(task)
        keys = task_keys(task)
        frames = sum(np.count_nonzero(valid(k)) for k in keys)
        for label in OFFSETS:
            values = np.array([expected_rms(k, label) for k in keys])
            got = table[label]
            assert (got.trials, got.frames) == (len(keys), frames)
            np.testing.assert_allclose(got.mean, values.mean(axis=0), atol=1e-9)
            if len(keys) > 1:
                np.testing.assert_allclose(got.std, sample_std(values), atol=1e-9)
            else:
                np.testing.assert_array_equal(got.std, np.zeros(10))
    # with the left-out trial the reach means would be others
    all_reach = np.array([expected_rms(k, "ln") for k in TRIALS if k[1] == "reach"])
    assert np.abs(report.evaluation.table("reach")["ln"].mean - all_reach.mean(axis=0)).max() > 0.5


# ------------------------------------------------------------------------ summary.md
def _mean_std(cell: str) -> tuple[float, float]:
    mean, _, std = cell.partition(" ± ")
    return float(mean), float(std) if std else 0.0


def test_summary_tables_hold_the_closed_form_means_and_standard_deviations(report):
    text = report.summary
    for task, heading in (("reach", "## reach"), ("lift", "## lift")):
        keys = task_keys(task)
        rows = table_rows(text, heading)
        header = rows["joint"]
        assert header == [f"{label} (n={len(keys)})" for label in OFFSETS]
        for label_index, label in enumerate(OFFSETS):
            values = np.array([expected_rms(k, label) for k in keys])
            mean = values.mean(axis=0)
            std = sample_std(values) if len(keys) > 1 else np.zeros(10)
            for j, joint in enumerate(JOINT_NAMES):
                cell = rows[joint][label_index]
                assert ("±" in cell) == (len(keys) > 1), cell  # one trial: no st.d. shown
                got_mean, got_std = _mean_std(cell)
                assert got_mean == pytest.approx(mean[j], abs=0.0051), (task, label, joint)
                assert got_std == pytest.approx(std[j], abs=0.0051), (task, label, joint)
            total = float(rows["**sum of 10 joints**"][label_index])
            assert total == pytest.approx(mean.sum(), abs=0.051)
            arm = float(rows["**mean of 7 arm joints**"][label_index])
            assert arm == pytest.approx(mean[3:].mean(), abs=0.0051)


def test_summary_says_what_every_mean_is_over(report):
    text = report.summary
    reach = task_keys("reach")
    frames = {t: sum(np.count_nonzero(valid(k)) for k in task_keys(t)) for t in ("reach", "lift")}
    everything = frames["reach"] + frames["lift"]
    assert "5 trials of 2 participants evaluated (5 right arm trials; 0 failed)" in text
    assert f"4 trials ({everything} scored frames) count in the means" in text
    assert "1 trial have fewer" not in text and "1 trials" not in text  # plurals
    assert "1 trial has fewer and is left out of every mean" in text
    assert f"### right arm: {len(reach)} trials, {frames['reach']} frames" in text
    assert "- P02 reach #2 (R): 30 of 40 measured frames reliable (75% < 80%)" in text
    overview = text.split("## Mean RMS of the 7 arm joints [deg]", 1)[1]
    for task in ("reach", "lift"):
        line = next(row for row in overview.splitlines() if row.startswith(f"| {task} |"))
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[1:4] == ["right arm", str(len(task_keys(task))), str(frames[task])]
        for label, cell in zip(OFFSETS, cells[4:], strict=True):
            values = np.array([expected_rms(k, label) for k in task_keys(task)])
            assert float(cell) == pytest.approx(values.mean(axis=0)[3:].mean(), abs=0.0051)


def _verdict(text: str, challenger: str, baseline: str) -> re.Match[str]:
    pattern = (
        rf"- Does {re.escape(challenger)} beat {re.escape(baseline)}\? \*\*(yes|no|tie)\*\*: "
        r"mean RMS per joint ([\d.]+) vs ([\d.]+) deg"
        r"(?:; lower on (\d+)/10 joints(?: \((\d+) equal within 0\.005 deg\))? and on "
        r"(\d+)/(\d+) trials(?: \((\d+) equal within 0\.005 deg\))?\.)?"
    )
    found = re.search(pattern, text)
    assert found is not None, f"no verdict for {challenger} vs {baseline}"
    return found


@pytest.mark.parametrize(
    ("challenger", "baseline", "verdict"),
    [("wln_cwm", "ln", "yes"), ("qp_cwm", "wln_cwm", "tie"), ("wln", "ln", "no")],
)
def test_summary_verdicts_are_the_closed_form_answers(report, challenger, baseline, verdict):
    reach = report.summary.split("## reach", 1)[1].split("## lift", 1)[0]
    keys = task_keys("reach")
    ours = np.array([expected_rms(k, challenger) for k in keys])
    theirs = np.array([expected_rms(k, baseline) for k in keys])
    a, b = ours.mean(axis=0).mean(), theirs.mean(axis=0).mean()
    expected = "tie" if abs(a - b) < 0.005 else ("yes" if a < b else "no")
    assert expected == verdict  # the data set is built for these three answers
    found = _verdict(reach, challenger, baseline)
    assert found.group(1) == verdict
    digits = 0.0006 if verdict == "tie" else 0.0051
    assert float(found.group(2)) == pytest.approx(a, abs=digits)
    assert float(found.group(3)) == pytest.approx(b, abs=digits)
    if verdict != "tie":
        # lower by more than 0.005 deg; equal within it is said apart (none: no bracket)
        per_joint = ours.mean(axis=0) - theirs.mean(axis=0)
        per_trial = ours.mean(axis=1) - theirs.mean(axis=1)
        counts = [
            int(np.sum(per_joint <= -0.005)),
            int(np.sum(np.abs(per_joint) < 0.005)),
            int(np.sum(per_trial <= -0.005)),
            len(keys),
            int(np.sum(np.abs(per_trial) < 0.005)),
        ]
        said = [int(g) if g is not None else 0 for g in found.group(4, 5, 6, 7, 8)]
        assert said == counts
    # and the numbers behind them: wln_cwm lower on 8 joints and on 2 of 3 trials; wln lower
    # on 1 joint, equal on the 3 whose offsets are ln's (known_answers.OFFSETS), on no trial
    if challenger == "wln_cwm":
        assert found.group(4, 5, 6, 7, 8) == ("8", None, "2", "3", None)
    if challenger == "wln":
        assert found.group(4, 5, 6, 7, 8) == ("1", "3", "0", "3", None)


def test_summary_counts_the_tracking_flags(report):
    reach = report.summary.split("## reach", 1)[1].split("## lift", 1)[0]
    keys = task_keys("reach")
    tracked = sum(N - int(np.argmax(valid(k))) for k in keys)  # from the first reliable frame
    after = len(keys) * (N - K)  # the hand never converges after the jump
    for label in OFFSETS:
        assert f"{label}: {after} of {tracked} frames not converged, {after} flagged" in reach
        assert f"**Warning:** {label} was flagged on {after / tracked:.0%} of its frames" in reach


# ------------------------------------------------------------------------ frames.csv
def _hand(participant: str, q_deg: np.ndarray) -> np.ndarray:
    height, mass = SUBJECTS[participant]
    return UpperBodyModel(Subject(height=height, mass=mass)).hand_pose(np.deg2rad(q_deg))


FRAMES_COLUMNS = [
    "participant", "side", "task", "trial", "method", "frame", "time_s", "measured_flag",
    "converged", "flagged", "position_error_mm", "angle_error_deg", "iterations",
    "joint_change_deg", "speed_ratio", "outside_limits", "training_data",
]  # fmt: skip


def test_frames_csv_flags_and_errors_frame_by_frame(report):
    from rhubm_qp.body.joint_speeds import HUMAN_SPEED_LIMITS_DEG_S

    with (report.out / "frames.csv").open() as handle:
        assert next(csv.reader(handle)) == FRAMES_COLUMNS  # the names users' scripts read
    rows = report.rows("frames.csv")
    assert len(rows) == len(TRIALS) * len(OFFSETS) * N
    assert {r["side"] for r in rows} == {"R"}
    by_trial: dict[tuple[str, str, int, str], list[dict[str, str]]] = {}
    for row in rows:
        key = (row["participant"], row["task"], int(row["trial"]), row["method"])
        by_trial.setdefault(key, []).append(row)
    for (participant, task, number, label), frames in by_trial.items():
        key = (participant, task, number)
        ok = valid(key)
        start = int(np.argmax(ok))
        assert [int(r["frame"]) for r in frames] == list(range(N))
        assert [r["time_s"] for r in frames] == [f"{k / 100:.3f}" for k in range(N)]
        assert [r["measured_flag"] for r in frames] == [str(int(not v)) for v in ok]
        converged = [int(start <= k < K) for k in range(N)]
        assert [int(r["converged"]) for r in frames] == converged, key
        assert [int(r["flagged"]) for r in frames] == [1 - c for c in converged], key
        iterations = [int(r["iterations"]) for r in frames]
        assert iterations[:K] == [0] * K and min(iterations[K:]) > 0
        # tracking errors: none before the start, 0 while converged, the jump's after it
        # the target is the measured posture's hand; over a gap the bridged one (A or A + jump)
        after = np.arange(N)[:, None] >= K
        target = _hand(participant, A_DEG + np.where(after, np.array(TRIALS[key][0], float), 0))
        reached = _hand(participant, np.nan_to_num(method_deg(key, label), nan=0.0))
        distance = np.linalg.norm(reached[:, :3, 3] - target[:, :3, 3], axis=1) * 1e3
        relative = np.swapaxes(reached[:, :3, :3], 1, 2) @ target[:, :3, :3]
        angle = np.rad2deg(Rotation.from_matrix(relative).magnitude())
        for k, r in enumerate(frames):
            if k < start:
                assert r["position_error_mm"] == r["angle_error_deg"] == "nan"
                continue
            assert float(r["position_error_mm"]) == pytest.approx(distance[k], abs=1e-4)
            assert float(r["angle_error_deg"]) == pytest.approx(angle[k], abs=1e-4)
        assert distance[K] > 10.0  # the jump's error is not within the tolerance
        # the largest joint change from the previous frame [deg] and the speed ratio (that
        # change over the human speed limit of its joint in one 10 ms frame): NaN up to the
        # first tracked frame, the offset's jump at K, 0 elsewhere
        q = method_deg(key, label)
        step = np.abs(np.diff(q, axis=0))
        limits = np.array(HUMAN_SPEED_LIMITS_DEG_S)
        for k, r in enumerate(frames):
            if k <= start:
                assert r["joint_change_deg"] == r["speed_ratio"] == "nan", (key, label, k)
                continue
            assert float(r["joint_change_deg"]) == pytest.approx(step[k - 1].max(), abs=1e-4)
            ratio = (step[k - 1] / (limits * 0.01)).max()
            assert float(r["speed_ratio"]) == pytest.approx(ratio, abs=1e-4)
        assert float(frames[K]["joint_change_deg"]) == pytest.approx(OFFSETS[label].max(), 1e-6)
        # outside the model's (Table 3.8) limits: the test's postures never are
        model = UpperBodyModel(Subject(*SUBJECTS[participant]))
        lo, hi = np.rad2deg(model.lower), np.rad2deg(model.upper)
        outside = np.any((q < lo) | (q > hi), axis=1)
        assert [int(r["outside_limits"]) for r in frames] == [int(v) for v in outside]


# --------------------------------------------------------------------------- fit.csv
@pytest.mark.parametrize(
    ("name", "columns"),
    [
        ("rms.csv", "participant,side,task,trial,method,joint,rms_deg,training_data,included"),
        ("frames.csv", ",".join(FRAMES_COLUMNS)),
        ("fit.csv", "participant,side,task,trial,elbow_median_mm,wrist_median_mm,"
         "shoulder_median_mm,hand_angle_median_deg,flagged_frames,frames,included"),
        ("measures.csv", "participant,side,task,trial,method,arm_rms_deg,elbow_rms_mm,"
         "swivel_rms_deg,wrist_rms_mm,humerus_orientation_deg,forearm_orientation_deg,"
         "hand_orientation_deg,largest_joint_change_deg,largest_change_joint,largest_change_frame,"
         "frames_over_speed,frames_outside_limits,frames_not_converged,frames,"
         "rajagopal_hand_median_deg,rajagopal_hand_max_deg,rajagopal_forearm_median_deg,"
         "rajagopal_forearm_max_deg,limits,training_data,included"),
    ],
)  # fmt: skip
def test_every_table_has_the_documented_columns(report, name, columns):
    """The column names are what users' scripts read (README): written by hand here."""
    with (report.out / name).open() as handle:
        assert ",".join(next(csv.reader(handle))) == columns


def test_fit_csv_counts_the_flagged_frames_and_marks_the_left_out_trial(report):
    rows = {(r["participant"], r["task"], int(r["trial"])): r for r in report.rows("fit.csv")}
    assert set(rows) == set(TRIALS)
    for key, row in rows.items():
        assert int(row["flagged_frames"]) == len(TRIALS[key][1])
        assert int(row["frames"]) == N
        assert row["included"] == ("1" if included(key) else "0")
        # a .mot folder has no markers: no fit residual to report
        for column in ("elbow_median_mm", "wrist_median_mm", "hand_angle_median_deg"):
            assert row[column] == "nan"


# ---------------------------------------------------------------------------- .mot
def _read_mot_text(path: Path) -> tuple[list[str], np.ndarray, str]:
    """Columns, values and the inDegrees flag of a .mot file, parsed here."""
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    flag = next(line.split("=", 1)[1] for line in lines[:end] if line.startswith("inDegrees="))
    columns = lines[end + 1].split("\t")
    values = np.array([[float(v) for v in line.split("\t")] for line in lines[end + 2 :]])
    return columns, values, flag


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_mot_files_hold_the_angles_in_degrees(report):
    key = ("P02", "reach", 1)  # gaps at both ends
    ok = valid(key)
    mot = report.out / "mot"
    columns, values, flag = _read_mot_text(mot / "P02_reach_1_R_measured_rhubm.mot")
    assert flag == "yes" and columns == ["time", *JOINT_NAMES]
    np.testing.assert_allclose(values[:, 0], np.flatnonzero(ok) / 100.0)  # reliable rows only
    np.testing.assert_allclose(values[:, 1:], measured_deg(key)[ok], atol=1e-9)
    start = int(np.argmax(ok))
    for label in OFFSETS:
        columns, values, _ = _read_mot_text(mot / f"P02_reach_1_R_{label}_rhubm.mot")
        np.testing.assert_allclose(values[:, 0], np.arange(start, N) / 100.0)
        np.testing.assert_allclose(values[:, 1:], method_deg(key, label)[start:], atol=1e-9)


def test_rajagopal_mot_files_give_the_same_segment_orientations(report):
    """The Rajagopal coordinates (Z-X-Y torso and humerus, the distal joints one to one) put
    the torso and the humerus where the model's own angles (X-Z-Y torso ``Rx(q1) Rz(-q2)
    Ry(q3)``, Y-X-Y shoulder ``Ry(q4) Rx(-q5) Ry(q6)``) put them: rotations built here."""
    from rhubm_qp.body.conventions import OPENSIM_NAMES

    for key, label in (
        (("P01", "reach", 2), "measured"),  # a gap in the middle
        (("P01", "reach", 2), "ln"),
        (("P02", "reach", 1), "measured"),  # gaps at both ends
        (("P02", "reach", 1), "wln_cwm"),
    ):
        stem = "{}_{}_{}_R".format(*key)
        columns, values, flag = _read_mot_text(report.out / "mot" / f"{stem}_{label}.mot")
        assert flag == "yes" and columns == ["time", *OPENSIM_NAMES]
        q = measured_deg(key) if label == "measured" else method_deg(key, label)
        written = np.all(np.isfinite(q), axis=1)  # the rows with angles, at their own times
        np.testing.assert_allclose(values[:, 0], np.flatnonzero(written) / 100.0)
        q = np.deg2rad(q[written])
        os_ = np.deg2rad(values[:, 1:])
        assert os_.shape == q.shape
        for qk, ok in zip(q, os_, strict=True):
            torso = _rx(qk[0]) @ _rz(-qk[1]) @ _ry(qk[2])
            np.testing.assert_allclose(_rz(ok[0]) @ _rx(ok[1]) @ _ry(ok[2]), torso, atol=1e-9)
            humerus = _ry(qk[3]) @ _rx(-qk[4]) @ _ry(qk[5])
            np.testing.assert_allclose(_rz(ok[3]) @ _rx(ok[4]) @ _ry(ok[5]), humerus, atol=1e-9)
            np.testing.assert_allclose(ok[6:], qk[6:], atol=1e-9)


def test_subject_limits_leave_the_scored_trial_out(tmp_path):
    """``limits="subject"`` widens a trial's limits to the person's *other* trials (+5 deg):
    trial 2 bends the wrist 12 deg past the table's ulnar limit, trial 1 stays inside."""
    from rhubm_qp.body.joint_ranges import default_ranges

    folder = tmp_path / "data"
    folder.mkdir()
    (folder / "subjects.csv").write_text("participant,height,mass\nP01,1.75,70\n")
    table_upper = np.rad2deg(default_ranges().upper[9])
    inside = np.tile(A_DEG, (N, 1))
    inside[K:, 9] += 3.0
    beyond = inside.copy()
    beyond[K:, 9] = table_upper + 12.0
    for number, q in ((1, inside), (2, beyond)):
        write_mot(folder / f"P01_reach_{number}.mot", np.arange(N) / 100.0, np.deg2rad(q),
                  list(JOINT_NAMES))  # fmt: skip
    evaluation = evaluate(folder, specs()[:1], limits="subject")
    first, second = evaluation.outcomes
    assert first.ok and second.ok
    # trial 1 is tracked with limits that reach trial 2's extreme plus the 5 deg margin ...
    assert np.rad2deg(first.model.upper[9]) == pytest.approx(table_upper + 12.0 + 5.0)
    # ... trial 2 with the table's (trial 1 never left it): its own extreme is not used
    assert np.rad2deg(second.model.upper[9]) == pytest.approx(table_upper)


# ------------------------------------------------------------------- crossval.md
def _exact_signed_rank_p(diff: np.ndarray) -> float:
    """The two-sided exact Wilcoxon signed-rank p by enumerating every sign assignment (no
    ties, no zeros): the share with min(W+, W-) at most the observed one."""
    ranks = np.argsort(np.argsort(np.abs(diff))) + 1.0
    observed = min(ranks[diff > 0].sum(), ranks[diff < 0].sum())
    n = diff.size
    stats = []
    for bits in range(2**n):
        plus = sum(ranks[i] for i in range(n) if bits >> i & 1)
        stats.append(min(plus, ranks.sum() - plus))
    return float(np.mean(np.array(stats) <= observed + 1e-12))


def _posture_rms(report: Report, key: tuple[str, str, int], label: str) -> np.ndarray:
    """(elbow RMS [mm], swivel RMS [deg]) of a known-answer method on a trial, from the
    model's joint centres on the reliable tracked frames; the swivel written out (arccos of the
    elbow directions projected on the plane normal to the measured shoulder-wrist axis)."""
    outcome = next(
        o
        for o in report.evaluation.outcomes
        if (o.key.participant, o.key.task, o.key.number) == key
    )
    q_meas, q_sim = np.deg2rad(measured_deg(key)), np.deg2rad(method_deg(key, label))
    keep = valid(key) & np.all(np.isfinite(q_sim), axis=1)
    lm_m, lm_p = outcome.model.landmarks(q_meas[keep]), outcome.model.landmarks(q_sim[keep])
    elbow = np.linalg.norm(lm_p["elbow"] - lm_m["elbow"], axis=1)
    u = lm_m["wrist"] - lm_m["shoulder"]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    planes = []
    for lm in (lm_m, lm_p):
        v = lm["elbow"] - lm["shoulder"]
        v = v - np.sum(v * u, axis=1, keepdims=True) * u
        planes.append(v / np.linalg.norm(v, axis=1, keepdims=True))
    swivel = np.arccos(np.clip(np.sum(planes[0] * planes[1], axis=1), -1.0, 1.0))
    return np.array([1e3 * np.sqrt(np.mean(elbow**2)), np.rad2deg(np.sqrt(np.mean(swivel**2)))])


def test_measures_csv_counts_and_largest_changes_are_the_closed_form(report):
    """measures.csv per trial and method: the arm RMS, the frames tracked (from the first
    reliable one), those not converged (the jump's, from K on), the largest per-frame change
    (the offset's largest joint, at K), the frames over the human speed limits, none outside
    the limits, no training data (the test's methods learned from nobody), and included."""
    from rhubm_qp.body.joint_speeds import HUMAN_SPEED_LIMITS_DEG_S

    rows = report.rows("measures.csv")
    assert len(rows) == len(TRIALS) * len(OFFSETS)
    limits = np.array(HUMAN_SPEED_LIMITS_DEG_S)
    for r in rows:
        key, label = (r["participant"], r["task"], int(r["trial"])), r["method"]
        start = int(np.argmax(valid(key)))
        assert float(r["arm_rms_deg"]) == pytest.approx(expected_rms(key, label)[3:].mean(), 1e-5)
        assert int(r["frames"]) == N - start
        assert int(r["frames_not_converged"]) == N - K
        offset = OFFSETS[label]
        assert float(r["largest_joint_change_deg"]) == pytest.approx(offset.max(), abs=1e-3)
        assert r["largest_change_joint"] == JOINT_NAMES[int(np.argmax(offset))]
        assert int(r["largest_change_frame"]) == K
        over = int((offset / (limits * 0.01)).max() > 1.0 + 1e-6)  # only the jump moves
        assert int(r["frames_over_speed"]) == over
        assert int(r["frames_outside_limits"]) == 0
        assert r["training_data"] == "0"
        assert r["included"] == ("1" if included(key) else "0")


def test_the_summary_elbow_and_swivel_table_is_the_mean_over_each_tasks_included_trials(report):
    """summary.md's elbow [mm] / swivel [deg] table: per task, the mean over its included
    trials of each trial's RMS, computed here from the joint centres."""
    text = report.summary
    for task in ("reach", "lift"):
        table = text[text.index("Elbow-position RMS error [mm] / swivel-angle") :]
        line = next(r for r in table.splitlines() if r.startswith(f"| {task} | right arm | "))
        cells = [c.strip() for c in line.strip("|").split("|")][2:]
        assert len(cells) == len(OFFSETS)
        for label, cell in zip(OFFSETS, cells, strict=True):
            expected = np.mean([_posture_rms(report, k, label) for k in task_keys(task)], axis=0)
            elbow, swivel = (float(v) for v in cell.split(" / "))
            assert elbow == pytest.approx(expected[0], abs=0.5 + 1e-9), (task, label)
            assert swivel == pytest.approx(expected[1], abs=0.05 + 1e-9), (task, label)
            assert expected[0] > 1.0  # the methods are off: not a 0 == 0 check


def test_crossval_report_is_the_closed_form(tmp_path, report):
    """Leave-one-participant-out on the data set above: per participant the mean over their
    included trials, then mean ± st.d. over participants, paired differences to ``ln``."""
    from rhubm_qp.evaluate.crossval import crossval
    from rhubm_qp.evaluate.report.crossval_report import write_crossval_report

    result = crossval(report.folder, lambda fold: specs(), tasks=["reach"])
    path = write_crossval_report(result, tmp_path / "cv", "known answers")
    text = path.read_text()
    people = ("P01", "P02")
    per = {
        label: np.array(
            [
                np.mean([expected_rms(k, label) for k in task_keys("reach") if k[0] == p], axis=0)
                for p in people
            ]
        )
        for label in OFFSETS
    }
    arm = {label: values[:, 3:].mean(axis=1) for label, values in per.items()}
    measures = list(csv.DictReader((tmp_path / "cv" / "measures.csv").open()))
    assert {r["task"] for r in measures} == {"reach"}
    for label in OFFSETS:
        line = next(row for row in text.splitlines() if row.startswith(f"| `{label}` |"))
        cells = [c.strip() for c in line.strip("|").split("|")]
        mean, std = _mean_std(cells[1])
        assert mean == pytest.approx(arm[label].mean(), abs=0.0051)
        assert std == pytest.approx(sample_std(arm[label][:, None])[0], abs=0.0051)
        # the elbow [mm] and swivel [deg] columns: per participant the mean of their trials'
        # RMS (the model's joint centres, the swivel about the measured shoulder-wrist axis)
        posture = np.mean(
            [
                np.mean(
                    [_posture_rms(report, k, label) for k in task_keys("reach") if k[0] == p], 0
                )
                for p in people
            ],
            axis=0,
        )
        assert float(cells[5]) == pytest.approx(posture[0], abs=0.5 + 1e-9)
        assert float(cells[6]) == pytest.approx(posture[1], abs=0.05 + 1e-9)
        assert posture[0] > 5.0 and posture[1] > 0.5  # the methods are off: not a 0 == 0 check
        if label == "ln":
            assert cells[2:5] == ["-", "-", "-"]
            continue
        diff = arm[label] - arm["ln"]
        assert cells[2] == f"{diff.mean():+.2f} ({np.median(diff):+.2f})"
        assert cells[3] == f"{int(np.sum(diff < 0))}/2"
        assert cells[4] == f"{_exact_signed_rank_p(diff):.3f}"
    best = min(OFFSETS, key=lambda label: arm[label].mean())
    assert f"**Lowest on reach: `{best}`** ({arm[best].mean():.2f} deg)." in text
    # the per-joint table: the 7 arm joints, each the mean over participants
    for j in range(3, 10):
        line = next(row for row in text.splitlines() if row.startswith(f"| {JOINT_NAMES[j]} |"))
        cells = [c.strip() for c in line.strip("|").split("|")][1:]
        assert cells == [f"{per[label][:, j].mean():.2f}" for label in OFFSETS], JOINT_NAMES[j]
    rows = {
        (r["participant"], r["fold"]) for r in csv.DictReader((tmp_path / "cv" / "rms.csv").open())
    }
    assert rows == {("P01", "1"), ("P02", "2")}


def _arm_mean(label: str, task: str = "reach") -> float:
    """The task table's mean over the 7 arm joints of a method, in closed form."""
    return float(np.mean([expected_rms(k, label) for k in task_keys(task)], axis=0)[3:].mean())


@pytest.mark.parametrize(
    ("qp", "closed", "twin", "lower", "why"),
    [
        ("wln_cwm", "ln", "qp_cwm", "lower", "comes from the learned prior"),
        ("wln", "ln", "wln", "not lower", "the learned prior itself does not beat wln_cwm"),
    ],
)
def test_the_qp_human_paragraph_is_the_closed_form(report, qp, closed, twin, lower, why):
    """The summary's "why qp_human does (not) beat wln_cwm" lines, with the known-answer
    methods standing in for qp_human, wln_cwm, its twin wln_human and the lookup."""
    from rhubm_qp.evaluate.report.measures_summary import why_qp_human

    labels = {"qp_human": qp, "wln_cwm": closed, "wln_human": twin, "lookup": "qp_cwm"}
    lines = why_qp_human(report.evaluation, "reach", labels)
    a, b, t, k = (_arm_mean(x) for x in (qp, closed, twin, "qp_cwm"))
    assert (a < b) == (lower == "lower") and (t < b) == why.startswith("comes")
    assert (
        lines[0] == f"- qp_human vs wln_cwm on the 7 arm joints: {a:.2f} vs {b:.2f} deg ({lower})."
    )
    assert f"{t:.2f} deg, so the limits change it by {a - t:+.2f} deg: " in lines[1]
    assert why in lines[1]
    assert lines[2] == f"  The lookup (no IK) scores {k:.2f} deg."


def test_files_rendered_elsewhere_come_back_byte_for_byte(report):
    """A dask worker renders into a folder of its own and returns the bytes: each file must
    come back under its own name (the report's .mot files, checked value by value above)."""
    from rhubm_qp.evaluate.report.render import RenderJob, run_render_job, slim

    outcome = next(o for o in report.evaluation.outcomes if o.key.number == 2 and o.ok)
    (done,) = run_render_job(RenderJob("mot", str(outcome.key), "mot", None, slim(outcome)))
    assert len(done.paths) == 2 * (1 + len(OFFSETS))  # measured and each method, two files each
    for rel, data in zip(done.paths, done.data, strict=True):
        assert (report.out / rel).read_bytes() == data, rel


def test_training_trials_carry_the_reliable_frames(report):
    """What a prior is fitted on (``rhubm-qp fit``, ``crossval --learn prior``): the measured
    angles with the flagged frames marked unreliable, trial by trial."""
    from rhubm_qp.evaluate.training_data import collect_training_trials

    trials, errors = collect_training_trials(report.folder)
    assert errors == []
    got = {(t.participant, t.task, t.number): t for t in trials}
    assert set(got) == set(TRIALS)
    for key, t in got.items():
        np.testing.assert_array_equal(t.valid, valid(key))
        np.testing.assert_allclose(np.rad2deg(t.q[t.valid]), measured_deg(key)[valid(key)])
        np.testing.assert_allclose(t.time, np.arange(N) / 100.0)
        assert t.side == "R"


def test_crossval_answers_whether_qp_human_beats_the_others(tmp_path, report):
    """crossval.md's "Does qp_human beat wln_cwm / lookup / wln_human?" lines, with known-answer
    methods under those labels: yes, no, a tie (0.01 deg on one joint) and the paired count of
    held-out participants where qp_human is lower."""
    from rhubm_qp.evaluate.crossval import crossval
    from rhubm_qp.evaluate.report.crossval_report import write_crossval_report

    nearly = OFFSETS["ln"].copy()
    nearly[6] -= 0.01  # the elbow 0.01 deg closer to every trial's jump: a tie, never lower
    offsets = {
        "qp_human": OFFSETS["ln"],
        "wln_cwm": OFFSETS["wln_cwm"],
        "lookup": OFFSETS["wln"],
        "wln_human": nearly,
    }
    methods = [
        MethodSpec(label, "known_answers:offset", (("degrees", as_option(offset)),))
        for label, offset in offsets.items()
    ]
    result = crossval(report.folder, lambda fold: methods, tasks=["reach"])
    text = write_crossval_report(result, tmp_path / "cv", "known answers").read_text()

    def rms(key, offset):  # the closed form of known_answers.expected_rms for any offset
        ok = valid(key)
        share = np.count_nonzero(ok[K:]) / np.count_nonzero(ok)
        return np.abs(offset - np.array(TRIALS[key][0], float)) * np.sqrt(share)

    arm = {
        label: np.array(
            [
                np.mean([rms(k, offset) for k in task_keys("reach") if k[0] == p], 0)[3:].mean()
                for p in ("P01", "P02")
            ]
        )
        for label, offset in offsets.items()
    }
    # lower: by more than the 0.005-deg tie; equal within it said apart (wln_human: both people)
    expected = {"wln_cwm": ("no", 1, 0), "lookup": ("yes", 2, 0), "wln_human": ("tie", 0, 2)}
    for other, (verdict, lower, equal) in expected.items():
        a, b = arm["qp_human"].mean(), arm[other].mean()
        assert verdict == ("tie" if abs(a - b) < 0.005 else "yes" if a < b else "no")
        diff = arm["qp_human"] - arm[other]
        assert (int(np.sum(diff <= -0.005)), int(np.sum(np.abs(diff) < 0.005))) == (lower, equal)
        ties = f" ({equal} equal within 0.005 deg)" if equal else ""
        assert (
            f"- Does qp_human beat {other} on reach? **{verdict}**: {a:.2f} vs {b:.2f} deg, "
            f"lower on {lower}/2{ties} held-out participants."
        ) in text


# ------------------------------------------------------------- a real trial, flagged
class _Flagged:
    """A loaded trial with frames flagged on purpose and their measured angles spoiled
    (NaN at the start, far off elsewhere): the target hand stays the measured one."""

    def __init__(self, trial, flagged: np.ndarray) -> None:
        self._trial = trial
        self.hand = trial.hand
        self.flags = np.asarray(trial.flags) | flagged
        q = np.array(trial.q)
        q[flagged] += 0.5
        q[: int(np.argmax(~flagged))] = np.nan
        self.q = q

    def __getattr__(self, name):
        return getattr(self._trial, name)


def test_a_real_trial_with_frames_flagged_on_purpose():
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.sample import sample_folder
    from rhubm_qp.evaluate import evaluate_trial

    trial = open_dataset(sample_folder()).load("ADL003", "forward_reach", 1)
    n = trial.q.shape[0]
    assert not trial.flags.any()
    flagged = np.zeros(n, bool)
    flagged[:5] = True  # at the start: the methods start at frame 5
    flagged[150:160] = True  # in the middle
    flagged[-6:] = True  # at the end
    spoiled = _Flagged(trial, flagged)
    (ln,) = evaluate_trial(spoiled, [MethodSpec.parse("ln")]).methods
    assert np.isnan(ln.q[:5]).all() and np.isfinite(ln.q[5:]).all()
    np.testing.assert_allclose(ln.q[5], trial.q[5], atol=1e-12)  # the measured start
    # flag shares bounded: the method converges on the tracked frames
    assert ln.converged[5:].mean() > 0.99 and ln.flags[5:].mean() < 0.01
    keep = ~flagged
    expected = np.sqrt(np.mean((ln.q[keep] - trial.q[keep]) ** 2, axis=0))
    np.testing.assert_allclose(ln.rms_deg, np.rad2deg(expected), rtol=1e-12)
    # the spoiled angles of the flagged frames play no part: scored, they would move the RMS
    tracked = slice(5, None)
    scored_all = np.sqrt(np.mean((ln.q[tracked] - spoiled.q[tracked]) ** 2, axis=0))
    assert np.abs(np.rad2deg(scored_all) - ln.rms_deg).max() > 1.0
    unflagged = evaluate_trial(trial, [MethodSpec.parse("ln")]).methods[0]
    assert not np.allclose(unflagged.rms_deg, ln.rms_deg)  # the frames left out do count


def test_fit_csv_of_a_real_trial_is_its_marker_residuals(tmp_path):
    """fit.csv's medians against the residuals computed here: the model's joint centres (its
    forward kinematics of the measured angles) minus the marker-based centres it was fitted to,
    and the hand's rotation angle (scipy), in mm and deg."""
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.sample import sample_folder
    from rhubm_qp.evaluate.report import write_report

    evaluation = evaluate(sample_folder(), "ln", tasks=["forward_reach"])
    write_report(evaluation, tmp_path, figures=False, mot=False, animations="none")
    (row,) = list(csv.DictReader((tmp_path / "fit.csv").open()))
    trial = open_dataset(sample_folder()).load("ADL003", "forward_reach", 1)
    targets = trial.motion.targets
    points = trial.model.landmarks(trial.q)
    for name in ("elbow", "wrist", "shoulder"):
        distance = np.linalg.norm(points[name] - getattr(targets, name), axis=1)
        assert float(row[f"{name}_median_mm"]) == pytest.approx(
            1e3 * np.median(distance), abs=0.0051
        )
    hand = trial.model.segment_rotations(trial.q)["hand"]
    angle = Rotation.from_matrix(np.swapaxes(hand, 1, 2) @ targets.rotations["hand"]).magnitude()
    assert float(row["hand_angle_median_deg"]) == pytest.approx(
        np.rad2deg(np.median(angle)), abs=0.0051
    )
    assert (int(row["flagged_frames"]), int(row["frames"])) == (int(trial.flags.sum()), 348)
    assert row["included"] == "1"
    assert 1.0 < float(row["elbow_median_mm"]) < float(row["wrist_median_mm"]) < 30.0


# ---------------------------------------------------------- the dissertation's numbers
def _dissertation_table(text: str, title: str) -> list[tuple[float, float, float, float]]:
    """The ten rows (LN mean, st.d., WLN_CWM mean, st.d.) of a Table 6.x, read from the
    dissertation's text."""
    lines = text.split(title, 1)[1].splitlines()
    rows = []
    for line in lines:
        cells = line.split("\t")
        if len(cells) == 5 and cells[0] != "Anatomical Joint":
            rows.append(tuple(float(c) for c in cells[1:]))
        if len(rows) == 10:
            break
    return rows


def test_published_numbers_are_the_dissertations_tables():
    from rhubm_testing import DISSERTATION, require_data

    from rhubm_qp.evaluate.report.published import PUBLISHED_RMS_DEG

    text = require_data(DISSERTATION).read_text(encoding="utf-8")
    tables = {
        "brushing_hair": "Table 6.2 Brushing task average RMS error evaluation",
        "drinking": "Table 6.6 Drinking from a cup task average RMS error evaluation",
        "higher_cabinet": "Table 6.10 Opening a higher-level cabinet task average RMS error",
        "jug_to_shelf": "Table 6.14 Picking up a full water jug for shelving task average RMS",
    }
    assert set(PUBLISHED_RMS_DEG) == set(tables)
    for task, title in tables.items():
        rows = _dissertation_table(text, title)
        assert len(rows) == 10, task
        assert PUBLISHED_RMS_DEG[task]["ln"] == tuple((r[0], r[1]) for r in rows), task
        assert PUBLISHED_RMS_DEG[task]["wln_cwm"] == tuple((r[2], r[3]) for r in rows), task


# ---------------------------------------------------------------- Table 3.8 limits
def test_default_limits_are_table_3_8_converted_by_hand():
    """Table 3.8 (the "MATLAB" space, method.md section 2), converted here joint by joint with
    the conventions stated in rhubm_qp.body.joint_ranges and rhubm_qp.body.conventions:
    lateral flexion = bending = 90 - M; flexion = -extension = -(M - 90); torso rotation:
    +-ROM/2 = +-146.69/2 (the max 341.1 is a wrapped outlier); plane of elevation = M;
    elevation = -arm_add = -M; shoulder rotation: +-109.8/2 about q6 = -q4 over the plane's
    range; elbow = 180 - M; pronation = 90 - M; wrist flexion = 90 - M; deviation = M - 180."""
    import rhubm_qp

    lower = [
        90 - 135.1712,
        -(116.2121 - 90),
        -146.69 / 2,
        -74.46,
        5.0,
        -120.0010 - 109.8 / 2,
        180 - 165.0,
        90 - 150.0,
        90 - 160.0021,
        170.0 - 180,
    ]
    upper = [
        90 - 50.8212,
        -(13.7721 - 90),
        146.69 / 2,
        120.0010,
        150.0,
        74.46 + 109.8 / 2,
        180 - 40.0,
        90 + 89.0,
        90 + 64.79,
        205.0001 - 180,
    ]
    ranges = rhubm_qp.default_ranges()
    np.testing.assert_allclose(np.rad2deg(ranges.lower), lower, atol=1e-9)
    np.testing.assert_allclose(np.rad2deg(ranges.upper), upper, atol=1e-9)
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.7, mass=70.0))
    np.testing.assert_allclose(np.rad2deg(model.lower), lower, atol=1e-9)
    np.testing.assert_allclose(np.rad2deg(model.upper), upper, atol=1e-9)


def test_frames_csv_quotes_labels_and_writes_non_finite_values_as_nan(report, tmp_path):
    """The table-wide formatting of frames.csv against the csv module writing each cell:
    a method label with a comma, a quote, a newline and a percent sign, and infinite and NaN
    values in the float columns (written ``nan``, as every non-finite value of the report)."""
    from dataclasses import replace

    from rhubm_qp.evaluate.report.writers import write_frames_csv

    outcome = next(o for o in report.evaluation.outcomes if o.ok)
    method = outcome.methods[0]
    n = outcome.time.shape[0]
    position = method.position_error.copy()
    position[:3] = [np.inf, -np.inf, np.nan]
    ratio = np.linspace(0.0, 2.0, n)
    ratio[3] = np.inf
    label = 'odd, "label"\n100%'
    odd = replace(method, label=label, position_error=position, speed_ratio=ratio)
    evaluation = replace(report.evaluation, outcomes=(replace(outcome, methods=(odd,)),))
    write_frames_csv(evaluation, tmp_path / "frames.csv")

    def cell(value: float, digits: int = 4) -> str:
        return f"{value:.{digits}f}" if np.isfinite(value) else "nan"

    change = method.joint_change_deg if method.joint_change_deg is not None else [np.nan] * n
    outside = method.outside_limits if method.outside_limits is not None else [False] * n
    expected = []
    for k in range(n):
        key = outcome.key
        expected.append(
            [
                *(key.participant, key.side, key.task, str(key.number), odd.label, str(k)),
                *(f"{outcome.time[k]:.3f}", str(int(outcome.measured_flags[k]))),
                *(str(int(method.converged[k])), str(int(method.flags[k]))),
                *(cell(position[k] * 1e3), cell(np.rad2deg(method.angle_error[k]))),
                *(str(int(method.iterations[k])), cell(change[k]), cell(ratio[k])),
                str(int(outside[k])),
                "0",  # training_data: the offset methods learn nothing
            ]
        )
    with (tmp_path / "frames.csv").open(newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == FRAMES_COLUMNS and rows[1:] == expected
    assert rows[1][10:11] == ["nan"] and rows[4][14] == "nan"
    assert '"odd, ""label""\n100%"' in (tmp_path / "frames.csv").read_text()
    # byte for byte what the csv module writes cell by cell (the former writer)
    import io

    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerows([FRAMES_COLUMNS, *expected])
    assert (tmp_path / "frames.csv").read_bytes() == text.getvalue().encode()
