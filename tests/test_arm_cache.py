"""An arm's setup (calibration, pooled SCoRE centre, subject, notes) kept in the measured-trial
cache under the arm's key: a worker that finds it does not calibrate the arm, and the reports are
byte for byte those of a run without it; an entry that is changed or corrupt is not used.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

from rhubm_qp.cli.main import main
from rhubm_qp.datasets import UEADL, registry
from rhubm_qp.datasets.mocap import ue_adl_markerset
from rhubm_qp.datasets.trial_cache import ARMS_FOLDER, TrialCache, load_trial
from rhubm_qp.datasets.ue_adl import view as ue_adl_view
from rhubm_qp.exceptions import DataWarning

PARTICIPANT = "ADL001"
REPORTS = ("rms.csv", "frames.csv", "measures.csv", "fit.csv")


def _evaluate(data: Path, out: Path, *cache: str) -> dict[str, bytes]:
    registry._open.cache_clear()  # a new view: no calibration kept in this process
    args = ["evaluate", str(data), "--out", str(out), "--methods", "ln", "--quiet"]
    args += ["--participants", PARTICIPANT, "--tasks", "forward_reach", "--no-figures"]
    assert main([*args, *cache]) == 0
    return {name: (out / name).read_bytes() for name in REPORTS}


def _drop_trials(cache: Path) -> None:
    """Delete the measured trials, keep the arms' setups (so trials are measured afresh)."""
    for path in [*cache.glob("*.npz"), *cache.glob("*.json")]:
        path.unlink()


def test_the_arms_setups_from_the_cache_give_the_same_reports_byte_for_byte(tmp_path, monkeypatch):
    data = require_data(UE_ADL)
    plain = _evaluate(data, tmp_path / "plain", "--no-cache")
    cache = tmp_path / "cache"
    fresh = _evaluate(data, tmp_path / "fresh", "--cache", str(cache))
    assert len(list((cache / ARMS_FOLDER).glob("*.npz"))) == 2  # both arms kept
    _drop_trials(cache)

    def no_calibration(*args, **kwargs):
        raise AssertionError("an arm was calibrated although its setup is in the cache")

    monkeypatch.setattr(ue_adl_view, "build_setup", no_calibration)
    from_cache = _evaluate(data, tmp_path / "from_cache", "--cache", str(cache))
    for name in REPORTS:
        assert fresh[name] == plain[name], name
        assert from_cache[name] == plain[name], name


def _setup_entry(data: Path, cache: Path) -> tuple[TrialCache, str]:
    view = UEADL(data)
    load_trial(view, PARTICIPANT, "forward_reach", 1, "R", str(cache))
    (entry,) = (cache / ARMS_FOLDER).glob("*.npz")
    return TrialCache(cache), entry.stem


def _q(data: Path, cache: Path) -> np.ndarray:
    _drop_trials(cache)
    view = UEADL(data)
    return np.asarray(load_trial(view, PARTICIPANT, "forward_reach", 1, "R", str(cache)).q)


def test_a_changed_or_corrupt_arm_entry_is_not_used_and_is_named(tmp_path):
    data = require_data(UE_ADL)
    cache = tmp_path / "cache"
    store, key = _setup_entry(data, cache)
    fresh = _q(data, cache)
    markerset = ue_adl_markerset("R")
    setup, why = store.lookup_setup(key, PARTICIPANT, "R", markerset)
    assert why is None and setup is not None
    # another participant's arm, or the other arm, under this key: not used
    assert store.lookup_setup(key, "ADL002", "R", markerset)[0] is None
    assert store.lookup_setup(key, PARTICIPANT, "L", ue_adl_markerset("L"))[0] is None

    # a changed GH centre written as the cache writes (a matching hash) is used: the test can fail
    cal = setup.calibration
    moved = dataclasses.replace(cal, gh_humerus=cal.gh_humerus + 0.02)
    store.put_setup(key, dataclasses.replace(setup, calibration=moved))
    assert not np.array_equal(_q(data, cache), fresh)

    # a number that is not finite, with a matching hash: refused, measured afresh, named
    broken = dataclasses.replace(cal, up=np.array([np.nan, 0.0, 1.0]))
    store.put_setup(key, dataclasses.replace(setup, calibration=broken))
    with pytest.warns(DataWarning, match="arm's setup not used .*not finite"):
        np.testing.assert_array_equal(_q(data, cache), fresh)

    # a flipped byte (the hash no longer matches): refused
    path = store.setup_path(key)
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.warns(DataWarning, match="SHA-256"):
        np.testing.assert_array_equal(_q(data, cache), fresh)
    # ... and replaced by a good entry again
    assert store.lookup_setup(key, PARTICIPANT, "R", markerset)[1] is None


def test_an_arm_entry_of_a_wrong_shape_or_with_a_pickle_is_refused(tmp_path):
    data = require_data(UE_ADL)
    cache = tmp_path / "cache"
    store, key = _setup_entry(data, cache)
    markerset = ue_adl_markerset("R")
    setup, _ = store.lookup_setup(key, PARTICIPANT, "R", markerset)
    cal = setup.calibration
    for bad in (
        dataclasses.replace(cal, elbow=np.zeros(4)),
        dataclasses.replace(cal, rotations={**cal.rotations, "thorax": np.eye(4)}),
    ):
        store.put_setup(key, dataclasses.replace(setup, calibration=bad))
        found, why = store.lookup_setup(key, PARTICIPANT, "R", markerset)
        assert found is None and "shape" in why, why
    # an object array (a pickle) under a valid index: refused, never unpickled
    store.put_setup(key, setup)
    path = store.setup_path(key)
    shutil.copy(path, tmp_path / "good.npz")
    with np.load(tmp_path / "good.npz") as npz:
        arrays = {name: npz[name] for name in npz.files}
    arrays["up"] = np.array([object()], dtype=object)
    np.savez(tmp_path / "bad.npz", **arrays)
    import hashlib
    import json

    blob = (tmp_path / "bad.npz").read_bytes()
    path.write_bytes(blob)
    index = path.with_suffix(".json")
    meta = json.loads(index.read_text())
    meta.update(size=len(blob), sha256=hashlib.sha256(blob).hexdigest())
    index.write_text(json.dumps(meta))
    found, why = store.lookup_setup(key, PARTICIPANT, "R", markerset)
    assert found is None and "not an arm's setup" in why, why
