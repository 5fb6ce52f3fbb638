"""Measured trials kept on disk, keyed by what made them, in files that hold no code.

Reading a UE ADL trial (markers -> calibration -> fitted joint angles) costs more than tracking
it with three methods. A user who compares methods re-runs ``evaluate`` on the same data many
times, and ``rhubm-qp crossval --learn schedules`` reads every trial twice. So each measured
trial is kept as a :class:`CachedTrial` (what tracking, scoring and the report read of it: the
model, the measured angles and flags, the times, the fit residuals and the flag reasons; about
200 kB per trial), under its **key**.

**The key** (:meth:`~rhubm_qp.datasets.UEADL.measure_key`) hashes everything the measurement
read or ran: the bytes of the trial's file, of the participant's static trial and of every
movement trial of that arm (the SCoRE shoulder centre pools them), of ``ADLinfo.xlsx``; the
data set's options (filter, gap cap, fit weights, thorax shape); the source of every module of
the measurement, :data:`~rhubm_qp._plumbing.fingerprint.PIPELINE_VERSION` and the numpy/scipy
versions (:mod:`rhubm_qp._plumbing.fingerprint`). Any change gives another key, so a stale entry
is never found; old entries are simply never read again (delete the folder to reclaim the space).

**An entry holds data, never code.** An entry is two files: ``<key>.npz``, the arrays (times,
angles, flags, fit residuals, the model's joint ranges) and one array of UTF-8 JSON text (the
trial's names, the subject's numbers, the fit's scalars, the metadata), read with
``numpy.load(allow_pickle=False)``; and ``<key>.json``, ``{"format", "key", "size",
"sha256"}``: the key it was written for and the SHA-256 of the ``.npz`` file's bytes. An entry
is used only when (in this order) both are regular files of bounded size, the stored key is the
key asked for, the ``.npz`` bytes hash to the stored SHA-256, and every array has the dtype and
shape of its trial (N frames; (N, 10) angles). Otherwise it counts as **absent**: the trial is
measured afresh (and kept again), and a :class:`~rhubm_qp.exceptions.DataWarning` (a note of
that trial in ``evaluate``'s summary) names the entry and why it was not used. Nothing read from
the cache is ever unpickled or imported; the model is rebuilt from the subject's numbers and
the stored joint ranges. Entries of the former pickle format (``<key>.pkl``) are never read.

**What the hash does and does not do.** It catches a truncated, bit-flipped or edited entry
(and an entry copied under another key). It is no signature: whoever can write the cache folder
can write an entry *with* a matching hash, and so change the angles of a trial (never run code).
A shared cache (``--cache /shared/cache`` on a cluster) must therefore be writable only by the
people whose measurements every user of it accepts (a group folder, not a world-writable one;
README, "Re-running fast").

**The arm's setup.** A data set view calibrates an arm (the static trial, the SCoRE centre
pooled over every movement trial of the arm, the subject; about 1.5 s for a UE ADL arm) before
it measures its first trial there. So that two workers of one run (or two runs) never calibrate
the same arm, :func:`load_trial` hands the cache folder to a view that keeps its arms' setups
(``setup_store``: the UE ADL view, not the lab layout's, which caches nothing), and the view keeps
each :class:`~rhubm_qp.datasets.trials.ParticipantSetup` in the sub-folder ``arms`` under the
arm's key (:func:`~rhubm_qp.datasets.ue_adl.keys.setup_key`: the arm's key, which hashes every
file the setup reads, the options and the code, this codec included): ``arms/<key>.npz``, the
calibration's arrays (the (3,) centres and axes, the cluster references, landmarks and frames,
the SCoRE centres and singular values) and one array of UTF-8 JSON (the names in their order,
the SCoRE numbers, the subject's numbers, its sources and tapes, the notes), and
``arms/<key>.json``, the index of a trial's entry with the format :data:`SETUP_FORMAT`. It is
read with the same checks (bounded regular files, the key, the SHA-256), then: the entry is of
the participant and arm asked for, holds exactly the arrays of a setup, each float64 of its
shape and finite, and finite subject and tape numbers; otherwise it counts as absent, with a
:class:`~rhubm_qp.exceptions.DataWarning`, and the arm is calibrated afresh and kept again. The
marker set is not stored: the view's own is used. A trial measured with a setup from the cache
is the same, bit for bit, as with the setup computed (the arrays stored as they are, the numbers
at ``repr`` precision; ``tests/test_arm_cache.py`` compares the reports byte for byte).

**The folder is checked before any work** (:func:`check_cache_dir`, called by
:func:`resolve_cache`): a folder named on purpose (``--cache DIR``, ``cache=DIR``,
``$RHUBM_QP_CACHE``) that is a file, or cannot be created or written in, is a
:class:`~rhubm_qp.exceptions.RhubmError` naming it (the CLI's exit 2), before a trial is read;
the default folder (``~/.cache/rhubm-qp/measured``) when unusable turns the cache off for that
run with a :class:`~rhubm_qp.exceptions.DataWarning` saying so (the cache only saves time).

**Where.** ``$RHUBM_QP_CACHE`` if set (a folder; ``off``, ``0``, ``no`` or ``false`` turns the
cache off), else ``$XDG_CACHE_HOME/rhubm-qp/measured``, else ``~/.cache/rhubm-qp/measured``
(:func:`default_cache_dir`). ``rhubm-qp evaluate --no-cache`` / ``evaluate(cache=False)``
turn it off for one run, ``--cache DIR`` / ``cache=DIR`` put it elsewhere.

**Safety of writing.** Each file is written whole (a temporary name, then a rename), the
``.npz`` first; its bytes do not depend on when it was written (fixed zip member dates), so two
processes racing on one key write the same bytes and leave a consistent entry. A cached trial's
numbers are those of the trial itself, bit for bit (the arrays are stored as they are; the JSON
numbers are written with ``repr`` precision).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import warnings
import zipfile
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp._plumbing.fingerprint import read_regular
from rhubm_qp.exceptions import CacheEntryError, DataWarning, RhubmError

Array = NDArray[np.float64]

#: The environment variable naming the cache folder (or ``off``).
CACHE_ENV = "RHUBM_QP_CACHE"
_OFF = frozenset({"", "0", "off", "no", "false", "none"})

#: The entry format (bumped when the layout of an entry changes; another format is absent).
CACHE_FORMAT = 2
#: The format of an arm's setup entry (a string: never taken for a trial's entry, nor back).
SETUP_FORMAT = "arm-setup-1"
#: The sub-folder of the arms' setups.
ARMS_FOLDER = "arms"
#: The largest entry read [bytes] (an entry of a 100 000-frame trial is about 15 MB).
MAX_ENTRY_BYTES = 512 * 1024 * 1024
_MAX_INDEX_BYTES = 64 * 1024
#: The per-frame arrays of a :class:`~rhubm_qp.datasets.mocap.ModelFit` (float), then its bool ones.
_FIT_FLOAT = (
    "elbow_error",
    "wrist_error",
    "shoulder_error",
    "hand_angle_error",
    "humerus_angle_error",
    "forearm_axis_error",
    "cost",
)
_FIT_BOOL = ("flags", "converged")


@dataclass(frozen=True, eq=False)
class CachedTrial:
    """What tracking, scoring and the report read of a trial (a data set trial's attributes).

    Attributes:
        participant, task, number, side: Which trial.
        subject, model: The participant's subject and model.
        time: (N,) [s]; q: (N, 10) measured joint angles [rad]; flags: (N,) unreliable frames.
        fit: The marker-fit residuals per frame (``elbow_error`` ... as the trial's).
        metadata: The trial's metadata (``flag_reasons``, notes, sources; a plain dict).
        path: The raw file the trial was measured from.
    """

    participant: str
    task: str
    number: int
    side: str
    subject: Any
    model: Any
    time: Array
    q: Array
    flags: NDArray[np.bool_]
    fit: Any
    metadata: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    @cached_property
    def hand(self) -> Array:
        """(N, 4, 4) hand pose from the forward kinematics of :attr:`q` (base frame)."""
        return np.asarray(self.model.hand_pose(self.q))

    @classmethod
    def of(cls, trial: Any) -> CachedTrial:
        """The cached form of a loaded trial."""
        return cls(
            str(trial.participant),
            str(trial.task),
            int(trial.number),
            str(getattr(trial, "side", "R")),
            trial.subject,
            trial.model,
            np.asarray(trial.time),
            np.asarray(trial.q),
            np.asarray(trial.flags, bool),
            trial.fit,
            dict(getattr(trial, "metadata", None) or {}),
            getattr(trial, "path", None),
        )


class TrialCache:
    """A folder of :class:`CachedTrial` entries, two files per key (module docstring)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)

    def path(self, key: str) -> Path:
        """The data file (``.npz``) of ``key``; its index is the same name with ``.json``."""
        return self.folder / f"{key}.npz"

    def put(self, key: str, trial: Any) -> CachedTrial:
        """Keep ``trial`` under ``key``; returns what was kept. A folder that cannot be written
        is no error here (:func:`check_cache_dir` told before the work): nothing is kept then,
        nor is a trial whose metadata JSON cannot hold."""
        cached = trial if isinstance(trial, CachedTrial) else CachedTrial.of(trial)
        try:
            data = _encode(key, cached)
        except (TypeError, ValueError):  # metadata of a kind JSON cannot hold: not kept
            return cached
        self._write(self.path(key), key, data, CACHE_FORMAT)
        return cached

    def put_setup(self, key: str, setup: Any) -> None:
        """Keep an arm's :class:`~rhubm_qp.datasets.trials.ParticipantSetup` under ``key``
        (the arm's key: "The arm's setup" in the module docstring); nothing is kept when the
        folder cannot be written or a note JSON cannot hold."""
        try:
            data = _encode_setup(key, setup)
        except (TypeError, ValueError):
            return
        self._write(self.setup_path(key), key, data, SETUP_FORMAT)

    def setup_path(self, key: str) -> Path:
        """The data file (``.npz``) of an arm's setup: in the sub-folder ``arms``."""
        return self.folder / ARMS_FOLDER / f"{key}.npz"

    def _write(self, path: Path, key: str, data: bytes, fmt: int | str) -> None:
        index = json.dumps(
            {
                "format": fmt,
                "key": key,
                "size": len(data),
                "sha256": hashlib.sha256(data).hexdigest(),
            },
            sort_keys=True,
        ).encode()
        written = []
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            for target, payload in ((path, data), (path.with_suffix(".json"), index)):
                tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")
                written.append(tmp)
                tmp.write_bytes(payload)
                tmp.replace(target)  # whole files only, even if two processes race
        except OSError:
            for tmp in written:
                tmp.unlink(missing_ok=True)

    def get(self, key: str) -> CachedTrial | None:
        """The trial kept under ``key``, or None (absent, or not usable: :meth:`lookup`)."""
        return self.lookup(key)[0]

    def lookup(self, key: str) -> tuple[CachedTrial | None, str | None]:
        """``(trial, None)`` for a usable entry; ``(None, None)`` when there is none; ``(None,
        why)`` when an entry is there but is not used (module docstring: wrong key, hash,
        format, shape, a file that is no regular file or too large)."""
        path = self.path(key)
        index_path = path.with_suffix(".json")
        if not path.exists() and not index_path.exists():
            return None, None
        try:
            return _decode(key, _checked_bytes(key, path, index_path, CACHE_FORMAT)), None
        except CacheEntryError as exc:
            return None, str(exc)

    def lookup_setup(
        self, key: str, participant: str, side: str, markerset: Any
    ) -> tuple[Any, str | None]:
        """``(setup, None)`` for a usable arm entry of ``participant``'s ``side`` (its
        calibration on ``markerset``, the view's); ``(None, None)`` when there is none; ``(None,
        why)`` when one is there but is not used (the checks of a trial's entry, then the
        arm's: which arm, shapes, dtypes, finite numbers)."""
        path = self.setup_path(key)
        index_path = path.with_suffix(".json")
        if not path.exists() and not index_path.exists():
            return None, None
        try:
            data = _checked_bytes(key, path, index_path, SETUP_FORMAT)
            return _decode_setup(key, data, participant, side, markerset), None
        except CacheEntryError as exc:
            return None, str(exc)


def _checked_bytes(key: str, path: Path, index_path: Path, fmt: int | str) -> bytes:
    """The ``.npz`` bytes of the entry after every check of its index (module docstring)."""
    try:
        index = json.loads(read_regular(index_path, _MAX_INDEX_BYTES))
    except (OSError, RhubmError, ValueError) as exc:
        raise CacheEntryError(f"its index {index_path.name} cannot be read ({exc})") from None
    if not isinstance(index, dict) or index.get("format") != fmt:
        raise CacheEntryError(f"{index_path.name} is not an entry of format {fmt}")
    if index.get("key") != key:
        raise CacheEntryError("its stored key is not the key asked for")
    size = index.get("size")
    if not isinstance(size, int) or not 0 < size <= MAX_ENTRY_BYTES:
        raise CacheEntryError(f"{index_path.name} states no valid size")
    try:
        data = read_regular(path, size)
    except (OSError, RhubmError) as exc:
        raise CacheEntryError(f"{path.name} cannot be read ({exc})") from None
    if len(data) != size or hashlib.sha256(data).hexdigest() != index.get("sha256"):
        raise CacheEntryError(f"{path.name} does not match its SHA-256 (changed or corrupt)")
    return data


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (tuple, frozenset, set)):
        return sorted(value) if not isinstance(value, tuple) else list(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} cannot be kept in the cache")


