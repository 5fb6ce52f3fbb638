"""Every ```python block of the README runs as written, in order, from the repository root with
``../shared`` beside it (so the examples cannot rot).

The blocks write files (``rhubm.xml``), so they run in a temporary folder laid out like the
checkout: ``<tmp>/repo`` (the working directory) beside ``<tmp>/shared`` (a link to the real
``../shared``), so that ``../shared/data/ue_adl`` resolves as it does from the repository root.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from rhubm_testing import SHARED_DATA, require_data

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.DOTALL | re.MULTILINE)


def python_blocks() -> list[str]:
    return BLOCK.findall(README.read_text())


def test_readme_has_the_examples():
    blocks = python_blocks()
    text = "\n".join(blocks)
    assert len(blocks) >= 6
    for needed in ("class ElbowOut(Task)", "class HandAboveTable(Limit)", "register_method("):
        assert needed in text


def test_readme_python_blocks_run_in_order(tmp_path, monkeypatch):
    require_data(SHARED_DATA / "ue_adl")
    repo = tmp_path / "repo"
    repo.mkdir()
    (tmp_path / "shared").symlink_to(SHARED_DATA.parent, target_is_directory=True)
    monkeypatch.chdir(repo)
    namespace: dict = {"__name__": "readme"}
    for number, block in enumerate(python_blocks(), start=1):
        try:
            exec(compile(block, f"README.md python block {number}", "exec"), namespace)
        except Exception as exc:  # name the block that rotted
            pytest.fail(f"README python block {number} fails: {type(exc).__name__}: {exc}")
    assert (repo / "rhubm.xml").read_text().startswith("<mujoco")
    result = namespace["result"]
    assert result.method == "table_reach" and result.all_converged
    assert os.path.basename(os.getcwd()) == "repo"
