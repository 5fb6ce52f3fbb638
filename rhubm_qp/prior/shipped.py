"""The prior shipped with the package, and priors read once per process.

``rhubm_qp/prior/human_prior.npz`` is trained on the 8 UE ADL participants of
``/work/shared/data/ue_adl`` (both arms, trials 1-2 of reach across, comb hair, drink and
forward reach) by the documented command (README, "The learned posture prior")::

    rhubm-qp fit ../shared/data/ue_adl --out rhubm_qp/prior/human_prior.npz

so ``qp_human``, ``wln_human`` and ``lookup`` work out of the box on anyone's data; its
``metadata`` lists the training participants, which an evaluation on those same people marks as
training data, not accuracy.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import PriorError

#: The shipped prior's path inside the package.
SHIPPED_PRIOR = Path(__file__).resolve().parent / "human_prior.npz"


def shipped_prior_path() -> Path:
    """The shipped prior file (:data:`SHIPPED_PRIOR`).

    Raises:
        PriorError: The file is missing (an installation without the package data).
    """
    if not SHIPPED_PRIOR.is_file():
        raise PriorError(
            "the shipped posture prior is missing; regenerate it with "
            "'rhubm-qp fit DATA --out rhubm_qp/prior/human_prior.npz' or give --prior",
            SHIPPED_PRIOR,
        )
    return SHIPPED_PRIOR


def cached_prior(path: str | Path | None = None) -> Any:
    """The prior at ``path`` (None: the shipped one), read once per process and file version
    (path, size and modification time)."""
    p = shipped_prior_path() if path is None else Path(path).expanduser()
    try:
        stat = p.stat()
    except OSError:
        raise PriorError("no such prior file", p) from None
    return _read(str(p.resolve()), stat.st_size, stat.st_mtime_ns)


@lru_cache(maxsize=16)
def _read(path: str, size: int, mtime_ns: int) -> Any:
    from rhubm_qp.prior.posture_prior import load_prior

    return load_prior(path)


__all__ = ["SHIPPED_PRIOR", "cached_prior", "shipped_prior_path"]