def _tuples(value: Any) -> Any:
    """JSON lists back as the tuples the metadata holds; dicts item by item."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def _encode(key: str, cached: CachedTrial) -> bytes:
    """The ``.npz`` bytes of an entry (module docstring); the same bytes for the same trial."""
    from rhubm_qp.body.subject import LENGTH_FIELDS

    subject, fit, ranges = cached.subject, cached.fit, cached.model.ranges
    meta = {
        "key": key,
        "participant": cached.participant,
        "task": cached.task,
        "number": cached.number,
        "side": cached.side,
        "path": None if cached.path is None else str(cached.path),
        "subject": {
            "height": subject.height,
            "mass": subject.mass,
            "name": subject.name,
            "measured": sorted(subject.measured),
            **{n: getattr(subject, n) for n in LENGTH_FIELDS},
        },
        "ranges_source": ranges.source,
        "fit": {
            "iterations": int(fit.iterations),
            "torso_mode": str(fit.torso_mode),
            "weights": {k: float(v) for k, v in vars(fit.weights).items()},
        },
        "metadata": dict(cached.metadata),
    }
    text = json.dumps(meta, default=_json_default, sort_keys=True, allow_nan=True)
    arrays: dict[str, NDArray[Any]] = {
        "meta_json": np.frombuffer(text.encode(), dtype=np.uint8),
        "time": np.asarray(cached.time, np.float64),
        "q": np.asarray(cached.q, np.float64),
        "flags": np.asarray(cached.flags, np.bool_),
        "fit_q": np.asarray(fit.q, np.float64),
        "ranges_lower": np.asarray(ranges.lower, np.float64),
        "ranges_upper": np.asarray(ranges.upper, np.float64),
    }
    arrays |= {f"fit_{n}": np.asarray(getattr(fit, n), np.float64) for n in _FIT_FLOAT}
    arrays |= {f"fit_{n}": np.asarray(getattr(fit, n), np.bool_) for n in _FIT_BOOL}
    return _write_npz(arrays)


def _decode(key: str, data: bytes) -> CachedTrial:
    """The trial of an entry's checked bytes (never unpickled; shapes and dtypes checked)."""
    from rhubm_qp.body.joint_ranges import JointRanges, default_ranges
    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.body.subject import Subject
    from rhubm_qp.datasets.mocap import FitWeights, ModelFit

    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        meta = json.loads(bytes(arrays.pop("meta_json")).decode())
        n = arrays["time"].shape[0]
        expected = {"time": (n,), "q": (n, 10), "flags": (n,), "fit_q": (n, 10)}
        expected |= {"ranges_lower": (10,), "ranges_upper": (10,)}
        expected |= {f"fit_{m}": (n,) for m in (*_FIT_FLOAT, *_FIT_BOOL)}
        for name, shape in expected.items():
            kind = "b" if name.endswith("flags") or name == "fit_converged" else "f"
            if arrays[name].shape != shape or arrays[name].dtype.kind != kind:
                raise CacheEntryError(f"array {name} is not of shape {shape}")
        if meta["key"] != key:
            raise CacheEntryError("its stored key is not the key asked for")
        subject = Subject(**{**meta["subject"], "measured": frozenset(meta["subject"]["measured"])})
        lower, upper = arrays["ranges_lower"], arrays["ranges_upper"]
        default = default_ranges()
        same = np.array_equal(lower, default.lower) and np.array_equal(upper, default.upper)
        limits = None if same else JointRanges(lower, upper, meta["ranges_source"])
        fit = ModelFit(
            q=arrays["fit_q"],
            **{m: arrays[f"fit_{m}"] for m in (*_FIT_FLOAT, *_FIT_BOOL)},
            iterations=int(meta["fit"]["iterations"]),
            torso_mode=str(meta["fit"]["torso_mode"]),
            weights=FitWeights(**meta["fit"]["weights"]),
        )
        return CachedTrial(
            str(meta["participant"]),
            str(meta["task"]),
            int(meta["number"]),
            str(meta["side"]),
            subject,
            UpperBodyModel(subject, limits),
            arrays["time"],
            arrays["q"],
            arrays["flags"],
            fit,
            _tuples(dict(meta["metadata"])),
            None if meta["path"] is None else Path(meta["path"]),
        )
    except CacheEntryError:
        raise
    except Exception as exc:  # a foreign file that passed the hash: a miss, never an error
        raise CacheEntryError(
            f"its content is not a measured trial ({type(exc).__name__})"
        ) from None


