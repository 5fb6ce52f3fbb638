"""The chain as an OpenSim model: loaded and driven by the ``opensim`` package itself."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from rhubm_testing import random_q

import rhubm_qp
from rhubm_qp.exceptions import ConventionError

osim = pytest.importorskip("opensim")

MARKERS = ("shoulder", "elbow", "wrist", "hand")


@pytest.fixture(scope="module")
def opensim_model(model, tmp_path_factory):
    path = tmp_path_factory.mktemp("osim") / "model.osim"
    path.write_text(model.osim())
    loaded = osim.Model(str(path))
    state = loaded.initSystem()
    return loaded, state


def _vec(v) -> np.ndarray:
    return np.array([v.get(i) for i in range(3)])


def _drive(loaded, state, names, q, enforce=False):
    coordinates = loaded.getCoordinateSet()
    for name, value in zip(names, q, strict=True):
        coordinates.get(name).setValue(state, float(value), enforce)
    loaded.realizePosition(state)


def _markers(loaded, state) -> dict[str, np.ndarray]:
    markers = loaded.getMarkerSet()
    return {m: _vec(markers.get(m).getLocationInGround(state)) for m in MARKERS}


def test_markers_and_hand_frame_follow_the_model_over_200_postures(model, opensim_model, rng):
    loaded, state = opensim_model
    palm = osim.PhysicalFrame.safeDownCast(loaded.getComponent("/bodyset/hand/palm"))
    q = random_q(model, rng, 200)
    expected = model.landmarks(q)
    hand = model.hand_pose(q)
    worst_marker = worst_rotation = 0.0
    for k in range(q.shape[0]):
        _drive(loaded, state, model.joint_names, q[k])
        got = _markers(loaded, state)
        for name in MARKERS:
            worst_marker = max(worst_marker, np.abs(got[name] - expected[name][k]).max())
        pose = palm.getTransformInGround(state)
        rot = np.array([[pose.R().get(i, j) for j in range(3)] for i in range(3)])
        worst_rotation = max(worst_rotation, np.abs(rot - hand[k, :3, :3]).max())
        np.testing.assert_allclose(_vec(pose.p()), hand[k, :3, 3], atol=1e-9)
    assert worst_marker < 1e-6  # measured: ~1e-15 m
    assert worst_rotation < 1e-9


def test_segment_cylinders_lie_along_the_segments(model, opensim_model, rng):
    loaded, state = opensim_model
    sticks = {
        "/bodyset/humerus/humerus": ("shoulder", "elbow"),
        "/bodyset/radius/forearm": ("elbow", "wrist"),
    }
    for q in random_q(model, rng, 5):
        _drive(loaded, state, model.joint_names, q)
        marks = model.landmarks(q)
        for path, (a, b) in sticks.items():
            frame = osim.PhysicalFrame.safeDownCast(loaded.getComponent(path))
            pose = frame.getTransformInGround(state)
            y = np.array([pose.R().get(i, 1) for i in range(3)])
            segment = marks[b] - marks[a]
            np.testing.assert_allclose(_vec(pose.p()), (marks[a] + marks[b]) / 2, atol=1e-12)
            np.testing.assert_allclose(y, segment / np.linalg.norm(segment), atol=1e-12)


def test_coordinates_ranges_bodies_and_masses(model, opensim_model):
    loaded, state = opensim_model
    coordinates = loaded.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    assert names == list(model.joint_names)
    for i, name in enumerate(names):
        c = coordinates.get(name)
        assert c.getRangeMin() == pytest.approx(model.lower[i], abs=1e-12)
        assert c.getRangeMax() == pytest.approx(model.upper[i], abs=1e-12)
        assert not c.getDefaultClamped() and not c.getDefaultLocked()
        # zero (the anatomical posture) where the limits allow, else the nearest limit
        assert c.getDefaultValue() == pytest.approx(np.clip(0.0, model.lower[i], model.upper[i]))
        assert c.getMotionType() == osim.Coordinate.Rotational
    bodies = loaded.getBodySet()
    masses = {bodies.get(i).getName(): bodies.get(i).getMass() for i in range(bodies.getSize())}
    segments = model.subject.segment_masses
    assert masses["torso"] == pytest.approx(segments["torso"])
    assert masses["humerus"] == pytest.approx(segments["upper_arm"])
    assert masses["radius"] == pytest.approx(segments["forearm"])
    assert masses["hand"] == pytest.approx(segments["hand"])
    assert masses["ulna"] == 0.0 and masses["humerus_1"] == 0.0  # intermediate, massless
    assert loaded.getTotalMass(state) == pytest.approx(sum(segments.values()))


def test_mass_matrix_equals_mujocos(model, opensim_model, rng):
    """Inertias checked against an independent build: MuJoCo's mass matrix of the MJCF (whose
    bodies are the DH frames, with 1e-9 kg intermediate bodies)."""
    loaded, state = opensim_model
    mj = mujoco.MjModel.from_xml_string(model.mjcf())
    data = mujoco.MjData(mj)
    for q in random_q(model, rng, 3):
        _drive(loaded, state, model.joint_names, q)
        loaded.realizeDynamics(state)
        matrix = osim.Matrix()
        loaded.getMatterSubsystem().calcM(state, matrix)
        m_osim = np.array([[matrix.get(i, j) for j in range(10)] for i in range(10)])
        data.qpos[:] = q
        mujoco.mj_forward(mj, data)
        m_mj = np.zeros((10, 10))
        try:
            mujoco.mj_fullM(mj, data, m_mj)  # MuJoCo >= 3.3
        except TypeError:
            mujoco.mj_fullM(mj, m_mj, data.qM)
        np.testing.assert_allclose(m_osim, m_mj, atol=1e-7)


def test_mot_in_model_coordinates_plays_back_exactly(model, opensim_model, rng, tmp_path):
    """The report's ``*_rhubm.mot``, read as OpenSim reads it (TimeSeriesTable, degrees), drives
    the markers onto the model's landmarks, also outside the limits (unclamped)."""
    from rhubm_qp.evaluate.report.opensim_files import write_model_mot

    loaded, state = opensim_model
    q = random_q(model, rng, 40)
    q[:5, 7] = model.upper[7] + 0.3  # past the pronation limit: shown as written
    time = np.arange(40) / 100.0
    path = tmp_path / "trial_rhubm.mot"
    notes = write_model_mot(path, time, q, model, "trial", "model.osim")
    assert [n.coordinate for n in notes] == ["forearm_pronation"] and notes[0].frames == 5
    assert "forearm_pronation: 5 of 40 frames outside" in path.read_text()

    table = osim.TimeSeriesTable(str(path))
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    labels = list(table.getColumnLabels())
    assert labels == list(model.joint_names)
    values = np.deg2rad(table.getMatrix().to_numpy())
    expected = model.landmarks(q)
    for k in range(values.shape[0]):
        _drive(loaded, state, labels, values[k], enforce=True)  # as the GUI: clamps if clamped
        got = _markers(loaded, state)
        for name in MARKERS:
            np.testing.assert_allclose(got[name], expected[name][k], atol=1e-9)


def test_a_model_with_other_joints_is_refused(subject):
    class Renamed(rhubm_qp.UpperBodyModel):
        joint_names = ("a", *rhubm_qp.UpperBodyModel.joint_names[1:])

    with pytest.raises(ConventionError, match="joint names"):
        Renamed(subject).osim()


def test_report_model_spans_every_trials_limits(model):
    from rhubm_qp.evaluate.report.opensim_files import _widest

    narrow = rhubm_qp.UpperBodyModel(model.subject, limits=(model.lower + 0.1, model.upper))
    wide = rhubm_qp.UpperBodyModel(model.subject, limits=(model.lower, model.upper + 0.2))
    assert _widest([model, model]) is model
    both = _widest([narrow, wide])
    np.testing.assert_array_equal(both.lower, model.lower)
    np.testing.assert_array_equal(both.upper, model.upper + 0.2)
    assert both.subject is model.subject
