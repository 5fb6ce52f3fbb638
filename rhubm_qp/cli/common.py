"""Helpers shared by the command-line modules (:mod:`rhubm_qp.cli` and its subcommands)."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from rhubm_qp.exceptions import RhubmError

#: Help of every ``--prior`` option.
PRIOR_HELP = (
    "posture-prior file of rhubm-qp fit for the methods that read one (qp_human, wln_human, "
    "lookup) and name none themselves (default: the shipped prior, trained on the 8 shipped "
    "UE ADL participants)"
)


#: Help of every ``--protocol`` option.
PROTOCOL_HELP = (
    "what the methods are given, comma-separated to run several side by side: measured "
    "(default: the marker-calibrated model and the measured start posture), cold (as predict "
    "from --height and --mass: lengths from stature ratios, the start posture from the prior) "
    "or position-only (cold without the hand orientation); a method under a cold protocol is "
    "reported as <method>@<protocol>"
)


def csv_list(text: str | None) -> list[str] | None:
    """``"a, b,,c"`` -> ``["a", "b", "c"]``; None stays None."""
    return None if text is None else [t.strip() for t in text.split(",") if t.strip()]


def add_trial_options(parser: argparse.ArgumentParser, *, sides: bool = True) -> None:
    """``--participants``, ``--tasks`` (and ``--sides``): which trials of DATA_DIR a command
    reads (:func:`csv_list` parses the first two)."""
    parser.add_argument("--participants", help="comma-separated participant ids (default: all)")
    parser.add_argument(
        "--tasks",
        help="comma-separated tasks: reach_across, comb_hair, drink, forward_reach, or a lab "
        "folder's own task names (default: all)",
    )
    add_markerset_option(parser)
    if sides:
        parser.add_argument(
            "--sides",
            help="arms: R, L or R,L (default: every side present in DATA_DIR); a left arm is "
            "measured mirrored into the right-arm model",
        )


def add_markerset_option(parser: argparse.ArgumentParser) -> None:
    """``--markerset FILE|NAME``: a lab folder's marker set (every command that reads trials;
    :func:`rhubm_qp.cli.main` hands it to the data sets through :data:`MARKERSET_ENV`)."""
    parser.add_argument(
        "--markerset",
        metavar="FILE|NAME",
        help="a lab folder's marker set: a TOML file or a shipped name (ue_adl, "
        "pyomeca_boxlifting, isb_wu2005 ...), instead of DATA_DIR/markerset.toml",
    )


#: The variable that hands ``--markerset`` to the data sets (and to the workers started by the
#: command): :data:`rhubm_qp.datasets.registry.MARKERSET_ENV`, named here without importing them.
MARKERSET_ENV = "RHUBM_QP_MARKERSET"


def add_report_folder_options(parser: argparse.ArgumentParser) -> None:
    """``--out`` (a report folder, written atomically) and ``--overwrite``
    (:func:`rhubm_qp.evaluate.report.check_report_target`)."""
    parser.add_argument(
        "--out",
        required=True,
        help="report folder: new or empty, or a previous report with --overwrite (written "
        "into a temporary folder beside it, then moved into place)",
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace a previous report in --out"
    )


def check_writable(folder: Path) -> None:
    """Fail before the work, not after it, when the output cannot be written there; creates
    nothing (the writers make their folders once the work is done).

    Raises:
        RhubmError: ``folder`` is a file, or it cannot be created or written in.
    """
    from rhubm_qp.evaluate.report.atomic import check_can_create

    if folder.exists() and not folder.is_dir():
        raise RhubmError(f"--out {folder}: is a file; expected a folder")
    if not folder.is_dir():
        check_can_create(folder)
        return
    try:  # an existing folder: a nameless file made and gone at once
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise RhubmError(f"--out {folder}: cannot write there ({exc.strerror or exc})") from None


def add_cache_options(parser: argparse.ArgumentParser) -> None:
    """``--cache DIR`` and ``--no-cache``: the measured-trial cache
    (:mod:`rhubm_qp.datasets.trial_cache`)."""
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


#: What reading raw markers adds to the workers' imports
# (:data:`rhubm_qp._plumbing.parallel.PRELOAD`: : the filter, the gap filling, ``ADLinfo.xlsx``):
# about 0.6 s, which a worker that only reads : measured trials (cached, or a ``.mot`` folder) does
# without.
MEASUREMENT_MODULES = (
    "rhubm_qp.datasets.mocap.pipeline",
    "scipy.signal",
    "scipy.interpolate",
    "openpyxl",
)


def measurement_modules(folder: Path, cache: bool | str) -> tuple[str, ...]:
    """:data:`MEASUREMENT_MODULES` when a command's trials in ``folder`` will be measured from
    the markers (a raw data set, and no measured-trial cache to read them from), else none:
    what its workers import beyond :data:`~rhubm_qp._plumbing.parallel.PRELOAD`
    (:meth:`Workers.warm`).

    A folder of ``.mot`` files is told by the rule of :func:`rhubm_qp.datasets.open_dataset`,
    checked here without importing the data sets (this runs before the workers start)."""
    from rhubm_qp.datasets.trial_cache import resolve_cache

    return MEASUREMENT_MODULES if not angle_folder(folder) and resolve_cache(cache) is None else ()


def angle_folder(folder: Path) -> bool:
    """True for a folder of ``.mot`` (or ``.sto``) files with ``subjects.csv``: its trials are
    read as angles, never measured (the rule of :func:`rhubm_qp.datasets.open_dataset`, checked
    without importing the data sets)."""
    has_angles = any(folder.glob("*.mot")) or any(folder.glob("*.sto"))
    return (folder / "subjects.csv").is_file() and has_angles


def cache_from_args(args: argparse.Namespace) -> bool | str:
    """The ``cache`` argument of :func:`rhubm_qp.evaluate.evaluate` from the options."""
    if getattr(args, "no_cache", False):
        return False
    return str(args.cache) if getattr(args, "cache", None) else True


def add_personalise_option(parser: argparse.ArgumentParser) -> None:
    """``--personalise other-tasks`` (``evaluate``, ``crossval``)."""
    parser.add_argument(
        "--personalise",
        choices=("other-tasks",),
        default=None,
        help="other-tasks: each method that reads a prior (qp_human, wln_human) also runs as "
        "<method>+personal, its prior adapted per scored trial to the same person and arm on "
        "their trials of the other tasks only (nothing of the scored task seen)",
    )