#: The (3,) vectors of a :class:`~rhubm_qp.datasets.mocap.calibration.Calibration`.
_CAL_VECTORS = ("up", "elbow", "wrist", "gh_prior", "gh_acromion", "gh_humerus")
#: Its mappings of arrays, with the shape of each array (None: any number of rows).
_CAL_MAPPINGS: dict[str, tuple[int | None, ...]] = {
    "references": (None, 3),
    "landmarks": (3,),
    "rotations": (3, 3),
}


def _pairs(mapping: Any) -> list[list[Any]]:
    """A mapping as ``[[key, value], ...]`` in its own order (JSON objects would be sorted)."""
    return [[str(k), v] for k, v in mapping.items()]


def _write_npz(arrays: dict[str, NDArray[Any]]) -> bytes:
    """The ``.npz`` bytes of ``arrays`` (fixed member dates: the same bytes for the same data)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_STORED) as archive:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]))
    return buffer.getvalue()


def _encode_setup(key: str, setup: Any) -> bytes:
    """The ``.npz`` bytes of an arm's setup entry (module docstring, "The arm's setup"): the
    calibration's arrays as they are, the rest as JSON (floats at ``repr`` precision)."""
    from rhubm_qp.body.subject import LENGTH_FIELDS

    cal, info = setup.calibration, setup.subject_info
    subject = info.subject
    arrays: dict[str, NDArray[Any]] = {
        name: np.asarray(getattr(cal, name), np.float64) for name in _CAL_VECTORS
    }
    names: dict[str, list[str]] = {}
    for mapping in _CAL_MAPPINGS:
        items = list(getattr(cal, mapping).items())
        names[mapping] = [str(k) for k, _ in items]
        for i, (_, value) in enumerate(items):
            arrays[f"{mapping}.{i}"] = np.asarray(value, np.float64)
    score = None
    if cal.score is not None:
        score = {"rms": float(cal.score.rms), "n_frames": int(cal.score.n_frames)}
        arrays["score_centre_a"] = np.asarray(cal.score.centre_a, np.float64)
        arrays["score_centre_b"] = np.asarray(cal.score.centre_b, np.float64)
        arrays["score_singular_values"] = np.asarray(cal.score.singular_values, np.float64)
    meta = {
        "key": key,
        "participant": subject.name,
        "side": cal.markerset.side,
        "markerset": cal.markerset.name,
        "names": names,
        "up_source": cal.up_source,
        "source": cal.source,
        "score": score,
        "subject": {
            "height": float(subject.height),
            "mass": float(subject.mass),
            "name": subject.name,
            "measured": sorted(subject.measured),
            **{n: float(getattr(subject, n)) for n in LENGTH_FIELDS},
        },
        "sources": _pairs(info.sources),
        "tape": _pairs({k: float(v) for k, v in info.tape.items()}),
        "tape_minus_static": _pairs({k: float(v) for k, v in info.tape_minus_static.items()}),
        "warnings": [str(w) for w in info.warnings],
        "notes": [str(n) for n in setup.notes],
    }
    text = json.dumps(meta, allow_nan=False)
    arrays["meta_json"] = np.frombuffer(text.encode(), dtype=np.uint8)
    return _write_npz(arrays)


