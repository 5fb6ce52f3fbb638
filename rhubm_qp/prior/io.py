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
==============  ============================================================================

A file is loaded with ``numpy.load(path, allow_pickle=False)``: nothing in it can run code.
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
from rhubm_qp.prior.features import PriorFeatures
from rhubm_qp.prior.posture_prior import TARGETS, PosturePrior
from rhubm_qp.prior.rbf_ridge import RBFRidge

FORMAT = "rhubm-qp-posture-prior"
FORMAT_VERSION = 1


def save_prior(prior: PosturePrior, path: Any) -> None:
    """Write ``prior`` to ``path`` (``.npz``; the suffix is added by numpy if missing)."""
    from rhubm_qp import __version__

    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "package_version": __version__,
        "participants": list(prior.participants),
        "features": prior.features.to_dict(),
        "targets": list(TARGETS),
        "regressor": {
            "kind": "rbf-ridge/1",
            "gamma": float(prior.regressor.gamma),
            "lam": float(prior.regressor.lam),
        },
        "metadata": _jsonable(dict(prior.metadata)),
        "ik": _jsonable(dict(prior.ik)),
    }
    try:
        np.savez_compressed(
            Path(path),
            meta=np.array(json.dumps(meta, sort_keys=True)),
            centres=np.asarray(prior.regressor.centres, float),
            coef=np.asarray(prior.regressor.coef, float),
            mean=np.asarray(prior.regressor.mean, float),
        )
    except OSError as err:
        raise PriorError(f"cannot write the prior: {err}", path) from None


def load_prior(path: Any) -> PosturePrior:
    """Read a prior written by :func:`save_prior`.

    Raises:
        PriorError: Missing file, not a prior file, a newer format, or inconsistent arrays.
    """
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            members = set(data.files)
            missing = {"meta", "centres", "coef", "mean"} - members
            if missing:
                raise PriorError(f"not a posture-prior file: missing {sorted(missing)}", p)
            meta = json.loads(str(data["meta"][()]))
            centres = np.array(data["centres"], dtype=float)
            coef = np.array(data["coef"], dtype=float)
            mean = np.array(data["mean"], dtype=float)
    except FileNotFoundError:
        raise PriorError("no such prior file", p) from None
    except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise PriorError(f"not a readable posture-prior file ({err})", p) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise PriorError(f"not a posture-prior file (format {meta.get('format')!r})", p)
    version = meta.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise PriorError(
            f"format version {version!r} is newer than this package reads ({FORMAT_VERSION}); "
            "upgrade rhubm-qp",
            p,
        )
    if list(meta.get("targets", [])) != list(TARGETS):
        raise PriorError(f"targets {meta.get('targets')} differ from {list(TARGETS)}", p)
    try:
        reg = meta["regressor"]
        regressor = RBFRidge(centres, float(reg["gamma"]), coef, mean, float(reg["lam"]))
        return PosturePrior(
            PriorFeatures.from_dict(meta["features"]),
            regressor,
            tuple(str(v) for v in meta["participants"]),
            dict(meta.get("metadata", {})),
            dict(meta.get("ik", {})),
        )
    except PriorError as err:
        raise PriorError(str(err), p) from None
    except (KeyError, TypeError, ValueError) as err:
        raise PriorError(f"inconsistent posture-prior file ({err!r})", p) from None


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
