"""Stick-figure animations: geometry of the figure, and a few low-resolution frames written as
MP4 (H.264, yuv420p) and GIF and read back."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rhubm_qp.evaluate import MethodOutcome, TrialKey, TrialOutcome
from rhubm_qp.evaluate.report.animation import frame_errors_deg, render_animation
from rhubm_qp.evaluate.report.stick import POLYLINE, project, stick_points
from rhubm_qp.exceptions import RhubmError


def _outcome(model, n=60):
    t = np.linspace(0.0, 1.0, n)
    base = model.ranges.middle
    swing = np.outer(np.sin(2 * np.pi * t), (model.upper - model.lower) / 6)
    q_meas = base + swing
    q_pred = q_meas + np.deg2rad(3.0)
    q_pred[:5] = np.nan  # frames a method did not track
    method = MethodOutcome(
        label="ln",
        rms_deg=np.full(10, 3.0),
        q=q_pred,
        converged=np.ones(n, bool),
        flags=np.zeros(n, bool),
        position_error=np.zeros(n),
        angle_error=np.zeros(n),
        iterations=np.ones(n, int),
        weights=np.full((n, 3, 10), np.nan),
        seconds=0.0,
    )
    return TrialOutcome(
        key=TrialKey("P01", "reach", 1),
        time=t * 2.0,  # 30 Hz
        q_measured=q_meas,
        measured_flags=np.zeros(n, bool),
        methods=(method,),
        model=model,
    )


def test_stick_points_are_the_model_landmarks(model, rng):
    q = rng.uniform(model.lower, model.upper, size=(5, 10))
    q[2] = np.nan
    points = stick_points(model, q)
    assert points.shape == (5, len(POLYLINE), 3) and np.isnan(points[2]).all()
    marks = model.landmarks(q[[0, 1, 3, 4]])
    ok = points[[0, 1, 3, 4]]
    for name in ("shoulder", "elbow", "wrist", "hand"):
        np.testing.assert_allclose(ok[:, POLYLINE.index(name)], marks[name], atol=1e-12)
    top = ok[:, POLYLINE.index("torso_top")]
    left = ok[:, POLYLINE.index("left_shoulder")]
    # the torso keeps its length and the shoulders are symmetric about its top
    height = model.landmarks(np.zeros(10))["shoulder"][1]
    np.testing.assert_allclose(np.linalg.norm(top, axis=1), height, atol=1e-12)
    np.testing.assert_allclose(left + marks["shoulder"], 2 * top, atol=1e-12)
    h, v = project(ok, "front")
    np.testing.assert_allclose(h, -ok[..., 2])
    np.testing.assert_allclose(v, ok[..., 1])


def test_frame_errors():
    rms, worst = frame_errors_deg(
        np.deg2rad([[1.0, -3.0] + [0.0] * 8, [np.nan] * 10]), np.zeros((2, 10))
    )
    assert rms[0] == pytest.approx(np.sqrt(10.0 / 10)) and worst[0] == 1
    assert np.isnan(rms[1]) and worst[1] == -1


def test_mp4_and_gif_frames(model, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    outcome = _outcome(model)
    mp4 = render_animation(outcome, tmp_path / "a.mp4", fps=10, dpi=40, max_frames=4)
    reader = imageio_ffmpeg.read_frames(str(mp4))
    meta = reader.__next__()
    frames = [np.frombuffer(f, np.uint8) for f in reader]
    assert meta["codec"].startswith("h264") and "yuv420p" in meta["pix_fmt"]
    width, height = meta["size"]
    assert width % 16 == 0 and height % 16 == 0 and width < 400
    assert len(frames) == 4
    assert meta["fps"] == pytest.approx(10.0, rel=0.05)  # 30 Hz trial, stride 3
    assert np.abs(frames[0].astype(int) - frames[2].astype(int)).max() > 50  # the arm moved
    gif = render_animation(outcome, tmp_path / "a.gif", fps=10, dpi=40, max_frames=3)
    from PIL import Image

    with Image.open(gif) as image:
        assert image.n_frames == 3


def test_bad_requests_are_clear(model, tmp_path):
    with pytest.raises(RhubmError, match=r"\.mp4 or \.gif"):
        render_animation(_outcome(model), tmp_path / "a.avi")
    with pytest.raises(RhubmError, match="views"):
        render_animation(_outcome(model), tmp_path / "a.gif", views=("front", "back"))


def test_importing_the_report_loads_no_matplotlib():
    code = (
        "import sys, rhubm_qp, rhubm_qp.evaluate.report, rhubm_qp.evaluate.report.animation, "
        "rhubm_qp.cli; "
        "print(sorted(m for m in ('matplotlib', 'imageio_ffmpeg', 'opensim') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_cli_animate_writes_a_gif(tmp_path, capsys):
    from PIL import Image

    from rhubm_qp.cli import main
    from rhubm_qp.datasets.sample import sample_folder

    out = tmp_path / "reach.gif"
    args = ["animate", str(sample_folder()), "--participant", "ADL003", "--task"]
    args += ["forward_reach", "--methods", "ln", "--out", str(out), "--fps", "2", "--dpi", "30"]
    assert main(args) == 0
    assert "animation written" in capsys.readouterr().out
    with Image.open(out) as image:
        assert image.n_frames == 7  # 3.5 s at 2 frames per second
    assert main([*args[:-6], "--out", str(tmp_path / "reach.avi")]) == 2
    assert ".mp4 or .gif" in capsys.readouterr().err
