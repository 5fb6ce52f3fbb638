"""Every code block of the README and of every page of the documentation site (``docs/``) is
checked, so that the examples cannot rot:

* every ```python block runs as written, page by page, in order (one namespace per page), from
  a repository-like working folder with ``../shared`` beside it;
* every ```bash line that calls ``rhubm-qp`` is parsed by the command's own parser (the command
  and each option exist and take the values shown); those commands read whole data sets and run
  for minutes, so they are parsed, not run (the tests of each command run it on small data).
  The other lines of the bash blocks (set-up, ``dask``, ``git``, the test commands) are listed in
  :data:`OTHER_COMMANDS`: a line that is neither fails, so nothing slips through unchecked.

The blocks write files (``rhubm.xml``), so they run in a temporary folder laid out like the
checkout: ``<tmp>/repo`` (the working directory) beside ``<tmp>/shared`` (a link to the real
``../shared``), so that ``../shared/data/ue_adl`` resolves as it does from the repository root.
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import pytest
from rhubm_testing import SHARED_DATA, require_data

from rhubm_qp.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, *sorted(DOCS.rglob("*.md"))]
BLOCK = re.compile(r"^```(python|bash)\n(.*?)^```", re.DOTALL | re.MULTILINE)
#: The programs a bash block may call besides rhubm-qp (not run here; each is CI's own step or
#: a third-party tool).
OTHER_COMMANDS = ("python3", ".venv/bin/pip", ".venv/bin/python", "bash", "dask", "mkdocs")


def blocks(page: Path, kind: str) -> list[str]:
    return [code for lang, code in BLOCK.findall(page.read_text()) if lang == kind]


def page_id(page: Path) -> str:
    return page.relative_to(ROOT).as_posix()


PYTHON_PAGES = [p for p in PAGES if blocks(p, "python")]
BASH_PAGES = [p for p in PAGES if blocks(p, "bash")]


def test_the_pages_have_the_examples():
    assert {page_id(p) for p in PYTHON_PAGES} >= {
        "README.md",
        "docs/getting-started.md",
        "docs/model.md",
        "docs/evaluating.md",
        "docs/extending.md",
        "docs/prior.md",
        "docs/analyses.md",
        "docs/bad-input.md",
    }
    extending = "\n".join(blocks(DOCS / "extending.md", "python"))
    for needed in ("class ElbowOut(Task)", "class HandAboveTable(Limit)", "register_method("):
        assert needed in extending
    first = BLOCK.search(README.read_text())
    assert first and first.group(1) == "bash"  # the two set-up commands open the README
    assert len(README.read_text().splitlines()) <= 150


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=page_id)
def test_python_blocks_run_in_order(page, tmp_path, monkeypatch):
    require_data(SHARED_DATA / "ue_adl")
    repo = tmp_path / "repo"
    repo.mkdir()
    (tmp_path / "shared").symlink_to(SHARED_DATA.parent, target_is_directory=True)
    monkeypatch.chdir(repo)
    namespace: dict = {"__name__": "docs"}
    for number, block in enumerate(blocks(page, "python"), start=1):
        try:
            exec(compile(block, f"{page_id(page)} python block {number}", "exec"), namespace)
        except Exception as exc:  # name the block that rotted
            pytest.fail(f"{page_id(page)} python block {number} fails: {type(exc).__name__}: {exc}")
    assert os.path.basename(os.getcwd()) == "repo"
    if page.name == "model.md":
        assert (repo / "rhubm.xml").read_text().startswith("<mujoco")
        assert "<OpenSimDocument" in (repo / "rhubm.osim").read_text()
    if page.name == "extending.md":
        result = namespace["result"]
        assert result.method == "table_reach" and result.all_converged
    if page.name in ("README.md", "getting-started.md"):
        assert namespace["result"].all_converged


def command_lines(page: Path) -> list[list[str]]:
    """The command lines of a page's bash blocks, split as the shell would (comments and
    leading ``NAME=value`` assignments dropped, ``&&`` chains split)."""
    out = []
    for block in blocks(page, "bash"):
        for line in block.splitlines():
            words = shlex.split(line, comments=True)
            while words:
                cut = words.index("&&") if "&&" in words else len(words)
                command, words = words[:cut], words[cut + 1 :]
                while command and re.fullmatch(r"[A-Z_]+=\S*", command[0]):
                    command = command[1:]
                if command:
                    out.append(command)
    return out


@pytest.mark.parametrize("page", BASH_PAGES, ids=page_id)
def test_bash_command_lines_parse(page):
    parser = build_parser()
    checked = 0
    for command in command_lines(page):
        program = command[0]
        if program.endswith("rhubm-qp"):
            try:
                args = parser.parse_args(command[1:])
            except SystemExit:
                pytest.fail(f"{page_id(page)}: the parser refuses {shlex.join(command)}")
            assert callable(args.func)
            checked += 1
        else:
            assert program in OTHER_COMMANDS, f"{page_id(page)}: unchecked {shlex.join(command)}"
    assert checked or page == DOCS / "contributing.md"


def test_a_wrong_option_is_caught():
    """The parse check is not vacuous: a misspelt option or command fails it."""
    parser = build_parser()
    for wrong in (["evaluate", "DATA", "--out", "O", "--metods", "ln"], ["evaluat", "DATA"]):
        with pytest.raises(SystemExit):
            parser.parse_args(wrong)
