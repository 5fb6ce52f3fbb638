"""Writing rendered frames to a video file: MP4 (H.264, yuv420p, ``+faststart``, playable in a
browser) through the ffmpeg binary that the ``imageio-ffmpeg`` wheel ships, or GIF through
Pillow. No system ffmpeg is needed; neither package is imported until a video is written."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from rhubm_qp.exceptions import RhubmError


@contextmanager
def frame_writer(path: Path, width: int, height: int, fps: float) -> Iterator[Any]:
    """A function taking the Agg canvas's RGBA buffer (height, width, 4), for MP4 or GIF."""
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images: list[Any] = []
        yield lambda rgba: images.append(
            Image.fromarray(np.asarray(rgba)[:, :, :3].copy()).quantize(
                64, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
            )
        )
        if images:
            images[0].save(
                path,
                save_all=True,
                append_images=images[1:],
                loop=0,
                duration=max(20, round(1000 / fps)),
            )
        return
    try:
        import imageio_ffmpeg
    except ImportError:
        raise RhubmError(
            f"animation {path}: MP4 needs the imageio-ffmpeg package (pip install "
            "imageio-ffmpeg), or ask for a .gif"
        ) from None
    gen = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        pix_fmt_in="rgba",
        fps=fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        quality=7,
        macro_block_size=16,
        output_params=["-preset", "veryfast", "-movflags", "+faststart"],
    )
    gen.send(None)
    try:
        yield lambda rgba: gen.send(bytes(rgba))
    finally:
        gen.close()
