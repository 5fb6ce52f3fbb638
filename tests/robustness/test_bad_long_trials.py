"""Bounded memory for long trials: the text parser and the model fit work in chunks of rows
and frames (O(chunk)); their results do not depend on the chunk; a 100k-frame trial loads
within 1 GB RSS (slow: it builds and loads the trial in a child process)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import PID

import rhubm_qp.datasets.io._text as text
import rhubm_qp.datasets.mocap.fit as fit
from rhubm_qp.datasets import UEADL
from rhubm_qp.exceptions import DataFormatError

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def test_parsing_in_chunks_gives_the_same_numbers_and_line_numbers(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    rows = [f"{k},{k * 0.5:g},,{-k}" for k in range(50)]
    whole = text.parse_block(rows, 6, 4, ",", "x.csv", "4 cells")
    monkeypatch.setattr(text, "PARSE_CHUNK_ROWS", 7)
    np.testing.assert_array_equal(text.parse_block(rows, 6, 4, ",", "x.csv", "4 cells"), whole)
    rows[40] = "40,oops,,1"
    with pytest.raises(DataFormatError, match=r"x.csv, line 46: cell 2 is 'oops'"):
        text.parse_block(rows, 6, 4, ",", "x.csv", "4 cells")


def test_the_model_fit_in_chunks_gives_the_same_angles(
    ue_adl: Callable[..., Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = ue_adl(["FR1"])
    whole = UEADL(folder).load(PID, "forward_reach", 1)
    monkeypatch.setattr(fit, "FIT_CHUNK_FRAMES", 50)  # 348 frames: 7 chunks
    chunked = UEADL(folder).load(PID, "forward_reach", 1)
    # the same per-frame arithmetic; batch sizes change only the last bits of BLAS products
    np.testing.assert_allclose(chunked.q, whole.q, rtol=0, atol=1e-8)
    np.testing.assert_array_equal(chunked.flags, whole.flags)


@pytest.mark.slow
def test_a_100k_frame_trial_loads_within_1_gb(ue_adl: Callable[..., Path]) -> None:
    sys.path.insert(0, str(BENCH))
    try:
        from bench_long_trial_memory import measure
    finally:
        sys.path.remove(str(BENCH))
    peaks = measure(100_000, "read,load")
    assert max(peaks.values()) < 1024.0, peaks  # [MB]; before the chunking: 2.8 GB
