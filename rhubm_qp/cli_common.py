"""Helpers shared by the command-line modules (:mod:`rhubm_qp.cli` and its subcommands)."""

from __future__ import annotations

from pathlib import Path

from rhubm_qp.exceptions import RhubmError

#: Help of every ``--prior`` option.
PRIOR_HELP = (
    "posture-prior file of rhubm-qp fit for the methods that read one (qp_human, wln_human, "
    "lookup) and name none themselves (default: the shipped prior, trained on the 8 shipped "
    "UE ADL participants)"
)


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