def _decode_setup(key: str, data: bytes, participant: str, side: str, markerset: Any) -> Any:
    """The arm's setup of an entry's checked bytes, its calibration on ``markerset`` (never
    unpickled; which arm, shapes, dtypes and finiteness checked)."""
    from types import MappingProxyType

    from rhubm_qp.body.model import UpperBodyModel
    from rhubm_qp.body.subject import Subject
    from rhubm_qp.body.subject_from_data import SubjectFromData
    from rhubm_qp.datasets.mocap.calibration import Calibration
    from rhubm_qp.datasets.mocap.joint_centres import ScoreResult
    from rhubm_qp.datasets.trials import ParticipantSetup

    def array(name: str, shape: tuple[int | None, ...]) -> Array:
        if name not in arrays:
            raise CacheEntryError(f"array {name} is missing")
        value = arrays[name]
        ok = value.dtype == np.float64 and value.ndim == len(shape)
        ok = ok and all(s is None or s == n for s, n in zip(shape, value.shape, strict=False))
        if not ok or value.size == 0:
            raise CacheEntryError(f"array {name} is not of shape {shape} (float64)")
        if not np.all(np.isfinite(value)):
            raise CacheEntryError(f"array {name} holds a number that is not finite")
        return value

    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        meta = json.loads(bytes(arrays.pop("meta_json")).decode())
        if meta.get("key") != key:
            raise CacheEntryError("its stored key is not the key asked for")
        if (meta["participant"], meta["side"], meta["markerset"]) != (
            participant,
            side,
            markerset.name,
        ):
            raise CacheEntryError(f"it is not the setup of {participant}'s arm {side}")
        mappings = {}
        for mapping, shape in _CAL_MAPPINGS.items():
            names = [str(n) for n in meta["names"][mapping]]
            mappings[mapping] = MappingProxyType(
                {n: array(f"{mapping}.{i}", shape) for i, n in enumerate(names)}
            )
        if set(arrays) - {"meta_json"} != set(_setup_array_names(mappings, meta["score"])):
            raise CacheEntryError("its arrays are not those of an arm's setup")
        score = None
        if meta["score"] is not None:
            rms, n_frames = meta["score"]["rms"], meta["score"]["n_frames"]
            if not (isinstance(rms, float) and np.isfinite(rms) and isinstance(n_frames, int)):
                raise CacheEntryError("its SCoRE numbers are not valid")
            score = ScoreResult(
                centre_a=array("score_centre_a", (3,)),
                centre_b=array("score_centre_b", (3,)),
                rms=rms,
                n_frames=n_frames,
                singular_values=array("score_singular_values", (6,)),
            )
        cal = Calibration(
            markerset=markerset,
            references=mappings["references"],
            landmarks=mappings["landmarks"],
            up=array("up", (3,)),
            up_source=str(meta["up_source"]),
            elbow=array("elbow", (3,)),
            wrist=array("wrist", (3,)),
            gh_prior=array("gh_prior", (3,)),
            gh_acromion=array("gh_acromion", (3,)),
            gh_humerus=array("gh_humerus", (3,)),
            score=score,
            rotations=mappings["rotations"],
            source=str(meta["source"]),
        )
        numbers = dict(meta["subject"])
        for name, value in numbers.items():
            if name not in ("name", "measured") and not (
                isinstance(value, float) and np.isfinite(value)
            ):
                raise CacheEntryError(f"its subject's {name} is not a finite number")
        subject = Subject(**{**numbers, "measured": frozenset(numbers["measured"])})

        def floats(pairs: Any) -> MappingProxyType[str, float]:
            out = {str(k): v for k, v in pairs}
            if not all(isinstance(v, float) and np.isfinite(v) for v in out.values()):
                raise CacheEntryError("a tape length is not a finite number")
            return MappingProxyType(out)

        info = SubjectFromData(
            subject=subject,
            sources=MappingProxyType({str(k): str(v) for k, v in meta["sources"]}),
            tape=floats(meta["tape"]),
            tape_minus_static=floats(meta["tape_minus_static"]),
            warnings=tuple(str(w) for w in meta["warnings"]),
        )
        notes = tuple(str(n) for n in meta["notes"])
        return ParticipantSetup(cal, info, UpperBodyModel(subject), notes)
    except CacheEntryError:
        raise
    except Exception as exc:  # a foreign file that passed the hash: a miss, never an error
        raise CacheEntryError(
            f"its content is not an arm's setup ({type(exc).__name__}: {exc})"
        ) from None


