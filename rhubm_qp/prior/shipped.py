"""The priors shipped with the package, and priors read once per process.

``rhubm_qp/prior/human_prior.npz`` is trained on the 8 participants of the shared UE ADL data set
(``../shared/data/ue_adl`` beside a checkout; both arms, trials 1-2 of reach across, comb hair,
drink and forward reach) by the documented command (README, "The learned posture prior")::

    rhubm-qp fit ../shared/data/ue_adl --out rhubm_qp/prior/human_prior.npz --overwrite
        --jobs 2 --quiet

(702 s on 2 cores shared at load 8; RBF gamma 2.0, lam 1e-4; alpha 0.047, torso weight 155.6,
start offset 0.85: the surrogate's mean arm RMS on its training trials' out-of-fold priors
3.92 -> 3.83 deg)

so ``qp_human``, ``wln_human`` and ``lookup`` work out of the box on anyone's data; its
``metadata`` lists the training participants, which an evaluation on those same people marks as
training data, not accuracy.

``rhubm_qp/prior/human_prior_no_ADL003.npz`` (:data:`DEMO_PRIOR`, about 60 kB: no lookup table) is
the same fit on the 7 participants other than ADL003, the bundled sample's participant, so that
``rhubm-qp demo`` shows ``qp_human`` held out, on a person its prior never saw. It was made, from
the checkout's root, by exactly this command (its ``metadata["command"]``; one line, broken
here for width)::

    rhubm-qp fit ../shared/data/ue_adl
        --participants ADL001,ADL002,ADL004,ADL005,ADL006,ADL007,ADL008
        --out rhubm_qp/prior/human_prior_no_ADL003.npz --no-lookup --overwrite --jobs 2 --quiet

(112 trials of 7 participants, 638 s on 2 cores shared at load 8-14; RBF gamma 2.0, lam 1e-4;
alpha 0.064, torso weight 140.8, start offset 0.78: the same gains as fold ADL003 of
``rhubm-qp crossval``, the same fit).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from rhubm_qp.exceptions import PriorError

#: The shipped prior's path inside the package.
SHIPPED_PRIOR = Path(__file__).resolve().parent / "human_prior.npz"
#: The demo's prior: trained without the demo's participant ADL003 (module docstring).
DEMO_PRIOR = SHIPPED_PRIOR.with_name("human_prior_no_ADL003.npz")
#: The participant the demo's prior never saw.
DEMO_HELD_OUT = "ADL003"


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


__all__ = ["DEMO_HELD_OUT", "DEMO_PRIOR", "SHIPPED_PRIOR", "cached_prior", "shipped_prior_path"]
