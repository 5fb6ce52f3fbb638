"""The ``rhubm-qp`` command line: one module per command.

==================  ======================================================================
module              what it holds
==================  ======================================================================
``cli.main``        the parser and :func:`main`, the entry point
``cli.evaluate``    ``evaluate``: every trial of a data set with each method, the report
``cli.track``       ``track``: one trial, one method, the angles as ``.mot`` or ``.csv``
``cli.animate``     ``animate``: a video of one trial, measured and predicted arms
``cli.measure``     ``measure``: the measured angles of a data set as ``.mot`` files
``cli.crossval``    ``crossval``: leave-one-participant-out cross-validation
``cli.fit``         ``fit``: train a posture prior
``cli.analyses``    ``analyse dominance | nullspace | extrema``
``cli.demo``        ``demo``: the bundled sample end to end (:func:`~rhubm_qp.cli.demo.run_demo`)
``cli.common``      the options and checks the commands share
==================  ======================================================================

Exit status: 0 on success; 1 when some trials of an evaluation failed (they are listed in the
summary and on stderr; the others still ran and the report is written); 2 on bad input (a
clear message on stderr, and nothing written: every option, method and the report folder are
checked before any work).
"""

from __future__ import annotations

from rhubm_qp.cli.main import build_parser, console, main

__all__ = ["build_parser", "console", "main"]
