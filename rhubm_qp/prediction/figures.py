"""The figures of a prediction: the joint angles, the hand error and a stick-figure video.

Built from the report's pieces (:mod:`rhubm_qp.evaluate.report.stick` for the stick figure and its
views, :mod:`rhubm_qp.evaluate.report.video` for the MP4/GIF writer,
:mod:`rhubm_qp.evaluate.report.figures`
for the short joint names; matplotlib on its Agg backend), which are imported only when a figure is
drawn. There is no measured arm here, so the video shows the predicted arm and the target palm
path (grey) with the current target (a red dot); a left arm is drawn as the right-arm model it
was predicted with (mirrored), as in ``evaluate``'s videos.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _pyplot() -> Any:
    """pyplot on the Agg backend (as :mod:`rhubm_qp.evaluate.report.figures` draws)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def angles_figure(prediction: Any, path: Path) -> Path:
    """``angles.png``: the ten joint angles [deg] over time."""
    from rhubm_qp.evaluate.report.figures import SHORT_NAMES

    plt = _pyplot()
    fig, axes = plt.subplots(5, 2, figsize=(10, 9), sharex=True)
    q = np.rad2deg(prediction.q)
    for j, ax in enumerate(axes.T.ravel()):
        name = prediction.model.joint_names[j]
        ax.plot(prediction.time, q[:, j], color="#1b9e77", lw=1.2)
        ax.set_title(SHORT_NAMES.get(name, name), fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    fig.suptitle(f"predicted joint angles [deg] ({prediction.method})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def hand_error_figure(prediction: Any, path: Path) -> Path:
    """``hand_error.png``: the palm-centre distance [mm] and orientation error [deg] per frame."""
    plt = _pyplot()
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    a.plot(prediction.time, prediction.position_error * 1000.0, color="#d95f02")
    a.set_ylabel("position [mm]", fontsize=8)
    ang = np.rad2deg(prediction.angle_error)
    if np.isfinite(ang).any():
        b.plot(prediction.time, ang, color="#7570b3")
    else:
        b.text(0.5, 0.5, "position-only path", ha="center", va="center", transform=b.transAxes)
    b.set_ylabel("orientation [deg]", fontsize=8)
    b.set_xlabel("time [s]", fontsize=8)
    fig.suptitle("achieved hand vs target", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def render_prediction(
    prediction: Any, path: Path, *, fps: float = 20.0, dpi: float = 100.0
) -> Path:
    """``animation.mp4`` (or ``.gif``): front and side views of the predicted arm."""
    from rhubm_qp.evaluate.report.animation import HEIGHT, VIEW_TITLES, WIDTH, check_video_options
    from rhubm_qp.evaluate.report.stick import project, stick_points
    from rhubm_qp.evaluate.report.video import frame_writer

    check_video_options(fps, dpi)
    model = prediction.model
    time = np.asarray(prediction.time, float)
    points = stick_points(model, prediction.q)
    target = prediction.targets[:, :3, 3]
    rate = 1.0 / float(np.median(np.diff(time))) if time.size > 1 else fps
    stride = max(1, round(rate / fps))
    frames = np.arange(0, time.size, stride)
    plt = _pyplot()
    width = max(1, round(WIDTH * dpi / 1600)) * 16
    height = max(1, round(HEIGHT * dpi / 1600)) * 16
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    fig.patch.set_facecolor("white")
    views = ("front", "side")
    arms, dots = [], []
    for c, view in enumerate(views):
        ax = fig.add_axes((0.04 + 0.49 * c, 0.12, 0.45, 0.78))
        h, v = project(points, view)
        th, tv = project(target, view)
        hs = np.concatenate([h[np.isfinite(h)], th])
        vs = np.concatenate([v[np.isfinite(v)], tv])
        span = max(np.ptp(hs), np.ptp(vs)) * 0.55 + 0.05
        ax.set_xlim(hs.mean() - span, hs.mean() + span)
        ax.set_ylim(vs.mean() - span, vs.mean() + span)
        ax.set_aspect("equal")
        ax.set_title(VIEW_TITLES[view], fontsize=9)
        ax.tick_params(labelsize=7)
        ax.plot(th, tv, color="0.75", lw=1)
        (arm,) = ax.plot([], [], "-o", color="#1b9e77", lw=2.5, ms=3, animated=True)
        (dot,) = ax.plot([], [], "o", color="#d62728", ms=5, animated=True)
        arms.append(arm)
        dots.append(dot)
    clock = fig.text(0.04, 0.04, "", fontsize=9, animated=True)
    fig.text(0.6, 0.04, f"{prediction.method}: predicted arm; grey: target palm path", fontsize=8)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    try:
        with frame_writer(Path(path), width, height, rate / stride) as write:
            for k in frames:
                for c, view in enumerate(views):
                    arms[c].set_data(*project(points[k], view))
                    th, tv = project(target[k], view)
                    dots[c].set_data([th], [tv])
                clock.set_text(f"t = {time[k] - time[0]:5.2f} s")
                fig.canvas.restore_region(background)
                for artist in (*arms, *dots, clock):
                    fig.draw_artist(artist)
                write(fig.canvas.buffer_rgba())
    finally:
        plt.close(fig)
    return Path(path)


__all__ = ["angles_figure", "hand_error_figure", "render_prediction"]
