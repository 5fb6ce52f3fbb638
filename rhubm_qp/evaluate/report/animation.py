"""A short video of one trial: the measured arm and each method's arm as stick figures.

Two views side by side (front and side by default, :mod:`rhubm_qp.evaluate.report.stick`; lengths in
metres), the measured arm grey and thick, each method in its colour on top (the same colour in
every report, :mod:`rhubm_qp.evaluate.report.styles`), the time and each method's per-frame joint
error
(RMS over the 10 joints [deg], and its worst joint). A **left arm**, tracked mirrored as a right
arm, is drawn un-mirrored (the base frame's z, to the person's right, negated), so the video
shows a left arm where it is, and the title says "left arm". Written as MP4 (H.264,
yuv420p, ``+faststart``: plays in a browser) through the ffmpeg that ships with the
``imageio-ffmpeg`` wheel, or as GIF through Pillow; no system ffmpeg is needed.

Rendering is cheap: the layout is fixed, the static parts are drawn once and each frame only
redraws its lines and texts onto a copy of that background (blitting on the Agg canvas), and a
frame stride brings the trial's rate down to ``fps`` (a 10 s trial at 100 Hz is 200 frames at
20 fps). matplotlib is imported here only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.report.stick import project, stick_points
from rhubm_qp.evaluate.report.video import frame_writer
from rhubm_qp.exceptions import RhubmError

if TYPE_CHECKING:
    from rhubm_qp.evaluate import TrialOutcome

Array = NDArray[np.float64]

#: Output pixels at dpi 100 (multiples of 16, as H.264 in yuv420p wants).
WIDTH, HEIGHT = 960, 544
VIEW_TITLES = {
    "front": "front (their right on the left)",
    "side": "side (from the right)",
    "top": "top (forward up)",
}
#: The axis labels of each view (base frame, lengths in metres).
VIEW_AXES = {
    "front": ("to their left [m]", "up [m]"),
    "side": ("forward [m]", "up [m]"),
    "top": ("to their right [m]", "forward [m]"),
}


def frame_errors_deg(q_method: Array, q_measured: Array) -> tuple[Array, Array]:
    """Per frame: RMS over the joints [deg] of method minus measured, and the worst joint's
    index (NaN / -1 where either is missing)."""
    diff = np.rad2deg(np.asarray(q_method, float) - np.asarray(q_measured, float))
    ok = np.all(np.isfinite(diff), axis=1)
    rms = np.full(diff.shape[0], np.nan)
    worst = np.full(diff.shape[0], -1)
    rms[ok] = np.sqrt(np.mean(diff[ok] ** 2, axis=1))
    worst[ok] = np.argmax(np.abs(diff[ok]), axis=1)
    return rms, worst


#: Largest ``dpi`` of a video (600: 5760 x 3264 pixels; the canvas grows with its square).
MAX_DPI = 600.0


def check_video_options(fps: float, dpi: float) -> None:
    """Refuse a frame rate that is not a positive number and a ``dpi`` outside (0, 600].

    Raises:
        RhubmError: Naming the option and its bounds.
    """
    if not (isinstance(fps, int | float) and np.isfinite(fps) and fps > 0):
        raise RhubmError(f"fps: expected a positive number, got {fps!r}")
    if not (isinstance(dpi, int | float) and np.isfinite(dpi) and 0 < dpi <= MAX_DPI):
        raise RhubmError(f"dpi: expected a number in (0, {MAX_DPI:g}], got {dpi!r}")


def render_animation(
    outcome: TrialOutcome,
    path: str | Path,
    *,
    model: Any = None,
    fps: float = 20.0,
    dpi: float = 100.0,
    views: Sequence[str] = ("front", "side"),
    max_frames: int | None = None,
) -> Path:
    """Write the animation of one evaluated trial.

    Args:
        outcome: The trial (``time``, ``q_measured``, ``methods``, ``model``).
        path: ``.mp4`` or ``.gif``.
        model: The model to draw with (default ``outcome.model``).
        fps: Frames per second of the video; the trial is subsampled by
            ``round(trial rate / fps)`` and plays in real time.
        dpi: Resolution: ``WIDTH x HEIGHT`` pixels at 100 (lower is smaller and faster).
        views: Two of ``front``, ``side``, ``top``.
        max_frames: Stop after this many video frames (previews, tests).

    Returns:
        The path written.

    Raises:
        RhubmError: An unknown suffix or view, a trial without frames or model, or MP4 asked
            for without the ``imageio-ffmpeg`` package.
    """
    from rhubm_qp.evaluate.report.figures import SHORT_NAMES, _pyplot

    out = Path(path)
    kind = out.suffix.lower()
    if kind not in (".mp4", ".gif"):
        raise RhubmError(f"animation {out}: expected a .mp4 or .gif file name, got {kind!r}")
    bad = [v for v in views if v not in VIEW_TITLES]
    if bad or len(views) != 2:
        raise RhubmError(f"views: expected two of {sorted(VIEW_TITLES)}, got {list(views)}")
    model = outcome.model if model is None else model
    time = np.asarray(outcome.time, float)
    if model is None or time.size == 0 or not outcome.ok:
        raise RhubmError(f"{outcome.key}: nothing to animate (failed trial or no model)")
    check_video_options(fps, dpi)
    rate = 1.0 / float(np.median(np.diff(time))) if time.size > 1 else fps
    stride = max(1, round(rate / fps))
    frames = np.arange(0, time.size, stride)
    if max_frames is not None:
        frames = frames[: max(1, int(max_frames))]
    video_fps = rate / stride

    from rhubm_qp.evaluate.report.figures import series_label

    series = [("measured", outcome.q_measured)] + [
        (series_label(outcome, m), m.q) for m in outcome.methods
    ]
    left = outcome.key.side == "L"
    points = [_as_drawn(stick_points(model, q), left) for _, q in series]
    errors = [frame_errors_deg(q, outcome.q_measured) for _, q in series[1:]]
    flagged = np.asarray(outcome.measured_flags, bool)

    plt = _pyplot()
    width = max(1, round(WIDTH * dpi / 1600)) * 16
    height = max(1, round(HEIGHT * dpi / 1600)) * 16
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    fig.patch.set_facecolor("white")
    arm = "left arm" if left else "right arm"
    title = f"{outcome.key.participant} {outcome.key.task} #{outcome.key.number} ({arm})"
    fig.text(0.72, 0.3, title, fontsize=10, weight="bold", va="top")
    lines = [_view_axes(fig, v, view, series, points) for v, view in enumerate(views)]
    cursor, dots, values = _error_strip(fig, time, errors, [label for label, _ in series[1:]])
    fig.text(
        0.72,
        0.33,
        "measured arm: thick grey",
        fontsize=8,
        va="top",
        color="0.35",
    )
    clock = fig.text(0.72, 0.255, "", fontsize=9, va="top", animated=True)
    animated = [a for row in lines for a in row] + [cursor, *dots, *values, clock]
    short = [SHORT_NAMES.get(n, n) for n in model.joint_names]
    t_rel = time - time[0]

    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    try:
        with frame_writer(out, width, height, video_fps) as write:
            for frame in frames:
                for v, view in enumerate(views):
                    for k, p in enumerate(points):
                        lines[v][k].set_data(*project(p[frame], view))
                note = " (measured frame flagged)" if flagged.size and flagged[frame] else ""
                clock.set_text(f"t = {t_rel[frame]:5.2f} s{note}")
                cursor.set_xdata([t_rel[frame], t_rel[frame]])
                for k, (rms, worst) in enumerate(errors):
                    dots[k].set_data([t_rel[frame]], [rms[frame]])
                    values[k].set_text(
                        f"{series[k + 1][0]}: "
                        + (
                            "not tracked"
                            if not np.isfinite(rms[frame])
                            else f"{rms[frame]:.1f}° ({short[worst[frame]]})"
                        )
                    )
                fig.canvas.restore_region(background)
                for artist in animated:
                    fig.draw_artist(artist)
                write(fig.canvas.buffer_rgba())
    finally:
        plt.close(fig)
    return out


def _method_of(label: str) -> str:
    """The method label of a series label (without its `` (training data)`` mark)."""
    from rhubm_qp.evaluate.report.measures_summary import TRAINING_DATA

    return label.removesuffix(f" ({TRAINING_DATA})")


def _as_drawn(points: Array, left: bool) -> Array:
    """Stick points (N, 9, 3) of a right-arm chain as drawn: a left arm (tracked mirrored)
    mirrored back through the sagittal plane (z negated), so it is drawn as a left arm."""
    if not left:
        return points
    out = np.array(points, dtype=float)
    out[..., 2] *= -1.0
    return out


def _view_axes(
    fig: Any, column: int, view: str, series: Sequence[tuple[str, Any]], points: Sequence[Array]
) -> list[Any]:
    """One view's axes (fixed limits over the whole trial, lengths in metres); its animated
    lines, per series."""
    from rhubm_qp.evaluate.report.styles import MEASURED_COLOUR, method_colour, series_style

    ax = fig.add_axes((0.04 + 0.49 * column, 0.35, 0.45, 0.58))
    h_all = np.concatenate([project(p, view)[0].ravel() for p in points])
    v_all = np.concatenate([project(p, view)[1].ravel() for p in points])
    _equal_limits(ax, h_all[np.isfinite(h_all)], v_all[np.isfinite(v_all)])
    ax.set_title(VIEW_TITLES[view], fontsize=9)
    ax.set_xlabel(VIEW_AXES[view][0], fontsize=7)
    ax.set_ylabel(VIEW_AXES[view][1], fontsize=7)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    row = []
    for k, (label, _) in enumerate(series):
        measured = k == 0
        (line,) = ax.plot(
            [],
            [],
            marker="o",
            linestyle="-" if measured else series_style(k - 1)[0],
            color=MEASURED_COLOUR if measured else method_colour(_method_of(label)),
            lw=5.0 if measured else 2.0,
            ms=4 if measured else 2,
            alpha=0.45 if measured else 0.95,
            label=label,
            animated=True,
            zorder=2 + k,
        )
        row.append(line)
    if column == 0:
        ax.legend(handles=row, loc="upper left", fontsize=7, framealpha=0.8)
    return row


def _error_strip(
    fig: Any, time: Array, errors: Sequence[tuple[Array, Array]], labels: Sequence[str]
) -> tuple[Any, list[Any], list[Any]]:
    """The per-frame joint error of each method over the trial (drawn once), a moving cursor,
    a dot per method on its curve and a text per method with the value (animated)."""
    from rhubm_qp.evaluate.report.styles import method_colour

    ax = fig.add_axes((0.07, 0.07, 0.62, 0.2))
    t = time - time[0]
    dots, values = [], []
    top = 1.0
    for k, (rms, _) in enumerate(errors):
        color = method_colour(_method_of(labels[k]))
        ax.plot(t, rms, color=color, lw=1.2)
        if np.isfinite(rms).any():
            top = max(top, float(np.nanmax(rms)))
        (dot,) = ax.plot([], [], "o", color=color, ms=5, animated=True)
        dots.append(dot)
        step = min(0.04, 0.16 / max(len(errors), 1))
        values.append(fig.text(0.72, 0.18 - step * k, "", fontsize=8, color=color, animated=True))
    ax.set_xlim(0.0, max(float(t[-1]), 1e-3))
    ax.set_ylim(0.0, 1.1 * top)
    ax.set_xlabel("time [s]", fontsize=8)
    ax.set_ylabel("joint error [deg]", fontsize=8)
    ax.set_title(
        "RMS over the 10 joints of method minus measured (worst joint in brackets)", fontsize=8
    )
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    cursor = ax.axvline(0.0, color="0.3", lw=1.0, animated=True)
    return cursor, dots, values


def _equal_limits(ax: Any, h: Array, v: Array, margin: float = 0.08) -> None:
    """Equal scale on both axes, the box fixed, all points inside."""
    if h.size == 0:
        h, v = np.array([-1.0, 1.0]), np.array([-1.0, 1.0])
    ch, cv = (h.min() + h.max()) / 2, (v.min() + v.max()) / 2
    bbox = ax.get_position()
    fig_w, fig_h = ax.figure.get_size_inches()
    aspect = (bbox.height * fig_h) / (bbox.width * fig_w)  # box height / width
    half_w = max((h.max() - h.min()) / 2, (v.max() - v.min()) / 2 / aspect) * (1 + margin) + 0.02
    ax.set_xlim(ch - half_w, ch + half_w)
    ax.set_ylim(cv - half_w * aspect, cv + half_w * aspect)
    ax.set_aspect("equal", adjustable="box")


def write_animations(
    evaluation: Any,
    folder: Path,
    *,
    which: str = "first",
    suffix: str | None = None,
    **options: Any,
) -> list[Path]:
    """One animation per task (``which="first"``: its first trial) or per trial (``"all"``),
    named ``<participant>_<task>_<n>.mp4`` (``.gif`` without imageio-ffmpeg)."""
    from rhubm_qp.evaluate.report.names import outcome_stem

    if suffix is None:
        try:
            import imageio_ffmpeg  # noqa: F401

            suffix = ".mp4"
        except ImportError:
            suffix = ".gif"
    folder.mkdir(parents=True, exist_ok=True)
    seen: set[str] = set()
    paths = []
    for o in evaluation.outcomes:
        if not o.ok or o.model is None or (which == "first" and o.key.task in seen):
            continue
        seen.add(o.key.task)
        paths.append(render_animation(o, folder / f"{outcome_stem(o)}{suffix}", **options))
    return paths
