"""Issue 27: reports that a biomechanist reads right the first time.

The demo shows ``qp_human`` held out (its prior never saw ADL003); a participant a method
learned from is marked *training data* in every cell, figure and CSV row; left arms play on
Rajagopal2016.osim's left arm and are drawn as left arms; the Rajagopal clamping error is
given in numbers (closed forms); every report holds the chain as .osim and MJCF and lists
every file; the RMS figure has no axis below 0 and a method keeps its colour; no machine path
reaches a report, a log line or a docstring; the wall time is the command's own; each
method's limits are named; the wording list.
"""

from __future__ import annotations

import csv
import re
import shutil
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from known_answers import OFFSETS, specs, write_dataset

import rhubm_qp
from rhubm_qp.body.model import JOINT_NAMES
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.report import write_report

ROOT = Path(rhubm_qp.__file__).resolve().parents[1]
LEFT = {("P01", "reach", 1): ([1, 2, -1, 3, 2, -2, 4, -3, 2, 1], [])}


def _machine_paths(tmp: Path | None = None) -> list[str]:
    """The absolute paths no report may hold: the checkout's, the home folder's (and the
    test's own folder, where every path was given relative)."""
    paths = [str(ROOT), str(Path.home())]
    return paths + ([str(tmp.resolve()), str(tmp)] if tmp is not None else [])


def _text_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.suffix in {".md", ".csv", ".mot", ".osim", ".xml"}]


def _grep(folder: Path, needles: list[str]) -> list[str]:
    found = []
    for path in _text_files(folder):
        text = path.read_text(errors="replace")
        found += [f"{path.name}: {n}" for n in needles if n + "/" in text or n + "\\" in text]
    return found


# ------------------------------------------------------------------------------------ demo
@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """``rhubm-qp demo --out demo`` from a folder of its own (stdout kept)."""
    import contextlib
    import io
    import os

    from rhubm_qp.cli import main

    where = tmp_path_factory.mktemp("demo")
    before = Path.cwd()
    out, err = io.StringIO(), io.StringIO()
    os.chdir(where)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["demo", "--out", "demo"])
    finally:
        os.chdir(before)
    assert code == 0, err.getvalue()
    return where, where / "demo", out.getvalue() + err.getvalue(), None


def test_demo_first_table_shows_qp_human_held_out(demo):
    _, folder, _, _ = demo
    text = (folder / "summary.md").read_text()
    first = text.split("## Mean RMS of the 7 arm joints [deg]", 1)[1].split("\n## ", 1)[0]
    header = next(line for line in first.splitlines() if line.startswith("| task |"))
    assert "qp_human (held out)" in header
    assert "training data" not in text  # no cell of the demo is training error
    assert "ADL001, ADL002, ADL004, ADL005, ADL006, ADL007, ADL008 (7 participants)" in text
    rows = list(csv.DictReader((folder / "measures.csv").open()))
    human = [r for r in rows if r["method"] == "qp_human"]
    assert len(human) == 2 and {r["training_data"] for r in rows} == {"0"}


