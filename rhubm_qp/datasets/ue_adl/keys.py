"""The key of a measured UE ADL trial: what its measurement read and ran (the cache's key,
:mod:`rhubm_qp.datasets.trial_cache`).

A trial's measured angles depend on its own file, on the participant's static trial (the
calibration), on every movement trial of that arm (the pooled SCoRE shoulder centre), on
``ADLinfo.xlsx`` (height, mass, tapes: the subject), on the view's options (filter, gap cap, fit
weights, thorax shape) and on the code (:func:`~rhubm_qp._plumbing.fingerprint.source_fingerprint`
of this package's view, the pipeline version, numpy and scipy). The key hashes all of them, the
files by content (:mod:`rhubm_qp._plumbing.fingerprint`). The folder's own path is not in it: a copy
of the data hits the same entries.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rhubm_qp._plumbing.fingerprint import (
    digest,
    file_digest,
    library_versions,
    pipeline_version,
    source_fingerprint,
)

from ..trials import TrialFile

#: The module whose import closure is the measurement's code.
_PIPELINE_MODULE = "rhubm_qp.datasets.ue_adl.view"


def arm_key(
    arm_files: Sequence[TrialFile],
    static: Path,
    adlinfo: Path,
    options: dict[str, Any],
) -> str:
    """SHA-256 (hex) of what a participant's arm's setup reads and runs: the code, the options,
    the static trial, ``ADLinfo.xlsx`` and every movement trial of the arm (SCoRE pools them).

    Args:
        arm_files: Every movement trial of the participant's arm.
        static: The participant's static trial.
        adlinfo: ``ADLinfo.xlsx`` (it need not exist).
        options: The view's options, by name (their ``repr`` is hashed).

    Raises:
        OSError: A file cannot be read.
    """
    parts = [
        "rhubm-qp measured arm",
        f"pipeline {pipeline_version()}",
        f"code {source_fingerprint(_PIPELINE_MODULE)}",
        library_versions(),
        "options " + ";".join(f"{k}={options[k]!r}" for k in sorted(options)),
        f"static {static.name} {file_digest(static)}",
        f"ADLinfo.xlsx {file_digest(adlinfo) if adlinfo.is_file() else 'absent'}",
    ]
    parts += [f"arm {f.side} {f.path.name} {file_digest(f.path)}" for f in arm_files]
    return digest(*parts)


def measure_key(trial: TrialFile, arm: str) -> str:
    """SHA-256 (hex) of everything the measurement of ``trial`` reads and runs: its arm's key
    (:func:`arm_key`, which hashes the trial's file too) and which trial it is."""
    return digest(
        "rhubm-qp measured trial",
        arm,
        f"trial {trial.participant} {trial.task} {trial.number} {trial.side} {trial.path.name}",
    )


def setup_key(arm: str) -> str:
    """SHA-256 (hex) of an arm's setup (calibration, subject, notes) in the measured-trial
    cache: its arm's key (:func:`arm_key`: every file the setup reads, the options, the code)."""
    return digest("rhubm-qp arm setup", arm)


def pin_code_fingerprint() -> str:
    """The fingerprint of the measurement's code, computed now and kept for this process (and
    for the processes forked from it: :mod:`~.preload`)."""
    return source_fingerprint(_PIPELINE_MODULE)


__all__ = ["arm_key", "measure_key", "pin_code_fingerprint", "setup_key"]
