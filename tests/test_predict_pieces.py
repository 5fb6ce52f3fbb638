"""The prediction's pieces against independent numbers (no data, no tracking): the position-only
orientation lookup (brute-force nearest frames, scipy's rotation mean), the figures' drawn
values (read back at ``savefig``), the position-only hand task's rows (central differences) and
``--start``'s columns (by name)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from rhubm_testing import random_q
from scipy.spatial.transform import Rotation

import rhubm_qp
from rhubm_qp.body.joints import JOINT_NAMES
from rhubm_qp.prior.lookup import SUBJECT_FIELDS


@pytest.fixture
def captured(monkeypatch):
    """The figures saved while the test runs (nothing is written)."""
    import matplotlib.figure

    figures = []
    monkeypatch.setattr(
        matplotlib.figure.Figure, "savefig", lambda self, *a, **k: figures.append(self)
    )
    return figures


def _table(model: rhubm_qp.UpperBodyModel, q: np.ndarray) -> SimpleNamespace:
    """A prior whose lookup table holds postures ``q`` of one person, ``model``."""
    values = tuple(float(getattr(model.subject, f)) for f in SUBJECT_FIELDS)
    table = SimpleNamespace(q=q, person=np.zeros(q.shape[0], int), subjects=(values,))
    return SimpleNamespace(lookup=table)


def test_the_orientation_lookup_is_the_mean_of_the_nearest_frames_in_arm_lengths():
    """A table of 400 postures of a 1.60 m person, asked for a 1.95 m person's palm at the same
    places relative to the shoulder *in units of the arm length*: each answer is the rotation
    mean (scipy's, Markley's chordal one) of the NEIGHBOURS table frames nearest by brute
    force, and with one neighbour the answer is exactly the hand rotation of the frame asked for."""
    import rhubm_qp.prior.orientation as orientation

    small = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.60, 60))
    tall = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.95, 90))
    q = random_q(small, np.random.default_rng(7), 400)
    prior = _table(small, q)

    def relative(model, palm):
        s0 = model.landmarks(np.zeros(10))["shoulder"]
        return (palm - s0) / (model.subject.upper_arm + model.subject.forearm)

    pose = small.hand_pose(q)
    rel = relative(small, pose[:, :3, 3])
    picks = [3, 50, 121, 250, 399]
    s0 = tall.landmarks(np.zeros(10))["shoulder"]
    palms = s0 + rel[picks] * (tall.subject.upper_arm + tall.subject.forearm)
    time = np.arange(len(picks)) * 100.0  # far apart in time: the smoothing is nil
    got = orientation.lookup_orientation(prior, tall, palms, time)
    for k, i in enumerate(picks):
        nearest = np.argsort(np.linalg.norm(rel - rel[i], axis=1))[: orientation.NEIGHBOURS]
        mean = Rotation.from_matrix(pose[nearest, :3, :3]).mean().as_matrix()
        np.testing.assert_allclose(got[k], mean, atol=1e-9)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(orientation, "NEIGHBOURS", 1)
        one = orientation.lookup_orientation(prior, tall, palms, time)
    np.testing.assert_allclose(one, pose[picks, :3, :3], atol=1e-9)


def test_the_prediction_figures_draw_degrees_and_millimetres(captured, tmp_path):
    """angles.png draws each joint's angle in degrees under its own short name; hand_error.png
    the palm distance in mm and the orientation error in degrees."""
    from rhubm_qp.evaluate.report.figures import SHORT_NAMES
    from rhubm_qp.prediction.figures import angles_figure, hand_error_figure

    n = 30
    time = np.linspace(0.0, 1.45, n)
    q = np.deg2rad(np.outer(np.sin(time), np.arange(1, 11) * 7.0))  # joint j: 7 (j + 1) deg
    position_error = np.linspace(0.0, 2e-3, n)
    angle_error = np.deg2rad(np.linspace(0.0, 0.8, n))
    prediction = SimpleNamespace(
        q=q,
        time=time,
        model=SimpleNamespace(joint_names=JOINT_NAMES),
        method="qp_human",
        position_error=position_error,
        angle_error=angle_error,
    )
    angles_figure(prediction, tmp_path / "angles.png")
    drawn = {ax.get_title(): ax.get_lines()[0] for ax in captured[-1].axes if ax.get_lines()}
    assert len(drawn) == 10
    for j, name in enumerate(JOINT_NAMES):
        line = drawn[SHORT_NAMES.get(name, name)]
        np.testing.assert_allclose(line.get_xdata(), time)
        np.testing.assert_allclose(line.get_ydata(), 7.0 * (j + 1) * np.sin(time), atol=1e-9)
    hand_error_figure(prediction, tmp_path / "hand_error.png")
    top, bottom = captured[-1].axes
    np.testing.assert_allclose(top.get_lines()[0].get_ydata(), np.linspace(0.0, 2.0, n))
    np.testing.assert_allclose(bottom.get_lines()[0].get_ydata(), np.linspace(0.0, 0.8, n))


def test_the_position_only_task_rows_are_the_palm_positions_derivative():
    """HandPositionTask, soft and hard: its Jacobian and equality rows are the central
    differences of the palm position, its error the palm's offset from the target; the target's
    orientation changes nothing."""
    from rhubm_qp.tasks import HandPositionTask

    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.75, 70))
    rng = np.random.default_rng(11)
    q, target_q = random_q(model, rng, 2)
    target = model.hand_pose(target_q)
    turned = target.copy()
    turned[:3, :3] = Rotation.from_rotvec([0.3, -0.5, 0.2]).as_matrix() @ target[:3, :3]
    h = 1e-6
    fd = np.column_stack(
        [
            (model.hand_pose(q + h * e)[:3, 3] - model.hand_pose(q - h * e)[:3, 3]) / (2 * h)
            for e in np.eye(10)
        ]
    )
    offset = model.hand_pose(q)[:3, 3] - target[:3, 3]
    kin = model.single_kinematics().at(q)
    for goal in (target, turned):
        task = HandPositionTask(hard=False)
        task.set_target(goal)
        error, jac = task.error_and_jacobian(kin)
        np.testing.assert_allclose(jac, fd, atol=1e-6)
        np.testing.assert_allclose(error, offset, atol=1e-9)
        hard = HandPositionTask(gain=0.5, hard=True)
        hard.set_target(goal)
        rows, rhs = hard.equality(kin)
        np.testing.assert_allclose(rows, fd, atol=1e-6)
        np.testing.assert_allclose(rhs, -0.5 * offset, atol=1e-9)


def test_a_start_posture_is_read_by_its_column_names(tmp_path):
    """--start FILE: the joints are taken by their header names, whatever the column order and
    the other columns (a time column first, as in angles.csv)."""
    from rhubm_qp.cli.predict import read_start

    values = np.deg2rad(np.arange(1, 11) * 5.0)
    order = [*reversed(range(10))]
    header = ["time", *(JOINT_NAMES[j] for j in order), "note"]
    row = ["0.25", *(repr(float(values[j])) for j in order), "7"]
    file = tmp_path / "start.csv"
    file.write_text(",".join(header) + "\n" + ",".join(row) + "\n")
    np.testing.assert_allclose(read_start(file), values, atol=0)


def test_hand_quaternions_are_scalar_first_with_qw_not_negative(tmp_path):
    """The HAND file's quaternions (written by write_hand_csv) against scipy's: the same
    rotation, scalar first, the sign with qw >= 0 as documented (turns past 180 deg included);
    and read back, the same matrices."""
    from rhubm_qp.prediction import hand_path, read_hand_csv, write_hand_csv

    rot = Rotation.from_rotvec(
        [[0.0, 0.0, 0.5], [0.0, 0.0, 3.0], [2.0, -2.0, 1.0], [0.0, -3.1, 0.0], [0.1, 0.2, 0.3]]
    )
    xyzw = rot.as_quat()
    expected = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    expected *= np.where(expected[:, :1] < 0, -1.0, 1.0)
    file = tmp_path / "hand.csv"
    position = np.full((5, 3), 0.3)
    write_hand_csv(file, hand_path(np.arange(5) * 0.01, position, rotation=rot.as_matrix()))
    with file.open() as handle:
        rows = [line.split(",") for line in handle.read().splitlines()]
    assert rows[0] == ["time", "x", "y", "z", "qw", "qx", "qy", "qz"]
    written = np.array(rows[1:], dtype=float)[:, 4:]
    np.testing.assert_allclose(written, expected, atol=1e-12)
    assert np.all(written[:, 0] >= 0.0)
    np.testing.assert_allclose(read_hand_csv(file).rotation, rot.as_matrix(), atol=1e-12)
