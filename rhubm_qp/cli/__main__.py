"""``python -m rhubm_qp.cli``: the ``rhubm-qp`` command, with the interpreter's normal exit (so
that ``python -m cProfile -m rhubm_qp.cli ...`` and other tools that act after the module has
run still do; the console script ends faster: :func:`rhubm_qp.cli.main.console`)."""

from rhubm_qp.cli.main import main

raise SystemExit(main())
