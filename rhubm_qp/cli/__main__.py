"""``python -m rhubm_qp.cli``: the ``rhubm-qp`` command."""

from rhubm_qp.cli.main import console

raise SystemExit(console())
