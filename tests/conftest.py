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


@pytest.fixture(autouse=True, scope="session")
def _measured_trial_cache(tmp_path_factory: pytest.TempPathFactory):
    """The measured-trial cache of the suite: a folder of its own, never the user's."""
    import os

    from rhubm_qp._trial_cache import CACHE_ENV

    old = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(tmp_path_factory.mktemp("measured-cache"))
    yield
    if old is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = old
