"""The measured-trial cache: used when nothing changed, never when anything it was made from did.

Each test first poisons the cache (every entry's angles shifted by 0.1 rad, under its own key)
and shows that an unchanged run reads the poison: the cache is consulted, so the test can fail.
Then it changes one thing (a byte of a raw file, the pipeline version, an option) and shows that
the result is that of measuring the changed input afresh, not the poison.
"""

from __future__ import annotations

import dataclasses
import gzip
import shutil

import numpy as np
import pytest

from rhubm_qp._plumbing import fingerprint as _fingerprint
from rhubm_qp.datasets import UEADL
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.datasets.trial_cache import CachedTrial, TrialCache, default_cache_dir, load_trial
from rhubm_qp.evaluate import evaluate

POISON_RAD = 0.1
TRIAL = ("ADL003", "forward_reach", 1, "R")


def _poison(folder):
    """Shift every cached trial's angles by POISON_RAD, under the same key, written as the
    cache writes (with a matching hash: whoever can write the folder can do that)."""
    store = TrialCache(folder)
    entries = sorted(folder.glob("*.npz"))
    for path in entries:
        cached = store.get(path.stem)
        assert isinstance(cached, CachedTrial)
        store.put(path.stem, dataclasses.replace(cached, q=cached.q + POISON_RAD))
    return len(entries)


def _q(folder, cache, **options):
    view = UEADL(folder, **options)
    return np.asarray(load_trial(view, *TRIAL, cache=str(cache)).q)


@pytest.fixture()
def data(tmp_path):
    folder = tmp_path / "data"
    shutil.copytree(sample_folder(), folder)
    return folder


def test_an_unchanged_trial_is_read_from_the_cache_bit_for_bit(data, tmp_path):
    cache = tmp_path / "cache"
    fresh = _q(data, cache)  # measured, and kept
    assert len(list(cache.glob("*.npz"))) == 1
    again = _q(data, cache)
    np.testing.assert_array_equal(again, fresh)
    assert _poison(cache) == 1
    np.testing.assert_array_equal(_q(data, cache), fresh + POISON_RAD)  # the cache is used


def test_a_changed_byte_of_a_raw_file_is_never_served_from_the_cache(data, tmp_path):
    cache = tmp_path / "cache"
    original = _q(data, cache)
    _poison(cache)
    for name in ("ADL003FR1.csv.gz", "ADL003_static.csv.gz", "ADL003DR1.csv.gz"):
        path = data / "ADL003" / name
        text = gzip.decompress(path.read_bytes()).decode("utf-8-sig")
        lines = text.splitlines(keepends=True)
        row = lines[7].split(",")  # a data row (line 6 on is data); column 2 is a coordinate
        col = next(i for i, cell in enumerate(row) if i > 2 and cell.strip())
        row[col] = f"{float(row[col]) + 1.0:.5f}"  # one marker coordinate moved by 1 mm
        lines[7] = ",".join(row)
        path.write_bytes(gzip.compress("".join(lines).encode("utf-8-sig"), mtime=0))
        stale = _q(data, cache)
        truth = _q(data, tmp_path / f"fresh-{name}")  # the changed data measured afresh
        np.testing.assert_array_equal(stale, truth)
        assert np.max(np.abs(stale - (original + POISON_RAD))) > 0.05  # not the poison
        _poison(cache)  # the entry just made is poisoned too, for the next change


