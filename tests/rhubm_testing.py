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


def rtb_robot(model: rhubm_qp.UpperBodyModel):  # -> roboticstoolbox.DHRobot (optional dep)
    """roboticstoolbox-python's modified-DH robot of ``model`` (skips without roboticstoolbox)."""
    rtb = pytest.importorskip("roboticstoolbox")
    from spatialmath import SE3

    links = [
        rtb.RevoluteMDH(
            alpha=float(model.alpha[i]),
            a=float(model.a[i]),
            d=float(model.d[i]),
            offset=float(model.offset[i]),
            flip=bool(model.sign[i] < 0),
        )
        for i in range(10)
    ]
    return rtb.DHRobot(
        links,
        base=SE3(model.transform_base_to_dh0, check=False),
        tool=SE3(model.transform_10_to_hand, check=False),
    )


def require_data(path: Path) -> Path:
    """Skip the test when ../shared/data is not laid out beside the project."""
    if not path.exists():
        pytest.skip(f"shared data not found at {path}")
    return path


#: The dissertation's full text (for its printed tables), beside the data.
DISSERTATION = SHARED_DATA.parent / "seed" / "000_2110afb25c740a92.txt"