def _setup_array_names(mappings: dict[str, Any], score: Any) -> list[str]:
    """The arrays an arm's setup entry holds (besides ``meta_json``)."""
    names = [*_CAL_VECTORS]
    names += [f"{m}.{i}" for m, values in mappings.items() for i in range(len(values))]
    if score is not None:
        names += ["score_centre_a", "score_centre_b", "score_singular_values"]
    return names


def check_cache_dir(folder: str | Path, *, explicit: bool = True) -> Path | None:
    """``folder`` when the cache can be kept there, checked before any work (module docstring).

    Returns:
        The folder; or None (the cache off for this run, with a :class:`DataWarning`) when the
        default folder (``explicit=False``) cannot be used.

    Raises:
        RhubmError: A folder named on purpose is a file, or cannot be created or written in.
    """
    import tempfile

    path = Path(folder).expanduser()
    problem = None
    if path.exists() and not path.is_dir():
        problem = "is not a folder"
    else:
        try:
            path.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=path):
                pass
        except OSError as exc:
            problem = f"cannot be created or written in ({exc.strerror or exc})"
    if problem is None:
        return path
    if explicit:
        raise RhubmError(
            f"measured-trial cache {path}: {problem}; name a folder you can write (--cache "
            f"DIR, ${CACHE_ENV}) or turn the cache off (--no-cache, {CACHE_ENV}=off)"
        )
    warnings.warn(
        f"measured-trial cache {path}: {problem}; running without the cache",
        DataWarning,
        stacklevel=3,
    )
    return None