def test_the_demo_prior_is_the_documented_fit_without_adl003():
    import json

    from rhubm_qp.prior import shipped

    with np.load(shipped.DEMO_PRIOR, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
    assert shipped.DEMO_HELD_OUT not in meta["participants"]
    assert len(meta["participants"]) == 7
    command = meta["metadata"]["command"]
    assert "--participants ADL001,ADL002,ADL004,ADL005,ADL006,ADL007,ADL008" in command
    # the module docstring gives the same command, broken over lines for width
    doc = " ".join(shipped.__doc__.split())
    assert " ".join(command.split()) in doc
    assert command in (ROOT / "CHANGELOG.md").read_text()
    assert shipped.DEMO_PRIOR.stat().st_size < 100_000  # small: no lookup table


def test_no_machine_path_in_the_demo_and_its_log(demo):
    where, folder, log, _ = demo
    assert _grep(folder, _machine_paths(where)) == []
    assert not any(n + "/" in log for n in _machine_paths(where)), log
    assert "shipped:drink" in (folder / "summary.md").read_text()


def test_demo_has_no_duplicate_model_and_both_model_files(demo):
    _, folder, log, _ = demo
    names = sorted(p.name for p in folder.glob("model*"))
    assert names == ["model.xml", "model_ADL003.osim", "model_ADL003.xml"]
    # model.xml is the one person's chain (the file MuJoCo users open first), and says so
    assert (folder / "model.xml").read_bytes() == (folder / "model_ADL003.xml").read_bytes()
    assert (
        "`model.xml`: the chain of the report's first participant"
        in (folder / "summary.md").read_text()
    )
    assert "model_ADL003.xml" in log


def test_demo_wall_time_is_the_commands_own(demo, monkeypatch):
    """The summary's wall time holds the tracking and the report writing (the rounding of the
    three numbers aside), and the demo command hands its own start to the report: no clock is
    read here (the clock arithmetic is test_wall_time_counts_from_the_commands_start's)."""
    from rhubm_qp.cli import demo as demo_command
    from rhubm_qp.cli import main

    _, folder, _, _ = demo
    text = (folder / "summary.md").read_text()
    wall, tracking, report = (
        float(x)
        for x in re.search(
            r"\*\*Wall time:\*\* ([\d.]+) s from the command's start to this summary "
            r"\(tracking ([\d.]+) s, writing the report ([\d.]+) s",
            text,
        ).groups()
    )
    assert tracking + report <= wall + 0.1  # all of it (0.5 s where the command took 13.4)
    handed = {}
    monkeypatch.setattr(demo_command, "run_demo", lambda out, **kw: handed.update(kw))
    assert main(["demo", "--out", str(folder.parent / "elsewhere")]) == 0
    assert isinstance(handed["started"], float)  # the command's start, not None (= now)


def test_demo_names_each_methods_limits_and_the_osim_carries_the_widest(demo):
    from rhubm_qp.body.anatomical_ranges import anatomical_ranges
    from rhubm_qp.body.joint_ranges import default_ranges

    _, folder, _, _ = demo
    text = (folder / "summary.md").read_text()
    assert "ln, wln_cwm, qp_cwm: Table 3.8 of Trivedi's dissertation" in text
    assert "qp_human: anatomical" in text
    assert "154.8 deg" in text and "typo" in text
    ranges = {
        c.get("name"): [float(v) for v in c.find("range").text.split()]
        for c in ET.parse(folder / "model_ADL003.osim").iter("Coordinate")
    }
    table, anatomy = default_ranges(), anatomical_ranges()
    for j, name in enumerate(JOINT_NAMES):
        lo = min(table.lower[j], anatomy.lower[j])
        hi = max(table.upper[j], anatomy.upper[j])
        np.testing.assert_allclose(ranges[name], [lo, hi], atol=1e-9, err_msg=name)
    header = (folder / "mot" / "ADL003_drink_1_R_qp_human_rhubm.mot").read_text()[:2000]
    assert "anatomical limits" in header


def test_demo_files_section_lists_every_file_with_its_columns(demo):
    _, folder, _, _ = demo
    text = (folder / "summary.md").read_text()
    files = text.split("\n## Files\n", 1)[1]
    for path in folder.rglob("*"):
        if path.is_file():
            assert f"`{path.relative_to(folder).as_posix()}`" in files, path
    for name in ("rms.csv", "measures.csv", "frames.csv", "fit.csv"):
        with (folder / name).open() as handle:
            for column in next(csv.reader(handle)):
                assert f"`{column}`" in files, (name, column)


def test_demo_wording(demo):
    _, folder, _, _ = demo
    text = (folder / "summary.md").read_text()
    assert "1 participants" not in text and "1 trials" not in text
    assert "2 trials of 1 participant evaluated" in text
    assert "measured arm black" not in text and "measured arm thick and grey" in text
    for ref in re.finditer(r"(?:eq\.|Tables?) \d+\.\d+", text):
        near = text[max(0, ref.start() - 60) : ref.end() + 60]
        assert "Trivedi" in near, near  # every equation and table number names the source
    assert "eq. 6.21 of Trivedi's dissertation" in text
    assert "Table 6.6 of Trivedi's dissertation" in text
    assert "a frame converges when the palm is within 1 mm" in text
    assert "limits: table" not in text
    assert "*flagged*" in text and "*hand angle median*" in text


# --------------------------------------------------------------------------- evaluate CLI
@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    """``rhubm-qp evaluate data --out report --figures all`` on a copy of the bundled sample,
    every path given relative, from a folder of its own (stdout and stderr kept)."""
    import contextlib
    import io
    import os

    from rhubm_qp.cli import main

    where = tmp_path_factory.mktemp("evaluate")
    shutil.copytree(sample_folder(), where / "data")
    before = Path.cwd()
    out = io.StringIO()
    os.chdir(where)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            args = ["evaluate", "data", "--out", "report", "--methods", "ln,wln_cwm"]
            args += ["--tasks", "forward_reach", "--figures", "all", "--no-cache", "--quiet"]
            code = main(args)
    finally:
        os.chdir(before)
    assert code == 0, out.getvalue()
    return where, where / "report", out.getvalue()


def test_no_machine_path_in_an_evaluate_report_and_its_log(evaluated):
    where, folder, log = evaluated
    assert _grep(folder, _machine_paths(where)) == []
    assert not any(n + "/" in log for n in _machine_paths(where)), log
    assert "report/summary.md" in log and "wall from the command's start" in log


def test_no_machine_path_in_a_docstring_or_message_of_the_package():
    machine = [str(ROOT.parent) + "/", str(Path.home()) + "/"]
    for path in (ROOT / "rhubm_qp").rglob("*.py"):
        text = path.read_text()
        assert not [m for m in machine if m in text], path


def test_every_evaluate_report_holds_the_chain_as_osim_and_mjcf(evaluated):
    import mujoco

    _, folder, _ = evaluated
    model = mujoco.MjModel.from_xml_path(str(folder / "model_ADL003.xml"))
    assert model.njnt == len(JOINT_NAMES)
    assert mujoco.MjModel.from_xml_path(str(folder / "model.xml")).njnt == len(JOINT_NAMES)
    assert (folder / "model_ADL003.osim").is_file()
    files = (folder / "summary.md").read_text().split("\n## Files\n", 1)[1]
    assert "`model_ADL003.xml`: the same chain for MuJoCo" in files


# ----------------------------------------------------------------------- training data
@pytest.fixture(scope="module")
def known(tmp_path_factory):
    root = tmp_path_factory.mktemp("known")
    return evaluate(write_dataset(root / "data", left=LEFT), specs())


def _learned(evaluation, label, people):
    outcomes = tuple(
        replace(
            o,
            methods=tuple(
                replace(m, training_participants=people) if m.label == label else m
                for m in o.methods
            ),
        )
        if o.ok
        else o
        for o in evaluation.outcomes
    )
    return replace(evaluation, outcomes=outcomes)


def _captured_figures(monkeypatch):
    import matplotlib.figure

    figures = []
    monkeypatch.setattr(
        matplotlib.figure.Figure, "savefig", lambda self, *a, **k: figures.append(self)
    )
    return figures


def test_every_cell_figure_and_row_on_training_data_is_marked(known, tmp_path, monkeypatch):
    from rhubm_qp.evaluate.report.figures import rms_figure

    evaluation = _learned(known, "wln_cwm", ("P01",))
    write_report(evaluation, tmp_path, figures="none")
    text = (tmp_path / "summary.md").read_text()
    # every table: the overview (per task and arm), per-joint tables, elbow/swivel
    for heading in ("## Mean RMS of the 7 arm joints [deg]", "## Elbow position and swivel"):
        table = text.split(heading, 1)[1].split("\n## ", 1)[0]
        head = next(line for line in table.splitlines() if line.startswith("| task |"))
        col = [c.strip() for c in head.strip("|").split("|")].index("wln_cwm")
        for line in table.splitlines():
            if line.startswith(("| reach |", "| lift |")):
                cell = [c.strip() for c in line.strip("|").split("|")][col]
                assert cell.endswith("*(training data)*"), (heading, line)  # P01 in each
    reach = text.split("## reach", 1)[1].split("\n## ", 1)[0]
    head = "| joint |" + reach.split("| joint |", 1)[1].splitlines()[0]
    col = next(
        i for i, c in enumerate(head.strip("|").split("|")) if c.strip().startswith("wln_cwm")
    )
    rows = [line for line in reach.splitlines() if line.startswith("| ") and line != head]
    rows = rows[: len(JOINT_NAMES) + 2]  # the pooled table: 10 joints, the sum, the arm mean
    for line in rows:
        cell = [c.strip() for c in line.strip("|").split("|")][col]
        assert cell.endswith("*(training data)*"), line
    for name in ("rms.csv", "measures.csv", "frames.csv"):
        for row in csv.DictReader((tmp_path / name).open()):
            expected = "1" if (row["method"], row["participant"]) == ("wln_cwm", "P01") else "0"
            assert row["training_data"] == expected, (name, row)
    figures = _captured_figures(monkeypatch)
    rms_figure(evaluation, "reach", tmp_path / "rms.png")
    legend = [t.get_text() for t in figures[-1].legends[0].get_texts()]
    assert [t for t in legend if "(training data)" in t] == [
        t for t in legend if t.startswith("wln_cwm")
    ]
    # the same method on people it never saw: held out, and no training-data mark anywhere
    held = _learned(known, "wln_cwm", ("P99",))
    write_report(held, tmp_path / "held", figures="none")
    text = (tmp_path / "held" / "summary.md").read_text()
    assert "training data" not in text.lower().replace("training_data", "")
    assert "wln_cwm (held out)" in text


# ---------------------------------------------------------------------------- left arms
def test_left_arm_mot_uses_the_left_coordinates_unmirrored(known, tmp_path):
    """Rajagopal2016.osim's left shoulder (acromial_l) turns about z, -x, -y for arm_flex_l,
    arm_add_l, arm_rot_l, and the torso (not mirrored) about z, x, y: the humerus written for
    the left arm is the mirror image (z -> -z) of the tracked right-arm humerus."""
    from rhubm_qp.body.conventions import humerus_rotation_matrix, torso_rotation_matrix
    from rhubm_qp.datasets.io import read_mot

    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        x, y, z = axis
        k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]], float)
        return np.eye(3) + s[:, None, None] * k + (1 - c)[:, None, None] * (k @ k)

    write_report(known, tmp_path, figures="summary")
    outcome = next(o for o in known.outcomes if o.key.side == "L")
    path = tmp_path / "mot" / f"{outcome.key.stem}_wln_cwm.mot"
    table = read_mot(path)
    names = list(table.names)
    arm = [n for n in names if n.startswith(("arm_", "elbow_", "pro_sup", "wrist_"))]
    assert arm and all(n.endswith("_l") for n in arm)
    assert not [n for n in names if n.endswith("_r")]
    d = {n: np.asarray(table.values[:, i], float) for i, n in enumerate(names)}  # [rad]
    torso = rot((0, 0, 1), d["lumbar_extension"]) @ rot((1, 0, 0), d["lumbar_bending"])
    torso = torso @ rot((0, 1, 0), d["lumbar_rotation"])
    humerus = rot((0, 0, 1), d["arm_flex_l"]) @ rot((-1, 0, 0), d["arm_add_l"])
    humerus = humerus @ rot((0, -1, 0), d["arm_rot_l"])
    q = outcome.method("wln_cwm").q
    q = q[np.all(np.isfinite(q), axis=1)]
    mirror = np.diag([1.0, 1.0, -1.0])
    right = torso_rotation_matrix(q) @ humerus_rotation_matrix(q)
    np.testing.assert_allclose(torso @ humerus, mirror @ right @ mirror, atol=1e-6)
    np.testing.assert_allclose(torso, mirror @ torso_rotation_matrix(q) @ mirror, atol=1e-6)
    for j, name in enumerate(("elbow_flex_l", "pro_sup_l", "wrist_flex_l", "wrist_dev_l")):
        np.testing.assert_allclose(d[name] % (2 * np.pi), q[:, 6 + j] % (2 * np.pi), atol=1e-6)
    assert "left arm of Rajagopal2016.osim" in path.read_text()[:3000]


