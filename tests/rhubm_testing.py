"""Shared test helpers (importable from every test folder: pytest's pythonpath has tests/)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rhubm_qp

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
UE_ADL = SHARED_DATA / "ue_adl"
BOXLIFT = SHARED_DATA / "pyomeca_boxlifting"


def random_q(model: rhubm_qp.UpperBodyModel, rng: np.random.Generator, n: int) -> np.ndarray:
    """Random postures strictly inside the limits (5 % margin)."""
    span = model.upper - model.lower
    return rng.uniform(model.lower + 0.05 * span, model.upper - 0.05 * span, size=(n, 10))


def require_data(path: Path) -> Path:
    """Skip the test when ../shared/data is not laid out beside the project."""
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    return path
