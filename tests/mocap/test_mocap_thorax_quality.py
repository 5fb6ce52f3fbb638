"""The thorax shape taken from the trial, the per-cluster noise thresholds, one outlying marker
left out, and errors that name the trial and the cluster: on synthetic clusters with a known
truth, and on real UE ADL trials disturbed in known ways."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import require_data
from scipy.spatial.transform import Rotation

from rhubm_qp import UpperBodyModel
from rhubm_qp.body.subject_from_data import subject_from_static
from rhubm_qp.datasets.io import MarkerTrial, read_vicon_csv
from rhubm_qp.datasets.mocap import (
    MAX_CLUSTER_RMS,
    calibrate,
    checked_fit,
    cluster_fits,
    functional_shoulder,
    measure_motion,
    noise_threshold,
    rigid_fit,
    trial_shape,
    ue_adl_markerset,
)
from rhubm_qp.datasets.mocap.quality import MIN_EXCESS, OUTLIER_SPREADS
from rhubm_qp.exceptions import ClusterTrackingError, DataFormatError

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "ue_adl"
SHAPE = np.array(
    [[0.0, 0.0, 0.0], [0.06, 0.01, 0.0], [0.01, 0.07, 0.01], [0.02, 0.02, 0.05], [0.2, -0.1, 0.0]]
)


def _moving(shape: np.ndarray, n: int, rng: np.random.Generator, noise: float) -> tuple:
    """A cluster of rigid copies of ``shape`` turning and moving smoothly, with marker noise."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    rotvec = 0.4 * np.sin(2 * np.pi * t * np.array([0.7, 1.1, 0.5]))
    rot = Rotation.from_rotvec(rotvec).as_matrix()
    trans = 0.3 * np.sin(2 * np.pi * t * np.array([0.3, 0.6, 0.9]))
    pts = np.einsum("nij,mj->nmi", rot, shape) + trans[:, None, :]
    return pts + rng.normal(0.0, noise, pts.shape), rot


def _pairwise(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None] - points[None], axis=-1)


def test_the_trial_shape_is_the_shape_the_markers_hold_not_the_static_one(rng) -> None:
    held = SHAPE.copy()
    held[:4] += [0.03, 0.0, 0.0]  # the "acromion" part sits 3 cm away from the static shape
    measured, _ = _moving(held, 300, rng, 0.0002)
    measured[:5, 2] = np.nan  # a marker missing at the start
    shape = trial_shape(SHAPE, measured)
    # distances within the shape (independent of any frame) are those of the held shape
    np.testing.assert_allclose(_pairwise(shape), _pairwise(held), atol=3e-4)
    # and the static shape fits badly, the trial shape to the noise
    assert np.nanmedian(checked_fit(SHAPE, measured, tuple("abcde"))[0].rms) > 0.005
    assert np.nanmedian(checked_fit(shape, measured, tuple("abcde"))[0].rms) < 0.0005
    # no frame with three markers: the static shape is kept
    np.testing.assert_array_equal(trial_shape(SHAPE, np.full((10, 5, 3), np.nan)), SHAPE)


def test_noise_threshold_is_median_plus_robust_spread_with_a_floor_and_a_ceiling() -> None:
    quiet = np.full(100, 0.001)
    assert noise_threshold(quiet) == pytest.approx((0.001, 0.0, 0.001 + MIN_EXCESS))
    noisy = 0.002 + 0.001 * np.tile([-1.0, 1.0], 50)  # MAD 1 mm
    noise, spread, threshold = noise_threshold(np.append(noisy, np.nan))
    assert noise == pytest.approx(0.002) and spread == pytest.approx(1.4826e-3)
    assert threshold == pytest.approx(0.002 + OUTLIER_SPREADS * 1.4826e-3)
    assert noise_threshold(np.full(10, 0.02))[2] == MAX_CLUSTER_RMS
    assert noise_threshold(np.full(10, np.nan))[2] == MAX_CLUSTER_RMS


def test_one_bad_marker_is_left_out_two_are_flagged_too_few_is_a_named_dropout(rng) -> None:
    shape = SHAPE[:4]
    measured, rot = _moving(shape, 200, rng, 0.0003)
    measured[50:80, 1] += [0.02, -0.01, 0.0]  # one marker knocked 22 mm
    measured[120:130, 0] += [0.0, 0.02, 0.0]  # two markers off together
    measured[120:130, 2] += [0.02, 0.0, 0.0]
    measured[160:170, :2] = np.nan  # two of four missing
    fit, quality = checked_fit(shape, measured, ("m1", "m2", "m3", "m4"))
    assert np.all(quality.dropped[50:80] == 1) and np.all(quality.valid[50:80])
    # the pose from the three good markers is the true one to the noise (0.3 mm on 6 cm), the
    # pose from all four is not

    def error_deg(r: np.ndarray) -> np.ndarray:
        return np.rad2deg(
            Rotation.from_matrix(np.einsum("nji,njk->nik", rot[50:80], r)).magnitude()
        )

    assert error_deg(fit.rotation[50:80]).max() < 2.0
    assert error_deg(rigid_fit(shape, measured[50:80]).rotation).min() > 5.0
    np.testing.assert_array_equal(np.flatnonzero(quality.outlier), np.arange(120, 130))
    np.testing.assert_array_equal(np.flatnonzero(quality.dropout), np.arange(160, 170))
    assert np.count_nonzero(~quality.valid) == 20
    text = " ".join(quality.describe("hand"))
    assert "hand cluster (m1, m2, m3, m4)" in text
    assert "fewer than 3 markers visible in 10 frames (frames 160-169" in text
    assert "m1 10, m2 10" in text and "m2 in 30 frames" in text
    assert "10 frames fit worse than" in text


