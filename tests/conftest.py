"""Shared fixtures: a model of a test subject and a seeded random generator."""

from __future__ import annotations

import numpy as np
import pytest

import rhubm_qp


@pytest.fixture(scope="session")
def subject() -> rhubm_qp.Subject:
    return rhubm_qp.Subject(height=1.80, mass=86.0, name="test")


@pytest.fixture(scope="session")
def model(subject: rhubm_qp.Subject) -> rhubm_qp.UpperBodyModel:
    return rhubm_qp.UpperBodyModel(subject)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
