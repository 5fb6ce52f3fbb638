"""The model built from ADLinfo.xlsx against the static trials' marker distances (3 cm).

Upper arm: shoulder-cluster centre (RSHO1-4) to epicondyle midpoint; forearm: epicondyle
midpoint to styloid midpoint. Two participants' upper-arm tape values disagree with their
markers by more than 3 cm (ADL005: tape 330 mm vs 364 mm; ADL006: tape 350 mm vs 318 mm, in
opposite directions, so no constant acromion-to-joint-centre offset explains both). They are
kept as strict expected failures: the data disagree, and the test says so rather than widening
the tolerance. The motion-capture pipeline takes lengths from the static landmarks
(rhubm_qp.datasets), with the tape as a cross-check.
"""

from __future__ import annotations

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

import rhubm_qp
from rhubm_qp.datasets.io import read_vicon_csv

PARTICIPANTS = [f"ADL00{i}" for i in range(1, 9)]
TAPE_DISAGREES = {"ADL005", "ADL006"}


def centre(trial, *names):
    return np.nanmean(np.stack([trial.marker(n) for n in names]), axis=0).mean(axis=0)


def lengths(pid):
    folder = require_data(UE_ADL)
    subject = rhubm_qp.Subject.from_adlinfo(folder / "ADLinfo.xlsx", pid)
    static = read_vicon_csv(folder / pid / f"{pid}_static.csv.gz")
    shoulder = centre(static, "RSHO1", "RSHO2", "RSHO3", "RSHO4")
    elbow = centre(static, "RLEP", "RMEP")
    wrist = centre(static, "RSPR", "RSPU")
    lm = rhubm_qp.UpperBodyModel(subject).landmarks(np.zeros(10))
    model = (
        np.linalg.norm(lm["elbow"] - lm["shoulder"]),
        np.linalg.norm(lm["wrist"] - lm["elbow"]),
    )
    markers = (np.linalg.norm(elbow - shoulder), np.linalg.norm(wrist - elbow))
    return model, markers


@pytest.mark.parametrize(
    "pid",
    [
        pytest.param(p, marks=pytest.mark.xfail(strict=True, reason="tape disagrees with markers"))
        if p in TAPE_DISAGREES
        else p
        for p in PARTICIPANTS
    ],
)
def test_upper_arm_within_3cm(pid):
    (model, _), (markers, _) = lengths(pid)
    assert abs(model - markers) < 0.03


@pytest.mark.parametrize("pid", PARTICIPANTS)
def test_forearm_within_3cm(pid):
    (_, model), (_, markers) = lengths(pid)
    assert abs(model - markers) < 0.03
