"""Reports of an evaluation: CSV tables, a Markdown summary, .mot files and figures.

matplotlib is imported lazily inside :mod:`rhubm_qp.evaluate.report.figures`, so importing this
package
pulls in no plotting.
"""

from __future__ import annotations

from rhubm_qp.evaluate.report.atomic import check_report_target, write_report_atomically
from rhubm_qp.evaluate.report.writers import write_report

__all__ = ["check_report_target", "write_report", "write_report_atomically"]
