"""Helpers shared by the command-line modules (:mod:`rhubm_qp.cli` and its subcommands)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rhubm_qp.exceptions import RhubmError


def csv_list(text: str | None) -> list[str] | None:
    """``"a, b,,c"`` -> ``["a", "b", "c"]``; None stays None."""
    return None if text is None else [t.strip() for t in text.split(",") if t.strip()]


def check_writable(folder: Path) -> None:
    """Fail before the work, not after it, when the report cannot be written."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".rhubm-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise RhubmError(f"--out {folder}: cannot write there ({exc.strerror or exc})") from None


def add_cache_options(parser: argparse.ArgumentParser) -> None:
    """``--cache DIR`` and ``--no-cache``: the measured-trial cache
    (:mod:`rhubm_qp._trial_cache`)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--cache",
        metavar="DIR",
        help="measured trials kept between runs, keyed by the raw files' content, the "
        "pipeline's code and options (default: $RHUBM_QP_CACHE, else ~/.cache/rhubm-qp/measured)",
    )
    group.add_argument(
        "--no-cache",
        action="store_true",
        help="measure every trial from its markers, and keep nothing (RHUBM_QP_CACHE=off does "
        "the same for every run)",
    )


def cache_from_args(args: argparse.Namespace) -> bool | str:
    """The ``cache`` argument of :func:`rhubm_qp.evaluate.evaluate` from the options."""
    if getattr(args, "no_cache", False):
        return False
    return str(args.cache) if getattr(args, "cache", None) else True
