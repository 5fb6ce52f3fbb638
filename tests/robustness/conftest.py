"""Fixtures of the bad-input suite: tiny synthetic data sets in tmp_path, real files only where
the fault must sit in a real recording, and a CLI runner that returns (exit code, stdout, stderr).

No ``__init__.py`` here (like tests/io): the test modules are found by their file names.
"""

from __future__ import annotations

import gzip
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

import rhubm_qp
from rhubm_qp.body.joints import JOINT_NAMES

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
UE_ADL = SHARED / "ue_adl"
PID = "ADL003"

SUBJECTS = "participant,height,mass\nP01,1.75,70\n"


def smooth_q(n: int = 40) -> np.ndarray:
    """(n, 10) joint angles [rad] inside the default limits, a smooth reach and back."""
    model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(height=1.75, mass=70.0))
    t = np.linspace(0.0, 1.0, n)[:, None]
    return model.ranges.middle + 0.2 * np.sin(2 * np.pi * t) * (model.upper - model.lower) / 4


def mot_text(
    q_deg: np.ndarray,
    time: np.ndarray | None = None,
    header: str = "inDegrees=yes\n",
    names: Sequence[str] = JOINT_NAMES,
) -> str:
    """A .mot file's text: ``header`` lines, then the rows as given (in the file's unit)."""
    time = np.arange(q_deg.shape[0]) / 100.0 if time is None else time
    rows = "\n".join(
        "\t".join(f"{v:.10g}" for v in (t, *row)) for t, row in zip(time, q_deg, strict=True)
    )
    return f"test\nversion=1\n{header}endheader\ntime\t" + "\t".join(names) + "\n" + rows + "\n"


@pytest.fixture()
def mot_folder(tmp_path: Path) -> Callable[..., Path]:
    """``make(**{"P01_reach_1.mot": text, ...})``: a .mot data set with ``subjects.csv``."""

    def make(subjects: str = SUBJECTS, **files: str) -> Path:
        folder = tmp_path / "data"
        folder.mkdir(exist_ok=True)
        (folder / "subjects.csv").write_text(subjects)
        for name, text in files.items():
            (folder / name).write_text(text)
        return folder

    return make


@pytest.fixture()
def good_mot() -> str:
    return mot_text(np.degrees(smooth_q()))


@pytest.fixture()
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., tuple[int, str, str]]:
    """Run ``rhubm-qp ARGS`` in this process: (exit code, stdout, stderr)."""
    from rhubm_qp.cli import main

    def run(*args: str) -> tuple[int, str, str]:
        capsys.readouterr()
        code = main([str(a) for a in args])
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run


@pytest.fixture()
def ue_adl(tmp_path: Path) -> Callable[..., Path]:
    """``make(["FR1", ...], adlinfo=True)``: a UE ADL folder holding ADL003's static trial and
    the named right-arm trials copied from the shared data (skips without ../shared)."""
    if not (UE_ADL / PID).is_dir():
        pytest.skip(f"shared data folder not found at {UE_ADL}")

    def make(trials: Sequence[str], adlinfo: bool = True) -> Path:
        folder = tmp_path / "ue_adl"
        (folder / PID).mkdir(parents=True, exist_ok=True)
        if adlinfo:
            shutil.copy(UE_ADL / "ADLinfo.xlsx", folder / "ADLinfo.xlsx")
        shutil.copy(UE_ADL / PID / f"{PID}_static.csv.gz", folder / PID)
        for name in trials:
            shutil.copy(UE_ADL / PID / f"{PID}{name}.csv.gz", folder / PID)
        return folder

    return make


def edit_vicon(path: Path, edit: Callable[[list[str]], list[str]]) -> None:
    """Rewrite a gzipped Vicon CSV through ``edit(lines) -> lines``."""
    lines = gzip.decompress(path.read_bytes()).decode("utf-8-sig").splitlines()
    path.write_bytes(gzip.compress(("\n".join(edit(lines)) + "\n").encode()))
