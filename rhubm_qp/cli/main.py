"""The ``rhubm-qp`` parser and its entry point :func:`main`; each command adds itself from its
module (:mod:`rhubm_qp.cli.evaluate`, :mod:`rhubm_qp.cli.track` ...).

Exit status: 0 on success; 1 when some trials of an evaluation failed (they are listed in the
summary and on stderr; the others still ran and the report is written); 2 on bad input (a
clear message on stderr, and nothing written: every option, method and the report folder are
checked before any work).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from rhubm_qp.exceptions import RhubmError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rhubm-qp",
        description="Human-like arm motion: LN, WLN and QP inverse kinematics against motion "
        "capture.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    from rhubm_qp.cli.analyses import add_analysis_commands
    from rhubm_qp.cli.animate import add_animate_command
    from rhubm_qp.cli.convert import add_convert_command
    from rhubm_qp.cli.crossval import add_crossval_command
    from rhubm_qp.cli.demo import add_demo_command
    from rhubm_qp.cli.evaluate import add_evaluate_command
    from rhubm_qp.cli.fit import add_fit_command
    from rhubm_qp.cli.markerset import add_markerset_command
    from rhubm_qp.cli.measure import add_measure_command
    from rhubm_qp.cli.predict import add_predict_command
    from rhubm_qp.cli.track import add_track_command

    add_demo_command(sub)
    add_evaluate_command(sub)
    add_track_command(sub)
    add_animate_command(sub)

    add_measure_command(sub)
    add_analysis_commands(sub)
    add_crossval_command(sub)
    add_fit_command(sub)
    add_predict_command(sub)
    add_convert_command(sub)
    add_markerset_command(sub)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread as an interrupt (:func:`main`)."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rhubm-qp`` command.

    SIGTERM ends a command as Ctrl-C (SIGINT) does, with exit code 143: it is raised as an
    interrupt in the main thread, so that the worker processes are terminated and the fork
    server ends (:meth:`rhubm_qp._plumbing.parallel.Workers.close`), and a report's staging
    folder is removed (:mod:`rhubm_qp.evaluate.report.atomic`), instead of the default of dying at
    once
    and leaving them behind."""
    import signal
    import threading
    import time

    started = time.perf_counter()  # the command's own wall time starts here (demo, evaluate)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # recorded by fit in its file
    args.started = started
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def console() -> int:
    """The ``rhubm-qp`` console script: :func:`main`, then this process ends without tearing
    its modules down (``python -m rhubm_qp.cli`` exits normally, for the profilers).

    **Decision.** After a command the interpreter's own shutdown (freeing numba's compiled
    code, MuJoCo, SciPy and some 2,000 modules one by one) took 0.3-0.45 s, up to a tenth of
    a short evaluation. Here the exit handlers run as at a normal exit (``atexit``: the
    worker processes' and the fork server's ends, temporary folders, logging), standard
    output and error are flushed, and the process ends with the command's status
    (``os._exit``). Every file the commands write is closed by then (they write in ``with``
    blocks); an exception that escapes :func:`main` (a bug) takes the normal exit, traceback
    and all. :func:`main` itself returns normally (tests and notebooks call it)."""
    import atexit
    import os

    code = main()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed, or a broken pipe: nothing more to show
            pass
    os._exit(code)


def _run(args: Any) -> int:
    import os

    from rhubm_qp.cli.common import MARKERSET_ENV

    chosen = getattr(args, "markerset", None) if args.command != "markerset" else None
    before = os.environ.get(MARKERSET_ENV)
    try:
        if chosen is not None:  # the lab folder's set for this command and its workers
            os.environ[MARKERSET_ENV] = _checked_markerset(chosen)
        return int(args.func(args))
    except RhubmError as exc:
        print(f"rhubm-qp: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file the command reads or writes, named by the OS
        print(f"rhubm-qp: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print("rhubm-qp: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("rhubm-qp: interrupted", file=sys.stderr)
        return 130
    finally:
        if chosen is not None:
            if before is None:
                os.environ.pop(MARKERSET_ENV, None)
            else:
                os.environ[MARKERSET_ENV] = before


def _checked_markerset(text: str) -> str:
    """``--markerset`` checked now (before any work) and made absolute where it is a file, so
    that a worker in another folder reads the same (shipped names stay names).

    Raises:
        MarkerSetError: Not a valid file or shipped name.
    """
    from pathlib import Path

    from rhubm_qp.datasets.mocap.markersets import load_markersets

    items = [t.strip() for t in text.split(",") if t.strip()]
    load_markersets(items)
    return ",".join(str(Path(t).absolute()) if Path(t).is_file() else t for t in items)
