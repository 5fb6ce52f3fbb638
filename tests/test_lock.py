"""The locks (requirements/lock*.txt) against pyproject.toml: a file check, no network.

``bash requirements/refresh`` writes them; these tests fail when pyproject.toml asks for a
package or a range that the lock does not satisfy (so the lock must be refreshed), when the
demo's lock pins another version than the test lock, or when a pin has no hash (pip's
``--require-hashes`` would refuse the whole file).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PIN = re.compile(
    r"^([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?$"
)


#: The lock is resolved for CPython 3.11 and newer (``--python-version 3.11``).
LOCKED_PYTHON = {"python_version": "3.11", "python_full_version": "3.11.0"}


def locked(name: str) -> list[tuple[str, str, str | None, bool]]:
    """(package, version, marker, hashed) of each pin of ``requirements/<name>``."""
    lines = (ROOT / "requirements" / name).read_text().splitlines()
    pins = []
    for k, line in enumerate(lines):
        match = PIN.match(line)
        if match:
            follow = lines[k + 1] if k + 1 < len(lines) else ""
            hashed = line.endswith("\\") and "--hash=sha256:" in follow
            pins.append((canonicalize_name(match[1]), match[3], match[4], hashed))
    return pins


def wanted() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = [r for r in project["optional-dependencies"]["test"] if not r.startswith("rhubm")]
    return [Requirement(r) for r in (*project["dependencies"], *extras)]


@pytest.mark.parametrize("lock", ["lock-test.txt", "lock.txt"])
def test_every_pin_has_a_hash(lock: str) -> None:
    pins = locked(lock)
    assert len(pins) > 20
    assert [p for p, _v, _m, hashed in pins if not hashed] == []


def test_the_test_lock_satisfies_pyproject() -> None:
    pins = locked("lock-test.txt")
    for requirement in wanted():
        if requirement.marker is not None and not requirement.marker.evaluate(LOCKED_PYTHON):
            continue  # not for the locked Pythons (tomli before 3.11)
        name = canonicalize_name(requirement.name)
        versions = [v for p, v, _m, _h in pins if p == name]
        assert versions, f"{requirement.name} is not in the lock: bash requirements/refresh"
        for version in versions:
            assert requirement.specifier.contains(version, prereleases=True), (
                f"lock-test.txt pins {requirement.name}=={version}, pyproject.toml asks "
                f"{requirement}: bash requirements/refresh"
            )


def test_the_demo_lock_pins_the_test_locks_versions() -> None:
    test = {(p, m): v for p, v, m, _h in locked("lock-test.txt")}
    demo = locked("lock.txt")
    assert {p for p, *_ in demo} >= {"mujoco", "mink", "numpy", "daqp"}
    assert [(p, v, test.get((p, m))) for p, v, m, _h in demo if test.get((p, m)) != v] == []