def default_cache_dir() -> Path | None:
    """The cache folder of this user (module docstring), or None when ``$RHUBM_QP_CACHE``
    turns the cache off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in _OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rhubm-qp" / "measured"


def resolve_cache(cache: bool | str | Path | None) -> str | None:
    """The cache folder a run uses: ``True``/None the default (:func:`default_cache_dir`),
    ``False`` none, a path that folder; checked before any work (:func:`check_cache_dir`).

    Raises:
        RhubmError: A folder named on purpose (a path, or ``$RHUBM_QP_CACHE``) cannot be used.
    """
    if cache is False:
        return None
    if cache is None or cache is True:
        found = default_cache_dir()
        if found is None:
            return None
        checked = check_cache_dir(found, explicit=os.environ.get(CACHE_ENV) is not None)
        return None if checked is None else str(checked)
    return str(check_cache_dir(cache))


def load_trial(
    dataset: Any, participant: str, task: str, number: int, side: str, cache: str | None
) -> Any:
    """A data set's trial, from ``cache`` when it holds a usable entry of this trial's key,
    else measured (and kept there). An entry there but not usable (module docstring) is
    measured afresh with a :class:`DataWarning` naming it. A data set without ``measure_key``
    (a folder of ``.mot`` files, cheap to read) is always read.

    The angles returned are canonical (:func:`canonical_trial`); the cache keeps them as
    measured."""
    return canonical_trial(_load_trial(dataset, participant, task, number, side, cache))


def canonical_trial(trial: Any) -> Any:
    """``trial`` with canonical measured angles (:func:`rhubm_qp.body.canonical.
    canonical_angles`: shoulder elevation >= 0, each angle continuous along the trial), and a
    note in its metadata saying what changed; the trial itself when nothing does."""
    from rhubm_qp.body.canonical import ELEVATION, canonical_angles

    q = np.asarray(trial.q, dtype=float)
    canonical = canonical_angles(q)
    if np.array_equal(canonical, q, equal_nan=True):
        return trial
    flipped = int(np.count_nonzero(q[:, ELEVATION] < 0.0))
    shifted = [
        j for j in range(q.shape[1]) if not np.allclose(canonical[:, j], q[:, j], equal_nan=True)
    ]
    words = []
    if flipped:
        words.append(
            f"{flipped} frames with negative shoulder elevation given the equivalent Y-X-Y "
            "solution (plane and axial rotation + 180 deg)"
        )
    others = sorted(set(shifted) - ({3, 4, 5} if flipped else set()))
    if others:
        words.append(f"joints {', '.join(str(j + 1) for j in others)} unwrapped along the trial")
    out = CachedTrial.of(trial)
    metadata = dict(out.metadata)
    notes = [*metadata.get("notes", ())]
    notes.append("measured angles made canonical: " + "; ".join(words or ["unwrapped"]))
    metadata["notes"] = notes
    return replace(out, q=canonical, metadata=metadata)


def _load_trial(
    dataset: Any, participant: str, task: str, number: int, side: str, cache: str | None
) -> Any:
    key = None
    if cache is not None and hasattr(dataset, "measure_key"):
        key = dataset.measure_key(participant, task, number, side)
    if key is None or cache is None:
        return dataset.load(participant, task, number, side=side)
    if hasattr(dataset, "setup_store"):  # the arm's setup kept there too (module docstring)
        dataset.setup_store = cache
    store = TrialCache(cache)
    found, why = store.lookup(key)
    if found is not None:
        path = _trial_path(dataset, participant, task, number, side)
        return found if path is None or path == found.path else replace(found, path=path)
    if why is not None:
        warnings.warn(
            f"{participant} {task} {side}{number}: measured-trial cache entry "
            f"{store.path(key)} not used ({why}); measured afresh",
            DataWarning,
            stacklevel=2,
        )
    return store.put(key, dataset.load(participant, task, number, side=side))


def _trial_path(dataset: Any, participant: str, task: str, number: int, side: str) -> Path | None:
    """The trial's raw file in this data set (an entry may come from a copy elsewhere)."""
    try:
        files = dataset.trial_files([participant], [task], side=side)
    except Exception:  # any data set: the stored path then stays
        return None
    found = [f.path for f in files if f.number == number]
    return found[0] if found else None


__all__ = [
    "CACHE_ENV",
    "CACHE_FORMAT",
    "SETUP_FORMAT",
    "CachedTrial",
    "TrialCache",
    "canonical_trial",
    "check_cache_dir",
    "default_cache_dir",
    "load_trial",
    "resolve_cache",
]
