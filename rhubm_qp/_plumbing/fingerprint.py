"""Fingerprints that key the cache of measured trials (:mod:`rhubm_qp.datasets.trial_cache`).

A cached measurement may be used only when everything that made it is unchanged, so its key
hashes all of it:

- the **input files**, by content (:func:`file_digest`: SHA-256 of the bytes; never the
  modification time, which a copy or an editor can keep);
- the **code**: :func:`source_fingerprint` hashes the source of a module and of every module of
  the package it imports, directly or not (found by reading the ``import`` statements of the
  sources, lazy imports inside functions included; the top-level ``rhubm_qp/__init__.py``, a
  list of re-exports, is not followed), plus :data:`PIPELINE_VERSION` and the versions of the
  numerical libraries (:func:`library_versions`), which the source cannot show;
- the **options** and names, given by the caller as text (:func:`digest`).

Nothing of the package is imported here: the fingerprint reads files only.

**Regular files only.** Every file is opened by :func:`open_regular`: without blocking, and
refused (an :class:`OSError` naming it) unless it is a regular file, so that a FIFO, a device
(a link to ``/dev/zero``) or a socket in place of a trial ends in an error instead of a hang or
an endless read. The readers of :mod:`rhubm_qp.datasets.io` and the measured-trial cache open their
files the same way.
"""

from __future__ import annotations

import ast
import errno
import hashlib
import os
import stat
import sys
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import BinaryIO

#: Bumped by hand when measured numbers change for a reason the hashed sources cannot show (a
#: data file read by the pipeline, a change of behaviour in a dependency at the same version).
PIPELINE_VERSION = 1

_PACKAGE = "rhubm_qp"


def pipeline_version() -> int:
    """:data:`PIPELINE_VERSION`, read when called."""
    return PIPELINE_VERSION


_ROOT = Path(__file__).resolve().parent.parent  # rhubm_qp/ (this file: rhubm_qp/_plumbing/)


def digest(*parts: str | bytes) -> str:
    """SHA-256 (hex) of the parts, each length-prefixed so that no two lists collide."""
    h = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else part
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def open_regular(path: str | Path) -> BinaryIO:
    """A regular file opened for reading in binary (module docstring): opened without blocking
    (a FIFO without a writer would block ``open`` itself), then checked on the open file.

    Raises:
        OSError: The file cannot be opened, or it is no regular file (``strerror`` says what it
            is; ``filename`` names it).
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):  # the OS's own error, as open() gives it
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
        if not stat.S_ISREG(mode):
            kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
            raise OSError(errno.EINVAL, f"{kind}, expected a regular file", str(path))
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(path: str | Path, limit: int | None = None) -> bytes:
    """The bytes of a regular file (:func:`open_regular`), at most ``limit`` of them.

    Raises:
        OSError: As :func:`open_regular`; or the file holds more than ``limit`` bytes (EFBIG).
    """
    with open_regular(path) as handle:
        data = handle.read() if limit is None else handle.read(limit + 1)
    if limit is not None and len(data) > limit:
        raise OSError(errno.EFBIG, f"larger than {limit} bytes", str(path))
    return data


def file_digest(path: str | Path) -> str:
    """SHA-256 (hex) of a regular file's bytes (:func:`open_regular`).

    Raises:
        OSError: The file cannot be read, or is no regular file.
    """
    h = hashlib.sha256()
    with open_regular(path) as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def library_versions() -> str:
    """``numpy=..;scipy=..``: the numerical libraries the measurement runs on."""
    import numpy
    import scipy

    return f"numpy={numpy.__version__};scipy={scipy.__version__};python={sys.version_info[:2]}"


@lru_cache(maxsize=16)
def source_fingerprint(module: str) -> str:
    """SHA-256 (hex) of the source files of ``module`` and of every package module it imports,
    directly or not (module docstring). Computed once per process: the code running is the code
    imported when the process started.

    Raises:
        ValueError: ``module`` is not a module of the package.
    """
    files = sorted(_closure(module))
    if not files:
        raise ValueError(f"{module}: not a module of {_PACKAGE}")
    named = (p.relative_to(_ROOT).as_posix().encode() + b"\0" + p.read_bytes() for p in files)
    return digest(*named)


def source_modules(module: str) -> list[str]:
    """The package modules whose source :func:`source_fingerprint` hashes (dotted names)."""
    return sorted(_name_of(p) for p in _closure(module))


def _name_of(path: Path) -> str:
    rel = path.relative_to(_ROOT).with_suffix("")
    parts = [_PACKAGE, *rel.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _file_of(module: str) -> Path | None:
    """The source file of a package module (its ``__init__.py`` for a package), or None."""
    if module != _PACKAGE and not module.startswith(_PACKAGE + "."):
        return None
    rel = Path(*module.split(".")[1:])
    for candidate in (_ROOT / rel / "__init__.py", (_ROOT / rel).with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None


def _closure(module: str) -> set[Path]:
    seen: set[Path] = set()
    todo = [module]
    while todo:
        name = todo.pop()
        path = _file_of(name)
        if path is None or path in seen or name == _PACKAGE:
            continue
        seen.add(path)
        # the parent packages run first on import: follow them (not the top-level package)
        parent = name.rpartition(".")[0]
        if parent and parent != _PACKAGE:
            todo.append(parent)
        todo.extend(_imports(path, name))
    return seen


def _statements(body: list[ast.stmt]) -> Iterable[ast.stmt]:
    """Every statement of ``body`` and of the statements nested in it, at any depth (function
    and class bodies, branches, loops, ``try``/``with``/``match`` blocks): where an import
    statement can be. Expressions are not entered: no import statement is in one, and they
    are most of a module's nodes (``ast.walk`` over every node took about 4x as long)."""
    todo = list(reversed(body))
    while todo:
        node = todo.pop()
        yield node
        nested: list[ast.stmt] = []
        for field in ("body", "orelse", "finalbody"):
            block = getattr(node, field, None)
            if isinstance(block, list):
                nested += [n for n in block if isinstance(n, ast.stmt)]
        for handler in getattr(node, "handlers", None) or ():  # try / try*
            nested += handler.body
        for case in getattr(node, "cases", None) or ():  # match
            nested += case.body
        todo.extend(reversed(nested))


def _imports(path: Path, name: str) -> Iterable[str]:
    """The package modules a source file imports (absolute and relative, at any depth)."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in _statements(tree.body):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts)
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            yield target
            for alias in node.names:  # ``from pkg import module``
                candidate = f"{target}.{alias.name}"
                if _file_of(candidate) is not None:
                    yield candidate


__all__ = [
    "PIPELINE_VERSION",
    "digest",
    "file_digest",
    "library_versions",
    "open_regular",
    "pipeline_version",
    "read_regular",
    "source_fingerprint",
    "source_modules",
]
