"""The joint-angle table the ``.mot``/``.sto`` and angle-CSV readers return.

Which columns are angles (the rule, applied to the column name, case-insensitive):

- translational: the name ends in ``_tx``, ``_ty`` or ``_tz`` (OpenSim coordinates such as
  ``pelvis_tx``) or contains ``trans`` (``box_transX``), but not ``transverse``;
- rates and other non-angles: the name contains ``velocity`` or ``speed``
  (``Finger Velocity`` of the UE ADL angle files);
- every other column is rotational.

Rotational columns are stored in radians; when the file says they are in degrees they are
converted. Other columns are kept exactly as written (OpenSim translations are in metres).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rhubm_qp.exceptions import DataFormatError

from ._text import PathLike

FloatArray = NDArray[np.float64]

_TRANSLATION = re.compile(r"(_t[xyz]$)|(trans(?!verse))", re.IGNORECASE)
_NOT_ANGLE = re.compile(r"velocity|speed", re.IGNORECASE)


def is_rotational(name: str) -> bool:
    """True if a column holds an angle, by the rule in the module docstring."""
    return not (_TRANSLATION.search(name.strip()) or _NOT_ANGLE.search(name))


@dataclass(frozen=True, eq=False)
class AngleTable:
    """Joint coordinates over time.

    Attributes:
        time: (N,) time [s].
        names: K column names (``time`` excluded).
        values: (N, K) values; rotational columns [rad], the others as in the file
            (translations [m]).
        in_degrees: Whether the file declared its angles in degrees (``inDegrees=yes``), as
            read; None when it did not say (then nothing was converted).
        header: Header fields as read (``{"version": "1", "nRows": "250", ...}``).
        source: The file read.
        rotational: K flags, True for the columns treated as angles.
        notes: What the reader repaired (duplicated rows dropped, rows put in time order), one
            sentence each (:mod:`rhubm_qp.datasets.io._time`).
        header_lines: The 1-based line of each header field (``{"inDegrees": 5, ...}``).
    """

    time: FloatArray
    names: tuple[str, ...]
    values: FloatArray
    in_degrees: bool | None
    header: Mapping[str, str] = field(default_factory=dict)
    source: str = ""
    rotational: tuple[bool, ...] = ()
    notes: tuple[str, ...] = ()
    header_lines: Mapping[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        time = np.array(self.time, dtype=np.float64)
        values = np.array(self.values, dtype=np.float64)
        names = tuple(str(n) for n in self.names)
        rotational = (
            tuple(bool(r) for r in self.rotational)
            if self.rotational
            else tuple(is_rotational(n) for n in names)
        )
        n = time.shape[0] if time.ndim == 1 else -1
        if time.ndim != 1 or values.shape != (n, len(names)) or len(rotational) != len(names):
            raise DataFormatError(
                self.source,
                f"time {time.shape}, values {values.shape}, {len(names)} names and "
                f"{len(rotational)} rotational flags do not match; expected (N,), (N, K), K, K",
            )
        duplicates = sorted({x for x in names if names.count(x) > 1})
        if duplicates:
            raise DataFormatError(self.source, f"duplicate column names {duplicates}")
        time.setflags(write=False)
        values.setflags(write=False)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "rotational", rotational)
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(self, "header", MappingProxyType(dict(self.header)))
        object.__setattr__(self, "header_lines", MappingProxyType(dict(self.header_lines)))
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    @property
    def n_rows(self) -> int:
        """Number of rows N."""
        return int(self.time.shape[0])

    @property
    def rate(self) -> float:
        """Sampling rate from the median time step [Hz]; NaN with fewer than two rows."""
        if self.n_rows < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.time)))

    def column(self, name: str) -> FloatArray:
        """(N,) values of one column (rotational ones [rad]).

        Raises:
            DataFormatError: The column is absent; the message lists those available.
        """
        if name not in self.names:
            raise DataFormatError(
                self.source, f"no column {name!r}; available: {', '.join(self.names)}"
            )
        return self.values[:, self.names.index(name)]

    def values_deg(self) -> FloatArray:
        """(N, K) values with the rotational columns in degrees, the others unchanged."""
        out = self.values.copy()
        cols = np.array(self.rotational, dtype=bool)
        out[:, cols] = np.degrees(out[:, cols])
        return out


def make_angle_table(
    time: ArrayLike,
    names: Sequence[str],
    values: ArrayLike,
    *,
    in_degrees: bool | None,
    source: PathLike,
    header: Mapping[str, str] | None = None,
    notes: Sequence[str] = (),
    header_lines: Mapping[str, int] | None = None,
) -> AngleTable:
    """Build a table from values as written: rotational columns converted to [rad] if degrees."""
    rotational = tuple(is_rotational(n) for n in names)
    out = np.array(values, dtype=np.float64)
    if in_degrees and out.ndim == 2 and out.shape[1] == len(rotational):
        cols = np.array(rotational, dtype=bool)
        out[:, cols] = np.radians(out[:, cols])
    return AngleTable(
        time=np.asarray(time, dtype=np.float64),
        names=tuple(names),
        values=out,
        in_degrees=in_degrees,
        header=dict(header or {}),
        source=str(source),
        rotational=rotational,
        notes=tuple(notes),
        header_lines=dict(header_lines or {}),
    )
