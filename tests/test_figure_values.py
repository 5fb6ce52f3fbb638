"""What the figures draw, read back from the matplotlib figures themselves (each figure is
captured at ``savefig``), and the dominance table: the RMS bars and their error bars are the
tables' means and standard deviations, trajectories are in degrees, stick figures are the
model's points, the dominance figures draw the curves and the SPM{t} of ``a - b``."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from known_answers import OFFSETS, expected_rms, sample_std, specs, task_keys, write_dataset
from scipy.ndimage import gaussian_filter1d

from rhubm_qp.body.model import JOINT_NAMES
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.analysis import phase_dominance


@pytest.fixture
def captured(monkeypatch):
    """The figures saved while the test runs (nothing is written)."""
    import matplotlib.figure

    figures = []
    monkeypatch.setattr(
        matplotlib.figure.Figure, "savefig", lambda self, *a, **k: figures.append(self)
    )
    return figures


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory):
    return evaluate(write_dataset(tmp_path_factory.mktemp("figures") / "data"), specs())


def test_figures_draw_the_tables_and_the_angles_in_degrees(evaluation, captured, tmp_path):
    from matplotlib.container import BarContainer

    from rhubm_qp.evaluate.report.figures import SHORT_NAMES, rms_figure, trajectory_figure

    rms_figure(evaluation, "reach", tmp_path / "rms.png")
    (ax,) = captured[-1].axes
    bars = [c for c in ax.containers if isinstance(c, BarContainer)]
    assert len(bars) == len(OFFSETS)
    keys = task_keys("reach")
    for bar, label in zip(bars, OFFSETS, strict=True):
        values = np.array([expected_rms(k, label) for k in keys])
        widths = [patch.get_width() for patch in bar.patches]
        np.testing.assert_allclose(widths, values.mean(axis=0), atol=1e-9)
        assert bar.errorbar is None  # no mean +- st.d. bar: it ran below 0 for an RMS
        dots = [line for line in ax.get_lines() if line.get_gid() == f"trials:{label}"]
        assert len(dots) == len(keys)  # one row of dots per trial, each trial's RMS per joint
        drawn = sorted(tuple(np.round(d.get_xdata(), 9)) for d in dots)
        assert drawn == sorted(tuple(np.round(v, 9)) for v in values)
        arm = values.mean(axis=0)[3:].mean()  # the summary table's "mean of 7 arm joints"
        assert bar.get_label() == f"{label}: mean of 7 arm joints {arm:.2f}°"
    assert sample_std(values).max() > 0.5  # the trials differ: the dots are not one point
    assert ax.get_xlim()[0] == 0.0 and min(ax.get_ylim()) > 0.0  # no axis below 0

    outcome = next(o for o in evaluation.outcomes if o.key.stem == "P02_reach_1_R")
    trajectory_figure(outcome, evaluation.joint_names, tmp_path / "t.png")
    axes = captured[-1].axes
    for j, joint in enumerate(JOINT_NAMES):
        ax = next(a for a in axes if a.get_title().split("   (RMS")[0] == SHORT_NAMES[joint])
        lines = {line.get_label(): line for line in ax.get_lines()}
        np.testing.assert_allclose(
            lines["measured (markers)"].get_ydata(), np.rad2deg(outcome.q_measured[:, j])
        )
        for m in outcome.methods:
            np.testing.assert_allclose(lines[m.label].get_ydata(), np.rad2deg(m.q[:, j]))
        np.testing.assert_allclose(lines["ln"].get_xdata(), outcome.time - outcome.time[0])


def test_arm_figure_draws_the_model_points(model, captured, tmp_path):
    """Trunk top: ``height * (sin q2, cos q2, 0)`` for a pure torso flexion q2 (forward),
    ``height * (0, cos q1, sin q1)`` for a pure lateral flexion q1 (to the right); the arm's
    points are the model's landmarks; front view (z, y), side view (x, y)."""
    from rhubm_qp.evaluate.report.arm_figures import arm_figure, stick_points

    height = model.landmarks(np.zeros(10))["shoulder"][1]
    q = np.tile(np.deg2rad([0, 0, 0, 30, 60, 0, 80, 20, 0, 0.0]), (3, 1))
    q[1, 1] = np.deg2rad(30.0)
    q[2, 0] = np.deg2rad(20.0)
    points = stick_points(model, q)
    np.testing.assert_allclose(points[:, 0], 0.0)
    np.testing.assert_allclose(points[0, 1], [0.0, height, 0.0], atol=1e-12)
    a, b = np.deg2rad(30.0), np.deg2rad(20.0)
    forward = height * np.array([np.sin(a), np.cos(a), 0.0])
    np.testing.assert_allclose(points[1, 1], forward, atol=1e-12)
    np.testing.assert_allclose(
        points[2, 1], height * np.array([0.0, np.cos(b), np.sin(b)]), atol=1e-12
    )
    marks = model.landmarks(q)
    for i, name in enumerate(("shoulder", "elbow", "wrist", "hand"), start=2):
        np.testing.assert_allclose(points[:, i], marks[name], atol=1e-12)
    arm_figure(model, q, ["A", "N", "B"], tmp_path / "arm.png")
    front, side = captured[-1].axes
    for ax, h in ((front, 2), (side, 0)):
        lines = ax.get_lines()
        for k in range(3):
            trunk, arm = lines[2 * k], lines[2 * k + 1]
            np.testing.assert_allclose(trunk.get_xdata(), points[k, :3, h])
            np.testing.assert_allclose(trunk.get_ydata(), points[k, :3, 1])
            np.testing.assert_allclose(arm.get_xdata(), points[k, 2:, h])
            np.testing.assert_allclose(arm.get_ydata(), points[k, 2:, 1])


