"""Your own lab's motion capture: marker sets as files, TRC and C3D trials, any task.

* :mod:`~.layout` -- ``markerset.toml``, ``participants.csv``, ``<p>/<p>_<task>_<side>_<n>``
  ``.trc|.c3d``, ``<p>/<p>_static.trc|.c3d``;
* :mod:`~.view` -- :class:`LabDataset`: trials of measured joint angles;
* :mod:`~.convert` -- a UE ADL folder, or the box-lifting c3d, written in the lab layout;
* :mod:`~.check` -- ``rhubm-qp markerset check``: which trials hold every marker of the set.
"""

from __future__ import annotations

from .layout import LabLayout, looks_like_lab, read_participants
from .view import LabDataset, LabTrial

__all__ = ["LabDataset", "LabLayout", "LabTrial", "looks_like_lab", "read_participants"]
