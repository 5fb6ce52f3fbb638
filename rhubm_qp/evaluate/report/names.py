"""File names of a report: the trial's stem and a method label made safe for a file name."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rhubm_qp.evaluate import TrialOutcome


def safe_label(label: str) -> str:
    """``label`` with every character but letters, digits, ``-`` and ``_`` replaced by ``_``."""
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in label).strip("_")


def outcome_stem(outcome: TrialOutcome) -> str:
    """``<participant>_<task>_<n>_<side>``: the trial's part of its file names."""
    return outcome.key.stem