def _dominance(rule: str = "mean_pairwise"):
    """Three criteria over 8 subjects and two phases: P1 A > B > C; P2 A == B > C (a tie)."""
    rng = np.random.default_rng(11)
    n = 201
    u = np.arange(n) / 100.0
    trials = []
    for _ in range(8):
        noise = [gaussian_filter1d(rng.normal(size=n), 5) * 0.03 for _ in range(3)]
        a = np.where(u <= 1.0, 0.9, 0.8) + noise[0]
        b = np.where(u <= 1.0, 0.6, 0.8) + noise[1]
        b[u >= 1.0] = a[u >= 1.0]
        c = 0.3 + noise[2]
        trials.append({"A": a, "B": b, "C": c})
    return phase_dominance(trials, [[0, 100, 200]] * 8, normalisation="none", rule=rule)


def test_dominance_figures_draw_the_means_and_the_t_of_a_minus_b(captured, tmp_path):
    from rhubm_qp.evaluate.report.phase_figures import criteria_figure, spm_figure

    result = _dominance()
    criteria_figure(result, "task", tmp_path / "c.png")
    (ax,) = captured[-1].axes
    lines = ax.get_lines()
    for name in result.criteria:
        mean = result.mean(name)
        for p in range(2):
            drawn = next(
                line
                for line in lines
                if line.get_xdata()[0] == pytest.approx(100.0 * p)
                and np.allclose(line.get_ydata(), mean[p])
            )
            assert drawn is not None
    # the pair asked for as (C, A) is stored as (A, C): the figure must draw t of C - A
    spm_figure(result, "task", ("C", "A"), tmp_path / "s.png")
    _, bottom = captured[-1].axes
    for p, phase in enumerate(result.phases):
        stored = result.comparison(phase, "A", "C")
        assert (stored.a, stored.b) == ("A", "C")
        t_line = bottom.get_lines()[3 * p if np.isfinite(stored.threshold) else p]
        np.testing.assert_allclose(t_line.get_ydata(), -stored.t)
        assert np.nanmax(t_line.get_ydata()) < 0.0  # C is below A everywhere


def test_dominance_csv_marks_no_criterion_of_a_tied_phase(tmp_path):
    import csv

    from rhubm_qp.evaluate.report.dominance_report import write_dominance_csv

    result = _dominance()
    first, tied = result.summaries
    assert first.dominant == "A" and tied.dominant is None and tied.tied == ("A", "B")
    write_dominance_csv({"task": SimpleNamespace(dominance=result)}, tmp_path / "d.csv")
    with (tmp_path / "d.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["phase"], r["criterion"]) for r in rows] == [
        (p, c) for p in ("P1", "P2") for c in ("A", "B", "C")
    ]
    for r in rows:
        summary = first if r["phase"] == "P1" else tied
        assert float(r["score"]) == pytest.approx(summary.scores[r["criterion"]], abs=5e-5)
        expected = r["phase"] == "P1" and r["criterion"] == "A"
        assert r["dominant"] == ("true" if expected else "false"), r