def test_left_animation_draws_a_left_arm_and_says_so(known, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from rhubm_qp.evaluate.report.animation import render_animation
    from rhubm_qp.evaluate.report.stick import project, stick_points

    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    outcome = next(o for o in known.outcomes if o.key.side == "L")
    render_animation(outcome, tmp_path / "a.gif", max_frames=1, dpi=30)
    fig = kept[-1]
    texts = [t.get_text() for t in fig.texts]
    assert any("(left arm)" in t for t in texts), texts
    front = next(a for a in fig.axes if a.get_title().startswith("front"))
    measured = front.get_lines()[0]  # the measured series, first frame
    points = stick_points(outcome.model, outcome.q_measured[:1])[0]
    points[:, 2] *= -1.0  # the left arm, where it is
    h, v = project(points, "front")
    np.testing.assert_allclose(measured.get_xdata(), h, atol=1e-12)
    np.testing.assert_allclose(measured.get_ydata(), v, atol=1e-12)
    assert "[m]" in front.get_xlabel() and "[m]" in front.get_ylabel()  # units on the panels
    assert h[5] > h[4]  # the left elbow lies to the viewer's right of the left shoulder


# ------------------------------------------------------------------ Rajagopal honesty
@pytest.mark.parametrize(
    ("joint", "value_deg", "hand_deg", "forearm_deg"),
    [
        ("forearm_pronation", 150.0, 60.0, 0.0),  # clamped onto 90
        # clamped onto 150 (2.618 rad in the .osim): the forearm turns too
        ("elbow_flexion", 160.0, 160.0 - np.rad2deg(2.618), 160.0 - np.rad2deg(2.618)),
        ("wrist_flexion", 30.0, 30.0, 0.0),  # locked at 0
        ("forearm_pronation", 45.0, 0.0, 0.0),  # inside: nothing moves
    ],
)
def test_rajagopal_clamping_error_is_the_closed_form(
    model, joint, value_deg, hand_deg, forearm_deg
):
    from rhubm_qp.evaluate.measures import rajagopal_clamp_errors

    q = np.zeros((1, 10))
    q[0, 4] = np.deg2rad(30.0)  # the arm off the hanging-arm singularity
    q[0, 6] = np.deg2rad(40.0)
    q[0, list(JOINT_NAMES).index(joint)] = np.deg2rad(value_deg)
    hand, forearm = rajagopal_clamp_errors(model, q)
    np.testing.assert_allclose([hand[0], forearm[0]], [hand_deg, forearm_deg], atol=1e-6)


def test_rajagopal_clamping_columns_match_the_summary(demo):
    from rhubm_qp.evaluate.measures import median_and_max, rajagopal_clamp_errors

    _, folder, _, _ = demo
    rows = list(csv.DictReader((folder / "measures.csv").open()))
    text = (folder / "summary.md").read_text()
    table = text.split("**What the clamping does to the hand.**", 1)[1]
    lines = [line for line in table.splitlines() if line.startswith("| ADL003")]
    head = next(line for line in table.splitlines() if line.startswith("| trial |"))
    labels = [c.strip() for c in head.strip("|").split("|")][1:]
    assert len(lines) == 2
    for row in rows:
        key = f"| ADL003 {row['task']} #{row['trial']} ({row['side']}) |"
        cells = [
            c.strip() for c in next(x for x in lines if x.startswith(key)).strip("|").split("|")
        ]
        cell = cells[1 + labels.index(row["method"])]
        hm, hx, fm, fx = (
            float(row[f"rajagopal_{p}_{s}_deg"])
            for p in ("hand", "forearm")
            for s in ("median", "max")
        )
        # the CSV holds 2 decimals, the summary 1 of the unrounded number: rounding the CSV's
        # again may move the last digit by one (32.349 -> "32.35" -> 32.4, the summary 32.3)
        hand_part, forearm_part = cell.removeprefix("hand ").split("; forearm ")
        shown = [float(v) for v in (*hand_part.split(" / "), *forearm_part.split(" / "))]
        np.testing.assert_allclose(shown, [hm, hx, fm, fx], atol=0.05 + 1e-9)
        assert (
            cell == f"hand {shown[0]:.1f} / {shown[1]:.1f}; forearm {shown[2]:.1f} / {shown[3]:.1f}"
        )
    forward = [r for r in rows if r["task"] == "forward_reach"]
    assert min(float(r["rajagopal_hand_median_deg"]) for r in forward) > 40.0  # pro_sup > 90
    assert "Use `model_<participant>.osim` with the `_rhubm.mot` files whenever" in text
    # the measured series' column from the same closed-form function
    from rhubm_qp.datasets import UEADL

    trial = UEADL(sample_folder()).load("ADL003", "forward_reach", 1)
    hand, fore = rajagopal_clamp_errors(trial.model, trial.q)
    (hm, hx), (fm, fx) = median_and_max(hand), median_and_max(fore)
    line = next(x for x in lines if "forward_reach" in x)
    assert f"hand {hm:.1f} / {hx:.1f}; forearm {fm:.1f} / {fx:.1f}" in line


# ----------------------------------------------------------------------------- figures
def test_rms_figure_has_no_axis_below_zero_and_names_identical_methods(
    known, tmp_path, monkeypatch
):
    """A table whose spread is larger than its mean (pronation 26.7 +- 39.0 drew a bar to -12):
    the figure draws dots per trial, not mean +- st.d., and every axis starts at or above 0."""
    from rhubm_qp.evaluate.report.figures import rms_table_figure
    from rhubm_qp.evaluate.results import MeanRMS

    figures = _captured_figures(monkeypatch)
    trials = np.array([[1.0] * 10, [2.0] * 10, [80.0] * 10])
    table = {
        lab: MeanRMS(trials.mean(0), trials.std(0, ddof=1), 3, 100) for lab in ("wln_cwm", "qp_cwm")
    }
    rms_table_figure(
        table, JOINT_NAMES, "drink", "R", tmp_path / "r.png", per_trial=dict.fromkeys(table, trials)
    )
    fig = figures[-1]
    (ax,) = fig.axes
    assert trials.std(0, ddof=1)[0] > trials.mean(0)[0]  # mean - st.d. would be below 0
    assert min(ax.get_xlim()) >= 0.0 and min(ax.get_ylim()) >= 0.0
    for line in ax.get_lines():
        assert np.all(np.asarray(line.get_xdata(), float) >= 0.0)
    for patch in ax.patches:
        assert patch.get_x() >= 0.0
    caption = " ".join(t.get_text() for t in fig.texts)
    assert "Identical numbers" in caption and "wln_cwm and qp_cwm" in caption
    markers = {line.get_marker() for line in ax.get_lines()}
    assert len(markers) == 2  # the identical methods keep markers of their own


def test_a_method_keeps_its_colour_across_reports(known, tmp_path, monkeypatch):
    from matplotlib.colors import to_hex

    from rhubm_qp.evaluate.report.figures import rms_figure, trajectory_figure
    from rhubm_qp.evaluate.report.styles import FALLBACK_COLOURS, METHOD_COLOURS, method_colour

    figures = _captured_figures(monkeypatch)
    colours = []
    for labels in (["ln", "wln_cwm"], ["qp_cwm", "wln", "wln_cwm"]):
        chosen = [s for s in known.methods if s.label in labels]
        sub = replace(
            known,
            methods=tuple(chosen),
            outcomes=tuple(
                replace(o, methods=tuple(m for m in o.methods if m.label in labels))
                for o in known.outcomes
            ),
        )
        rms_figure(sub, "reach", tmp_path / "r.png")
        (ax,) = figures[-1].axes
        bars = {c.get_label().split(":")[0]: c for c in ax.containers}
        colours.append(to_hex(bars["wln_cwm"].patches[0].get_facecolor(), keep_alpha=False))
        outcome = next(o for o in sub.outcomes if o.ok)
        trajectory_figure(outcome, sub.joint_names, tmp_path / "t.png")
        line = next(x for x in figures[-1].axes[0].get_lines() if x.get_label() == "wln_cwm")
        colours.append(to_hex(line.get_color()))
    assert len(set(colours)) == 1 and colours[0] == METHOD_COLOURS["wln_cwm"] == "#e69f00"
    # a user's method: a colour of its own from its name's hash, the same whatever else is drawn
    assert method_colour("mypkg.mod:recipe") in FALLBACK_COLOURS
    assert method_colour("mypkg.mod:recipe") == method_colour("mypkg.mod:recipe")


def test_the_colour_map_covers_every_builtin_method():
    from rhubm_qp.evaluate.report.styles import METHOD_COLOURS
    from rhubm_qp.ik import METHOD_NAMES

    assert tuple(METHOD_COLOURS) == METHOD_NAMES
    assert len(set(METHOD_COLOURS.values())) == len(METHOD_NAMES)


# ----------------------------------------------------------------------- wording, wall
def test_lookup_reads_no_ik_not_not_converged(known, tmp_path):
    direct = replace(
        known,
        outcomes=tuple(
            replace(
                o,
                methods=tuple(
                    replace(m, tracks_hand=False, converged=np.zeros_like(m.converged))
                    if m.label == "ln"
                    else m
                    for m in o.methods
                ),
            )
            for o in known.outcomes
        ),
    )
    write_report(direct, tmp_path, figures="none")
    text = (tmp_path / "summary.md").read_text()
    assert "ln: no IK (direct prediction)" in text
    assert not re.search(r"(?<!\w)ln: \d+ of \d+ frames not converged", text)
    assert re.search(r"(?<!\w)wln: \d+ of \d+ frames not converged", text)  # the others do


def test_wall_time_counts_from_the_commands_start(known, tmp_path, monkeypatch):
    """A clock of our own (the report reads 1000 s when it starts writing, 1002.5 s when it
    writes the summary): a command started at 900 s has a wall time of 102.5 s, 2.5 s of it
    the report's."""
    from types import SimpleNamespace

    from rhubm_qp.evaluate.report import writers

    ticks = iter([1000.0, 1002.5])
    monkeypatch.setattr(writers, "time", SimpleNamespace(perf_counter=lambda: next(ticks)))
    write_report(known, tmp_path, figures="none", started=900.0)
    text = (tmp_path / "summary.md").read_text()
    assert "**Wall time:** 102.5 s from the command's start" in text
    assert "writing the report 2.5 s" in text
    assert f"tracking {known.seconds:.1f} s" in text


def test_schedule_names_shipped_and_as_given(tmp_path):
    from rhubm_qp.evaluate.schedules import as_given, schedule_label
    from rhubm_qp.ik.phases import load_schedule

    assert schedule_label(load_schedule("drink")) == "shipped:drink"
    shutil.copy(load_schedule("drink").source, tmp_path / "drink.toml")
    mine = load_schedule(tmp_path / "drink.toml")
    assert schedule_label(mine) == str(tmp_path / "drink.toml")
    assert as_given(str(tmp_path / "drink.toml"), {str(tmp_path): "mine"}) == "mine/drink.toml"
    assert sorted(OFFSETS)  # the known-answers methods are untouched by the renaming
