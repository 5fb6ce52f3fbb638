"""Writers of marker trials as TRC and C3D (the lab layout's formats; ``rhubm-qp convert``).

**TRC** is written in the trial's coordinates in metres (``Units m``), every number as the
shortest text that reads back to the same float64 (``repr``), the Time column likewise: read
back with :func:`~rhubm_qp.datasets.io.read_trc` it gives the very same arrays (positions,
time, frames), so a converted data set measures bit for bit the same angles. A gap is an empty
cell.

**C3D** (through ``ezc3d``) stores points as float32 in ``mm`` (``POINT:UNITS``), gaps as
zeros with a negative residual (the format's own code), the first frame in the header: read
back, a coordinate differs from the original by its float32 rounding (below 0.5 ulp of a
float32 in mm: about 3e-5 mm at 1 m from the origin).

Names are written in full, subject prefix included (``ADL003:RSHO1``, as read).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rhubm_qp.exceptions import DataFormatError

from ._text import PathLike
from .trial import MarkerTrial


def write_trc(path: PathLike, trial: MarkerTrial) -> Path:
    """Write ``trial`` as a tab-separated TRC file in metres (module docstring).

    Raises:
        DataFormatError: A marker name holds a tab or a line break (no TRC can carry it).
        OSError: The file cannot be written.
    """
    path = Path(path)
    names = trial.full_names
    bad = [n for n in names if any(c in n for c in "\t\r\n")]
    if bad:
        raise DataFormatError(path, f"marker name(s) {bad} hold a tab or a line break")
    n, m = trial.n_frames, trial.n_markers
    header = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{trial.rate!r}\t{trial.rate!r}\t{n}\t{m}\tm\t{trial.rate!r}\t"
        f"{int(trial.frames[0]) if n else 1}\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{name}\t\t" for name in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, m + 1)),
        "",
    ]
    rows = []
    for i in range(n):
        cells = [str(int(trial.frames[i])), repr(float(trial.time[i]))]
        for j in range(m):
            xyz = trial.positions[i, j]
            cells += ["", "", ""] if trial.gaps[i, j] else [repr(float(v)) for v in xyz]
        rows.append("\t".join(cells))
    path.write_text("\n".join(header + rows) + "\n", encoding="utf-8")
    return path


def write_c3d(path: PathLike, trial: MarkerTrial) -> Path:
    """Write ``trial`` as a C3D file in mm (module docstring).

    Raises:
        DataFormatError: The frames are not consecutive (a C3D holds a first frame and a
            count), or ezc3d cannot write the file.
    """
    import ezc3d

    path = Path(path)
    frames = np.asarray(trial.frames)
    if trial.n_frames and np.any(np.diff(frames) != 1):
        raise DataFormatError(path, "the frames are not consecutive; a C3D cannot hold them")
    c3d = ezc3d.c3d()
    point = c3d["parameters"]["POINT"]
    point["RATE"]["value"] = [float(trial.rate)]
    point["LABELS"]["value"] = list(trial.full_names)
    point["UNITS"]["value"] = ["mm"]
    points = np.ones((4, trial.n_markers, trial.n_frames))
    xyz = np.transpose(np.asarray(trial.positions) * 1000.0, (2, 1, 0))  # (3, M, N) [mm]
    gaps = np.asarray(trial.gaps).T  # (M, N)
    xyz[:, gaps] = 0.0
    points[:3] = xyz
    c3d["data"]["points"] = points
    residuals = np.zeros((1, trial.n_markers, trial.n_frames))
    residuals[0, gaps] = -1.0
    c3d["data"]["meta_points"]["residuals"] = residuals
    if trial.n_frames:
        c3d["header"]["points"]["first_frame"] = int(frames[0]) - 1  # 0-based in the header
    try:
        c3d.write(str(path))
    except Exception as exc:  # ezc3d raises bare RuntimeError from C++
        raise DataFormatError(path, f"ezc3d cannot write the file: {exc}") from None
    return path
