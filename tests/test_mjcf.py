"""The MJCF's visible geoms and viewer cameras, compiled and posed by MuJoCo."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from rhubm_testing import random_q

from rhubm_qp.body.mjcf import CAPSULE_RADIUS

#: capsule -> (length in Subject.lengths, first and last landmark)
SEGMENTS = {
    "torso": ("torso_height", "pelvis", "torso_top"),
    "shoulder_girdle": ("shoulder_offset", "torso_top", "shoulder"),
    "upper_arm": ("upper_arm", "shoulder", "elbow"),
    "forearm": ("forearm", "elbow", "wrist"),
    "hand": ("hand", "wrist", "hand"),
}


def _points(model, q):
    marks = dict(model.landmarks(q))
    zero = model.landmarks(np.zeros(10))
    marks["pelvis"] = np.zeros(3)
    marks["torso_top"] = model.segment_rotations(q)["torso"] @ [0.0, zero["shoulder"][1], 0.0]
    return marks


def test_capsules_sized_from_the_lengths_and_placed_along_the_segments(model, rng):
    mj = mujoco.MjModel.from_xml_string(model.mjcf())
    data = mujoco.MjData(mj)
    assert mj.ngeom == len(SEGMENTS)
    lengths = model.subject.lengths
    for name, (length_name, _, _) in SEGMENTS.items():
        g = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert g >= 0 and mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
        length = lengths[length_name]
        assert mj.geom_size[g, 1] == pytest.approx(length / 2, rel=1e-12)  # half-length
        assert mj.geom_size[g, 0] == pytest.approx(CAPSULE_RADIUS[name] * length, rel=1e-12)
        assert mj.geom_contype[g] == 0 and mj.geom_conaffinity[g] == 0
    for q in random_q(model, rng, 10):
        data.qpos[:] = q
        mujoco.mj_forward(mj, data)
        points = _points(model, q)
        for name, (_, start, end) in SEGMENTS.items():
            g = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, name)
            a, b = np.asarray(points[start]), np.asarray(points[end])
            np.testing.assert_allclose(data.geom_xpos[g], (a + b) / 2, atol=1e-12)
            axis = data.geom_xmat[g].reshape(3, 3)[:, 2]
            assert abs(axis @ (b - a)) / np.linalg.norm(b - a) == pytest.approx(1.0, abs=1e-12)


def test_geoms_add_no_mass_and_the_cameras_keep_y_up(model):
    mj = mujoco.MjModel.from_xml_string(model.mjcf())
    total = float(np.sum(mj.body_mass))
    assert total == pytest.approx(sum(model.subject.segment_masses.values()), abs=1e-6)
    data = mujoco.MjData(mj)
    mujoco.mj_forward(mj, data)
    for name in ("front", "side"):
        c = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_CAMERA, name)
        assert c >= 0
        xmat = data.cam_xmat[c].reshape(3, 3)
        np.testing.assert_allclose(xmat[:, 1], [0.0, 1.0, 0.0], atol=1e-12)  # screen up: +y
        # the camera looks along its -z at the person (towards the shoulder's side)
        to_body = model.landmarks(np.zeros(10))["shoulder"] - data.cam_xpos[c]
        assert -xmat[:, 2] @ to_body > 0.8 * np.linalg.norm(to_body)


def test_the_quaternions_are_scipys_bit_for_bit_without_importing_it():
    """The MJCF's body quaternions: SciPy's Rotation.from_matrix(...).as_quat() to the bit,
    on random rotations, the four branches' edge cases and a near-orthogonal matrix (SciPy's
    own path); a report's process writing the MJCF does not import scipy.spatial for it."""
    import subprocess
    import sys

    from scipy.spatial.transform import Rotation

    from rhubm_qp.body.mjcf import _quat

    rng = np.random.default_rng(7)
    edges = [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1])]
    skewed = Rotation.random(random_state=rng).as_matrix() * (1 + 1e-9)  # SciPy orthogonalises
    for rot in [*Rotation.random(2000, random_state=rng).as_matrix(), *edges, skewed]:
        x, y, z, w = Rotation.from_matrix(rot).as_quat()
        assert np.array_equal(_quat(rot), np.array([w, x, y, z])), rot
    with pytest.raises(ValueError, match="determinant"):
        _quat(-np.eye(3))
    script = (
        "import sys\n"
        "from rhubm_qp.body.model import UpperBodyModel\n"
        "from rhubm_qp.body.subject import Subject\n"
        "text = UpperBodyModel(Subject(height=1.7, mass=70.0)).mjcf()\n"
        "print('scipy.spatial' in sys.modules, len(text) > 1000)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.stdout.split() == ["False", "True"], done.stderr
