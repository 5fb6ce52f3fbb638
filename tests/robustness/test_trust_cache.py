"""The measured-trial cache holds no code and serves nothing changed (issue 25, item 1).

An attacker who can write the cache folder puts a pickle whose ``__reduce__`` writes a marker
file where an entry of a real trial's key would be (as ``<key>.pkl``, the former format, and as
``<key>.npz`` with an index whose SHA-256 matches it). Under ``evaluate``, ``crossval``, the
training data of ``fit`` and ``measure`` the marker is never written, and the trial is measured
from its markers. An entry whose angles were changed (q + 0.2 rad, its index left as it was) is
never used; the run says which entry it did not use. An unusable cache folder is an error
naming it before any work.
"""

from __future__ import annotations

import hashlib
import io
import json
import pickle
import shutil
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import UE_ADL

from rhubm_qp.datasets import UEADL
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.exceptions import DataWarning, RhubmError

TASKS = ["forward_reach"]


class Payload:
    """A pickle that runs code when it is loaded: it writes ``marker``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> Any:
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """ADL003's forward reach (the shipped sample) and ADL004's (two folds for crossval)."""
    if not (UE_ADL / "ADL004").is_dir():
        pytest.skip(f"shared data folder not found at {UE_ADL}")
    folder = tmp_path_factory.mktemp("cache-data") / "data"
    (folder / "ADL003").mkdir(parents=True)
    (folder / "ADL004").mkdir()
    shutil.copy(sample_folder() / "ADLinfo.xlsx", folder)
    for name in ("ADL003_static.csv.gz", "ADL003FR1.csv.gz"):
        shutil.copy(sample_folder() / "ADL003" / name, folder / "ADL003")
    for name in ("ADL004_static.csv.gz", "ADL004FR1.csv.gz"):
        shutil.copy(UE_ADL / "ADL004" / name, folder / "ADL004")
    return folder


def _keys(data: Path) -> list[str]:
    view = UEADL(data)
    return [str(view.measure_key(p, "forward_reach", 1, "R")) for p in ("ADL003", "ADL004")]


def _plant(cache: Path, keys: list[str], marker: Path) -> None:
    """The payload under every key, in the former and in the present file names."""
    cache.mkdir(parents=True, exist_ok=True)
    bomb = pickle.dumps(Payload(marker))
    for key in keys:
        (cache / f"{key}.pkl").write_bytes(pickle.dumps((key, Payload(marker))))
        (cache / f"{key}.npz").write_bytes(bomb)
        index = {"format": 2, "key": key, "size": len(bomb)}
        index["sha256"] = hashlib.sha256(bomb).hexdigest()
        (cache / f"{key}.json").write_text(json.dumps(index))
    # and an .npz holding an object array (a pickle inside a .npy), its hash right too
    buffer = io.BytesIO()
    np.savez(buffer, q=np.array([Payload(marker)], dtype=object))
    raw = buffer.getvalue()
    (cache / f"{keys[0]}.npz").write_bytes(raw)
    index = {"format": 2, "key": keys[0], "size": len(raw)}
    index["sha256"] = hashlib.sha256(raw).hexdigest()
    (cache / f"{keys[0]}.json").write_text(json.dumps(index))
    pickle.loads(pickle.dumps(Payload(marker)))  # the payload works: it writes the marker
    assert marker.exists()
    marker.unlink()


def _evaluate(data: Path, cache: Path) -> Any:
    from rhubm_qp.evaluate import evaluate

    return evaluate(data, methods="ln", tasks=TASKS, sides="R", cache=cache)


def _crossval(data: Path, cache: Path) -> Any:
    from rhubm_qp.evaluate.crossval import crossval

    return crossval(data, lambda fold: "ln", tasks=TASKS, sides="R", cache=cache)


def _fit(data: Path, cache: Path) -> Any:
    from rhubm_qp.evaluate.training_data import collect_training_trials

    return collect_training_trials(data, tasks=TASKS, sides="R", cache=cache)


def _measure(data: Path, cache: Path) -> Any:
    from rhubm_qp.evaluate.measure import measure

    return measure(data, cache.parent / "measured", tasks=TASKS, sides="R", cache=cache)


@pytest.mark.parametrize("run", [_evaluate, _crossval, _fit, _measure])
def test_a_pickle_in_the_cache_runs_no_code(data: Path, tmp_path: Path, run: Any) -> None:
    cache, marker = tmp_path / "cache", tmp_path / "pwned"
    _plant(cache, _keys(data), marker)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run(data, cache)
    assert not marker.exists(), "a cache entry ran code"
    if run is _fit:
        trials, errors = result
        assert len(trials) == 2 and not errors
    elif run is _measure:
        assert len(result.trials) == 2 and not result.failed
    # the planted entries were told and replaced by real ones (read back without a warning)
    told = [str(w.message) for w in caught if w.category is DataWarning]
    evaluation = getattr(result, "evaluation", result)  # crossval's, or evaluate's own
    for outcome in getattr(evaluation, "outcomes", ()):
        told += list(outcome.notes)  # evaluate makes the warnings of a trial its notes
    assert sum("not used" in t for t in told) == 2, told
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        run(data, cache) if run is not _measure else None
    assert not marker.exists()


def test_a_changed_entry_is_never_used_and_is_named(data: Path, tmp_path: Path) -> None:
    from rhubm_qp.evaluate import evaluate

    cache = tmp_path / "cache"
    kwargs: dict[str, Any] = dict(methods="ln", tasks=TASKS, sides="R")
    fresh = evaluate(data, cache=False, **kwargs)
    evaluate(data, cache=cache, **kwargs)  # fills the cache
    entries = sorted(cache.glob("*.npz"))
    assert len(entries) == 2
    for path in entries:  # q + 0.2 rad, the index (and its SHA-256) left as they were
        with np.load(path, allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        arrays["q"] = arrays["q"] + 0.2
        np.savez(path, **arrays)
    again = evaluate(data, cache=cache, **kwargs)
    assert again.rms_rows() == fresh.rms_rows()
    told = [n for o in again.outcomes for n in o.notes if "not used" in n and "SHA-256" in n]
    assert len(told) == 2 and all(any(p.name in n for n in told) for p in entries)
    # a flipped byte, and an entry copied under another key: absent too
    raw = bytearray(entries[0].read_bytes())
    raw[len(raw) // 2] ^= 0x01
    entries[0].write_bytes(bytes(raw))
    shutil.copy(entries[1], entries[0])
    shutil.copy(entries[1].with_suffix(".json"), entries[0].with_suffix(".json"))
    third = evaluate(data, cache=cache, **kwargs)
    assert third.rms_rows() == fresh.rms_rows()
    # the entry copied under the other key's name is told on its own trial, whichever it is
    # (the keys hash the code, so their order changes with any edit of the pipeline)
    wrong = "stored key is not the key asked for"
    assert sum(any(wrong in n for n in o.notes) for o in third.outcomes) == 1


def test_an_unusable_cache_folder_is_refused_before_any_work(
    data: Path, tmp_path: Path, cli: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rhubm_qp.datasets.ue_adl.view as view

    def no_loading(*args: object, **kwargs: object) -> None:
        raise AssertionError("a trial was read")

    monkeypatch.setattr(view.UEADL, "load", no_loading)
    a_file = tmp_path / "cache-file"
    a_file.write_text("not a folder")
    for bad in (a_file, a_file / "sub"):
        code, _, err = cli("evaluate", data, "--out", tmp_path / "out", "--methods", "ln",
                           "--figures", "none", "--cache", bad, "--quiet")  # fmt: skip
        assert code == 2 and f"measured-trial cache {bad}" in err
        assert not (tmp_path / "out").exists()
    from rhubm_qp.evaluate import evaluate

    with pytest.raises(RhubmError, match="cannot be created or written"):
        evaluate(data, methods="ln", cache=a_file / "sub")


def test_a_read_only_cache_folder_is_an_error_named_or_the_default_turned_off(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A read-only file system (the suite runs as root, where chmod does not stop a write:
    the OS's refusal is simulated at the probe the check makes)."""
    import errno
    import tempfile

    from rhubm_qp.datasets import trial_cache as _trial_cache

    def read_only(*args: object, **kwargs: object) -> None:
        raise OSError(errno.EROFS, "Read-only file system")

    folder = tmp_path / "ro"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "TemporaryFile", read_only)
    with pytest.raises(RhubmError, match=rf"cache {folder}: cannot be created or written in "
                       r"\(Read-only file system\)"):  # fmt: skip
        _trial_cache.resolve_cache(folder)
    monkeypatch.delenv(_trial_cache.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(folder))
    with pytest.warns(DataWarning, match="running without the cache"):
        assert _trial_cache.resolve_cache(None) is None
