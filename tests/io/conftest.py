"""Fixtures of the rhubm_qp.datasets.io tests: the shared data folder and writers of small test
files.

No ``__init__.py`` here on purpose: it would make this folder a package named ``io`` and
shadow the standard library's ``io`` module.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # the package may not be installed in the test environment
    sys.path.insert(0, str(ROOT))

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"
UE_ADL = SHARED / "ue_adl"
BOXLIFT = SHARED / "pyomeca_boxlifting"


@pytest.fixture(scope="session")
def shared() -> Path:
    """The read-only data folder ``../shared/data``; skips the test when it is absent."""
    from rhubm_testing import require_data

    require_data(UE_ADL)
    require_data(BOXLIFT)
    return SHARED


def vicon_text(
    names: Sequence[str] = ("S01:A", "S01:B", "S01:C"),
    rows: Sequence[str] | None = None,
    *,
    first: str = "Trajectories",
    rate: str = "100",
    units: str = "mm",
    n_frames: int = 5,
) -> str:
    """Text of a small Vicon Nexus Trajectories export (with BOM); markers ~100 mm apart."""
    m = len(names)
    head = [
        "\ufeff" + first,
        rate,
        ",," + ",".join(f"{n},," for n in names).rstrip(","),
        "Frame,Sub Frame," + ",".join(["X,Y,Z"] * m),
        ",," + ",".join([units] * (3 * m)),
    ]
    if rows is None:
        rows = [
            f"{f},0,"
            + ",".join(f"{100.0 * j + f:.3f},{50.0 * j:.3f},{200.0 + j:.3f}" for j in range(m))
            for f in range(1, n_frames + 1)
        ]
    return "\n".join([*head, *rows]) + "\n"


@pytest.fixture
def make_vicon(tmp_path: Path) -> Callable[..., Path]:
    """Write :func:`vicon_text` (same keywords) into ``tmp_path / name`` and return the path."""

    def write(name: str = "trial.csv", **kwargs: object) -> Path:
        path = tmp_path / name
        path.write_text(vicon_text(**kwargs), encoding="utf-8")  # type: ignore[arg-type]
        return path

    return write


@pytest.fixture
def write_file(tmp_path: Path) -> Callable[[str, str], Path]:
    """Write text into ``tmp_path / name`` and return the path."""

    def write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return write
