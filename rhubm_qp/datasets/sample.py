"""The small real sample bundled with the package (UE ADL participant ADL003; see its
PROVENANCE.md): a static trial, a forward reach and a drink, with their processed angles."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

SAMPLE_PARTICIPANT = "ADL003"


def sample_folder() -> Path:
    """Folder laid out like the UE ADL database (``ADLinfo.xlsx`` + ``ADL003/``)."""
    return Path(str(resources.files("rhubm_qp.datasets") / "ue_adl_sample"))
