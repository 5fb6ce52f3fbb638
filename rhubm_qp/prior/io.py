"""The posture-prior file: one ``.npz`` (a zip of ``.npy`` arrays), read without pickle.

Format ``rhubm-qp-posture-prior``, version 1. Members:

==============  ============================================================================
member          content
==============  ============================================================================
``meta``        a 0-d unicode array: JSON text with ``format`` ("rhubm-qp-posture-prior"),
                ``format_version`` (1), ``package_version``, ``participants`` (the training
                participants), ``features`` (the feature definition and its weights:
                :meth:`PriorFeatures.to_dict`), ``targets`` (column names), ``regressor``
                ("rbf-ridge/1") with ``gamma`` and ``lam``, ``metadata`` (how it was made:
                hyper-parameters, the inner CV grid and scores, frames, command, date) and
                ``ik`` (the IK parameters fitted with the prior, possibly empty)
``centres``     (M, F) float64: RBF centres
``coef``        (M + F + 1, T) float64: coefficients
``mean``        (T,) float64: target mean
``lookup_*``    optional: the nearest-neighbour lookup table (:mod:`rhubm_qp.prior.lookup`;
                int16 members, described by ``meta["lookup"]``)
==============  ============================================================================

A file is loaded with ``numpy.load(path, allow_pickle=False)``: nothing in it can run code. It
must be a regular file (:func:`~rhubm_qp._plumbing.fingerprint.open_regular`: a FIFO or a device is
refused, never waited on), and every number the prediction computes with is checked finite as
it is read: a NaN or infinite member (``centres``, ``coef``, ``mean``, or another float member)
or a non-finite number in ``meta``'s ``regressor``, ``features`` or ``ik`` is refused, naming
the member and how many of its entries, instead of a prediction that is NaN at every frame.
Unknown extra members and unknown JSON keys are ignored (forward compatible); a newer
``format_version`` is refused with a clear message.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from rhubm_qp.exceptions import PriorError

FORMAT = "rhubm-qp-posture-prior"
FORMAT_VERSION = 1
#: The array members every prior file has (besides ``meta``).
ARRAYS = ("centres", "coef", "mean")


def write_prior_file(path: Any, meta: dict[str, Any], arrays: dict[str, Any]) -> None:
    """Write ``meta`` (JSON-able; ``format`` and ``format_version`` are set here) and the
    ``arrays`` (integer arrays kept as they are, the others as float64) to one ``.npz`` at
    ``path`` (the suffix is added by numpy if missing)."""
    meta = {**_jsonable(meta), "format": FORMAT, "format_version": FORMAT_VERSION}
    members: dict[str, Any] = {
        name: value if _is_integer(value) else np.asarray(value, float)
        for name, value in arrays.items()
    }
    members["meta"] = np.array(json.dumps(meta, sort_keys=True))
    try:
        np.savez_compressed(Path(path), **members)
    except OSError as err:
        raise PriorError(f"cannot write the prior: {err}", path) from None


def read_prior_file(path: Any) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``(meta, arrays)`` of a prior file, its format and version checked.

    Raises:
        PriorError: Missing file, not a regular file, not a prior file, a newer format, or a
            number that is not finite (module docstring).
    """
    from rhubm_qp._plumbing.fingerprint import open_regular

    p = Path(path)
    try:
        with open_regular(p) as handle, np.load(handle, allow_pickle=False) as data:
            members = set(data.files)
            missing = {"meta", *ARRAYS} - members
            if missing:
                raise PriorError(f"not a posture-prior file: missing {sorted(missing)}", p)
            meta = json.loads(str(data["meta"][()]))
            arrays = {name: np.array(data[name], dtype=float) for name in members - {"meta"}}
    except FileNotFoundError:
        raise PriorError("no such prior file", p) from None
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise PriorError(f"not a readable posture-prior file ({err})", p) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise PriorError(f"not a posture-prior file (format {found!r})", p)
    version = meta.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise PriorError(
            f"format version {version!r} is newer than this package reads ({FORMAT_VERSION}); "
            "upgrade rhubm-qp",
            p,
        )
    for name in sorted(arrays):
        bad = int(np.count_nonzero(~np.isfinite(arrays[name])))
        if bad:
            raise PriorError(
                f"member {name!r} holds {bad} of {arrays[name].size} numbers that are not finite "
                "(NaN or inf): the prior would predict NaN",
                p,
            )
    for part in ("regressor", "features", "ik"):
        where = _non_finite(meta.get(part), part)
        if where:
            raise PriorError(f"meta {where} is not a finite number", p)
    return meta, arrays


def _non_finite(value: Any, where: str) -> str | None:
    """Where a JSON value holds a NaN or an infinity (``a.b[2]``), or None."""
    if isinstance(value, float):
        return None if np.isfinite(value) else where
    if isinstance(value, dict):
        items: Any = ((f"{where}.{k}", v) for k, v in value.items())
    elif isinstance(value, list):
        items = ((f"{where}[{i}]", v) for i, v in enumerate(value))
    else:
        return None
    for name, item in items:
        found = _non_finite(item, name)
        if found:
            return found
    return None


def _is_integer(value: Any) -> bool:
    return isinstance(value, np.ndarray) and np.issubdtype(value.dtype, np.integer)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
