"""Rendering one trial's animation: ``render_animation`` (blitting on the Agg canvas, frames
piped to imageio-ffmpeg) against the usual matplotlib way (``FuncAnimation`` without blitting,
saved with ``FFMpegWriter``) drawing the same artists, in the same process.

Run: python benchmarks/bench_animation.py [--task drink] [--repeat 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from rhubm_qp.datasets.sample import SAMPLE_PARTICIPANT, sample_folder
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.report import animation
from rhubm_qp.evaluate.report.stick import project, stick_points


def baseline(outcome, path: Path, fps: float = 20.0) -> None:
    """The same figure redrawn whole each frame by matplotlib's own animation machinery."""
    import imageio_ffmpeg
    import matplotlib

    from rhubm_qp.evaluate.report.figures import _pyplot

    plt = _pyplot()
    matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    from matplotlib.animation import FFMpegWriter, FuncAnimation

    model = outcome.model
    series = [("measured", outcome.q_measured)] + [(m.label, m.q) for m in outcome.methods]
    points = [stick_points(model, q) for _, q in series]
    errors = [animation.frame_errors_deg(q, outcome.q_measured) for _, q in series[1:]]
    fig = plt.figure(figsize=(9.6, 5.44), dpi=100)
    views = ("front", "side")
    lines = [animation._view_axes(fig, v, view, series, points) for v, view in enumerate(views)]
    cursor, dots, values = animation._error_strip(fig, outcome.time, errors, ["x"] * len(errors))
    t = outcome.time - outcome.time[0]
    stride = max(1, round((1.0 / np.median(np.diff(t))) / fps))

    def update(frame: int) -> list:
        for v, view in enumerate(views):
            for k, p in enumerate(points):
                lines[v][k].set_data(*project(p[frame], view))
        cursor.set_xdata([t[frame], t[frame]])
        for k, (rms, _) in enumerate(errors):
            dots[k].set_data([t[frame]], [rms[frame]])
            values[k].set_text(f"{rms[frame]:.1f}°")
        return []

    for artist in [a for row in lines for a in row] + [cursor, *dots, *values]:
        artist.set_animated(False)
    anim = FuncAnimation(fig, update, frames=range(0, t.size, stride), blit=False)
    anim.save(str(path), writer=FFMpegWriter(fps=fps, codec="libx264"))
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="drink")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    ev = evaluate(sample_folder(), "ln,wln_cwm,qp_cwm", participants=[SAMPLE_PARTICIPANT])
    outcome = next(o for o in ev.outcomes if o.key.task == args.task)
    seconds = float(outcome.time[-1] - outcome.time[0])
    with tempfile.TemporaryDirectory() as tmp:
        animation.render_animation(outcome, Path(tmp) / "warm.mp4", max_frames=2)  # imports
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            animation.render_animation(outcome, Path(tmp) / "a.mp4")
            ours = time.perf_counter() - t0
            t0 = time.perf_counter()
            baseline(outcome, Path(tmp) / "b.mp4")
            base = time.perf_counter() - t0
            print(
                f"{outcome.key} ({seconds:.1f} s of motion, 3 methods): render_animation "
                f"{ours:.2f} s, FuncAnimation without blitting {base:.2f} s, ratio "
                f"{ours / base:.2f}"
            )


if __name__ == "__main__":
    main()