def _real(name: str) -> MarkerTrial:
    require_data(DATA / "ADL003")
    pid = name[:6]
    return read_vicon_csv(DATA / pid / f"{name}.csv.gz")


def _measure(static: MarkerTrial, trial: MarkerTrial, score_from: MarkerTrial | None = None):
    cal = calibrate(static, ue_adl_markerset("R"))
    src = trial if score_from is None else score_from
    cal = cal.with_score(functional_shoulder(cal, [cluster_fits(src.positions, src.names, cal)]))
    model = UpperBodyModel(subject_from_static(cal.static_lengths).subject)
    return measure_motion(trial, cal, model, lowpass_hz=10.0)


def _shifted(trial: MarkerTrial, names, shift) -> MarkerTrial:
    pos = trial.positions.copy()
    pos[:, [trial.index(n) for n in names]] += shift
    return dataclasses.replace(trial, positions=pos)


@pytest.mark.parametrize("shift", [(0.03, 0.0, 0.0), tuple(0.03 / np.sqrt(3) * np.ones(3))])
def test_the_other_shoulder_3_cm_elsewhere_in_the_static_trial_changes_nothing(shift) -> None:
    """The issue's test: the contralateral acromion cluster moved 3 cm in the static trial only.
    (Before, the static thorax shape made a 3 cm lateral shift fail the whole trial: "no frame
    of the trial tracks the thorax".)"""
    static, trial = _real("ADL003_static"), _real("ADL003DR1")
    contra = [f"LSHO{k}" for k in range(1, 5)]
    base = _measure(static, trial)
    moved = _measure(_shifted(static, contra, np.array(shift)), trial)
    assert moved.flags.mean() <= 0.01
    diff = np.rad2deg(np.abs(moved.q - base.q)[~moved.flags & ~base.flags])
    assert diff.max() < 1.0, diff.max(axis=0)


def test_a_knocked_marker_is_left_out_and_a_swap_is_flagged_by_name() -> None:
    static, trial = _real("ADL003_static"), _real("ADL003DR1")
    base = _measure(static, trial)
    knocked = _measure(static, _shifted_frames(trial, ["RHAN2"], slice(200, 240), 0.025))
    assert not knocked.flags.any()
    assert np.all(knocked.kinematics.quality["hand"].dropped[205:235] == 1)
    np.testing.assert_allclose(knocked.q[200:240, 8:], base.q[200:240, 8:], atol=np.deg2rad(2.0))
    pos = trial.positions.copy()
    a, b = trial.index("RHAN1"), trial.index("RHAN3")
    pos[300:340, [a, b]] = pos[300:340, [b, a]]  # two labels swapped for 0.4 s
    swapped = _measure(static, dataclasses.replace(trial, positions=pos))
    flagged = np.flatnonzero(swapped.flags)
    assert 30 <= flagged.size <= 50 and flagged.min() >= 290 and flagged.max() <= 350
    assert any(r.startswith("hand cluster (RHAN1") for r in swapped.flag_reasons())


def _shifted_frames(trial: MarkerTrial, names, frames: slice, metres: float) -> MarkerTrial:
    pos = trial.positions.copy()
    pos[frames, [trial.index(n) for n in names]] += metres
    return dataclasses.replace(trial, positions=pos)


def _blank(trial: MarkerTrial, names) -> MarkerTrial:
    pos = trial.positions.copy()
    pos[:, [trial.index(n) for n in names]] = np.nan
    return dataclasses.replace(trial, positions=pos)


@pytest.mark.parametrize(
    ("names", "cluster"),
    [(["STRN", "LSHO1", "LSHO2"], "thorax"), ([f"RUAR{k}" for k in range(1, 4)], "humerus")],
)
def test_a_cluster_never_tracked_is_an_error_naming_the_trial_and_the_cluster(
    names, cluster
) -> None:
    static, trial = _real("ADL003_static"), _real("ADL003FR1")
    with pytest.raises(ClusterTrackingError) as info:
        _measure(static, _blank(trial, names), score_from=trial)
    err = info.value
    assert isinstance(err, DataFormatError) and err.cluster == cluster
    assert err.path.endswith("ADL003FR1.csv.gz")  # the movement trial, not the static one
    assert f"the {cluster} cluster (" in str(err) and names[0] in str(err)
    assert "fewer than 3 markers visible" in str(err)
