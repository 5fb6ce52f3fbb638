"""Shared fixtures (a model of a test subject and a seeded random generator), and the rule that
no data test skips silently.

Tests that read ``../shared/data`` call :func:`rhubm_testing.require_data`: a plain developer
run without the data skips them and says so in one line at the end; ``RHUBM_REQUIRE_DATA=1``
(set by ``.ci/run``) makes each of them fail instead. As a safety net, any other skip whose
reason names the shared folder fails too under that variable.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from rhubm_testing import DATA_SKIP, REQUIRE_DATA, SHARED_DATA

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

    from rhubm_qp.datasets.trial_cache import CACHE_ENV

    old = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(tmp_path_factory.mktemp("measured-cache"))
    yield
    if old is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = old


def _data_skip(report: pytest.TestReport) -> bool:
    text = str(report.longrepr)
    return DATA_SKIP in text or str(SHARED_DATA.parent) in text


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):  # type: ignore[no-untyped-def]
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get(REQUIRE_DATA) == "1" and _data_skip(report):
        report.outcome = "failed"
        report.longrepr = f"{REQUIRE_DATA}=1: a data test skipped: {report.longrepr}"


def pytest_terminal_summary(terminalreporter, exitstatus, config):  # type: ignore[no-untyped-def]
    skipped = [r for r in terminalreporter.stats.get("skipped", []) if _data_skip(r)]
    if skipped:
        terminalreporter.write_line(
            f"rhubm-qp: {len(skipped)} tests skipped: {DATA_SKIP} at {SHARED_DATA} "
            f"(CI runs with {REQUIRE_DATA}=1, which fails them)",
            yellow=True,
        )
