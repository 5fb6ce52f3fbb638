"""One trial's implausible markers never move another trial's numbers (issue 25, item 3).

The shoulder centre (SCoRE) pools every movement trial of an arm. A corrupted copy of ADL003's
second forward reach, in centimetres under its ``mm`` header or with a single 500 mm spike in
one cell, is left out of that pool, with a note on the other trial; the other trial's rows of
``rms.csv`` and ``frames.csv`` are byte-identical to those of the run without the corrupted
file (on main they changed: torso flexion 8.84 -> 8.42 and 7.80 deg).
"""

from __future__ import annotations

import gzip
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import PID, UE_ADL

SIBLING = f"{PID},R,forward_reach,1,"


def _corrupt(kind: str) -> Callable[[list[str]], list[str]]:
    def edit(lines: list[str]) -> list[str]:
        out = lines[:5]
        for k, line in enumerate(lines[5:]):
            cells = line.split(",")
            if kind == "cm":  # every coordinate in cm, the header still says mm
                cells[2:] = [f"{float(c) / 10:.6f}" if c.strip() else c for c in cells[2:]]
            elif k == 200:  # one cell: RSHO1's x in frame 200, 500 mm off
                cells[2] = f"{float(cells[2]) + 500.0:.6f}"
            out.append(",".join(cells))
        return out

    return edit


def _run(tmp_path: Path, cli: Any, corrupt: str | None) -> dict[str, Any]:
    folder = tmp_path / f"data-{corrupt}"
    (folder / PID).mkdir(parents=True)
    shutil.copy(UE_ADL / "ADLinfo.xlsx", folder)
    for name in (f"{PID}_static.csv.gz", f"{PID}FR1.csv.gz"):
        shutil.copy(UE_ADL / PID / name, folder / PID)
    if corrupt is not None:
        raw = gzip.decompress((UE_ADL / PID / f"{PID}FR2.csv.gz").read_bytes())
        lines = _corrupt(corrupt)(raw.decode("utf-8-sig").splitlines())
        (folder / PID / f"{PID}FR2.csv.gz").write_bytes(gzip.compress("\n".join(lines).encode()))
    out = tmp_path / f"out-{corrupt}"
    code, _, err = cli("evaluate", folder, "--out", out, "--methods", "ln,wln_cwm", "--figures",
                       "none", "--no-cache", "--quiet")  # fmt: skip
    assert code in (0, 1), err
    table = {
        name: [line for line in (out / name).read_text().splitlines() if line.startswith(SIBLING)]
        for name in ("rms.csv", "frames.csv")
    }
    return {"tables": table, "summary": (out / "summary.md").read_text(), "err": err}


@pytest.mark.parametrize("corrupt", ["cm", "spike"])
def test_a_corrupt_trial_leaves_its_siblings_byte_identical(
    tmp_path: Path, cli: Any, corrupt: str
) -> None:
    if not (UE_ADL / PID).is_dir():
        pytest.skip(f"shared data folder not found at {UE_ADL}")
    alone = _run(tmp_path, cli, None)
    spoilt = _run(tmp_path, cli, corrupt)
    assert alone["tables"]["rms.csv"] and alone["tables"]["frames.csv"]
    assert spoilt["tables"] == alone["tables"]
    told = "ADL003FR2.csv.gz left out of SCoRE: its acromion cluster"
    assert told in spoilt["summary"] and told in spoilt["err"]
    assert ("times its size" if corrupt == "cm" else "a spike") in spoilt["summary"]
    assert "left out of SCoRE" not in alone["summary"]