def test_the_pipeline_version_and_the_options_are_in_the_key(data, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    _q(data, cache)
    _poison(cache)
    truth = _q(data, tmp_path / "fresh")
    monkeypatch.setattr(_fingerprint, "PIPELINE_VERSION", _fingerprint.PIPELINE_VERSION + 1)
    np.testing.assert_array_equal(_q(data, cache), truth)
    monkeypatch.undo()
    np.testing.assert_array_equal(_q(data, cache), truth + POISON_RAD)  # back: the old entry
    other = _q(data, cache, lowpass_hz=6.0)
    np.testing.assert_array_equal(other, _q(data, tmp_path / "fresh6", lowpass_hz=6.0))
    assert np.max(np.abs(other - truth)) > 1e-4  # another filter is another measurement
    keys = {
        UEADL(data, **options).measure_key(*TRIAL)
        for options in ({}, {"lowpass_hz": 6.0}, {"max_gap": 5}, {"thorax": "static"})
    }
    assert len(keys) == 4


def test_evaluate_uses_the_cache_unless_told_not_to(data, tmp_path):
    cache = tmp_path / "cache"
    kwargs = dict(methods="ln", tasks=["forward_reach"])
    first = evaluate(data, cache=cache, **kwargs).outcomes[0]
    _poison(cache)
    cached = evaluate(data, cache=cache, **kwargs).outcomes[0]
    np.testing.assert_array_equal(cached.q_measured, first.q_measured + POISON_RAD)
    off = evaluate(data, cache=False, **kwargs).outcomes[0]
    np.testing.assert_array_equal(off.q_measured, first.q_measured)
    np.testing.assert_array_equal(off.method("ln").rms_deg, first.method("ln").rms_deg)


def test_the_code_fingerprint_covers_every_module_the_measurement_imports():
    grimp = pytest.importorskip("grimp")
    graph = grimp.build_graph("rhubm_qp")
    upstream = graph.find_upstream_modules("rhubm_qp.datasets.ue_adl.view")
    covered = set(_fingerprint.source_modules("rhubm_qp.datasets.ue_adl.view"))
    assert "rhubm_qp.datasets.mocap.fit" in covered and "rhubm_qp.ik" not in covered
    assert upstream - {"rhubm_qp"} <= covered


def test_the_code_fingerprint_finds_imports_nested_in_any_block(tmp_path):
    """Imports in functions, classes, branches, loops, try/except/finally, with and match, at
    any depth: each found, as a walk over every node of the tree finds them."""
    import ast
    import textwrap

    source = textwrap.dedent(
        """
        import rhubm_qp.a
        def f():
            import rhubm_qp.b
            class C:
                def g(self):
                    for _ in ():
                        while True:
                            import rhubm_qp.c
                    else:
                        import rhubm_qp.d
        if x:
            pass
        elif y:
            import rhubm_qp.e
        else:
            import rhubm_qp.f
        try:
            import rhubm_qp.g
        except ImportError:
            import rhubm_qp.h
        else:
            import rhubm_qp.i
        finally:
            import rhubm_qp.j
        with open(p) as h:
            async def k():
                async with h:
                    import rhubm_qp.k
        match v:
            case 1:
                import rhubm_qp.l
            case _:
                from rhubm_qp import m
        lambda: __import__("rhubm_qp.not_a_statement")
        """
    )
    path = tmp_path / "mod.py"
    path.write_text(source)
    found = set(_fingerprint._imports(path, "rhubm_qp.mod"))
    walked = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            walked |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            walked.add(node.module)
    assert walked == {f"rhubm_qp.{c}" for c in "abcdefghijkl"} | {"rhubm_qp"}
    assert found == walked


def test_a_broken_entry_is_a_miss_and_the_cache_location(tmp_path, monkeypatch):
    store = TrialCache(tmp_path)
    store.path("k").write_bytes(b"not an entry")
    assert store.get("k") is None and store.get("absent") is None
    assert store.lookup("absent") == (None, None) and store.lookup("k")[1]
    monkeypatch.setenv("RHUBM_QP_CACHE", "off")
    assert default_cache_dir() is None
    monkeypatch.setenv("RHUBM_QP_CACHE", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("RHUBM_QP_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "rhubm-qp" / "measured"


def test_the_calibration_kept_in_a_process_follows_the_files(data, tmp_path):
    """The data set view of a folder (kept per process) calibrates again when a file changed."""
    kwargs = dict(methods="ln", tasks=["forward_reach"], cache=False)
    before = evaluate(data, **kwargs).outcomes[0].q_measured
    path = data / "ADL003" / "ADL003_static.csv.gz"
    text = gzip.decompress(path.read_bytes()).decode("utf-8-sig").splitlines(keepends=True)
    row = text[7].split(",")
    row[2] = f"{float(row[2]) + 2.0:.5f}"  # the first marker's x moved by 2 mm in one frame
    text[7] = ",".join(row)
    path.write_bytes(gzip.compress("".join(text).encode("utf-8-sig"), mtime=0))
    after = evaluate(data, **kwargs).outcomes[0].q_measured
    np.testing.assert_array_equal(after, _q(data, tmp_path / "fresh"))
    assert not np.array_equal(after, before)


def _rewrite(store, key, arrays, size=None):
    """Write ``arrays`` as the entry ``key`` with an index that matches it (its true SHA-256),
    as anyone who can write the folder can; ``size`` overrides the size the index states."""
    import hashlib
    import io
    import json

    from rhubm_qp.datasets.trial_cache import CACHE_FORMAT

    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    data = buffer.getvalue()
    store.path(key).write_bytes(data)
    index = {"format": CACHE_FORMAT, "key": key, "sha256": hashlib.sha256(data).hexdigest()}
    index["size"] = len(data) if size is None else size
    store.path(key).with_suffix(".json").write_text(json.dumps(index))


def test_an_entry_of_another_dtype_or_an_index_without_a_valid_size_is_refused(data, tmp_path):
    """An entry rewritten with its hash matching: the angles as integers (milliradians), or the
    flags as numbers, are not served (the array named); an index stating a size of 0, of -1 or
    over MAX_ENTRY_BYTES is refused as such, before the file is read."""
    from rhubm_qp.datasets.trial_cache import MAX_ENTRY_BYTES

    cache = tmp_path / "cache"
    fresh = _q(data, cache)
    (entry,) = cache.glob("*.npz")
    store = TrialCache(cache)
    key = entry.stem
    with np.load(entry, allow_pickle=False) as npz:
        arrays = {name: npz[name] for name in npz.files}
    _rewrite(store, key, arrays)
    np.testing.assert_array_equal(store.get(key).q, fresh)  # rewritten as it was: served
    for name, value in (
        ("q", np.round(arrays["q"] * 1000).astype(np.int64)),
        ("flags", arrays["flags"].astype(np.float64)),
    ):
        _rewrite(store, key, {**arrays, name: value})
        found, why = store.lookup(key)
        assert found is None and f"array {name} is not" in str(why)
    for size in (0, -1, MAX_ENTRY_BYTES + 1):
        _rewrite(store, key, arrays, size=size)
        found, why = store.lookup(key)
        assert found is None and "states no valid size" in str(why), size
