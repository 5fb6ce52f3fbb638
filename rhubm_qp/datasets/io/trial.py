"""The marker trial every reader returns, and the one constructor the readers share."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rhubm_qp.exceptions import DataFormatError, MissingMarkerError

from ._text import PathLike
from .units import check_expected_units, check_plausible_units, metres_per_unit

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


def _frozen(array: NDArray[Any], dtype: Any) -> NDArray[Any]:
    """Read-only array of ``dtype``; ``array`` must already be the trial's own copy."""
    out = array.astype(dtype, copy=False)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class MarkerTrial:
    """Marker trajectories of one trial, in metres.

    Arrays are read-only copies. Where ``gaps`` is True the position is NaN, and where a
    position is not finite ``gaps`` is True (the constructor enforces both).

    Attributes:
        positions: (N, M, 3) marker positions in the lab frame of the file [m].
        names: M marker names without the subject prefix (``"RSHO1"`` for ``"ADL003:RSHO1"``).
        rate: Sampling rate [Hz].
        units: Length unit the file declares (``"mm"``), before the conversion to metres.
        gaps: (N, M) True where the marker is missing.
        frames: (N,) frame numbers as written in the file (C3D: 1-based from the header).
        time: (N,) time [s]; frame 1 of the capture is t = 0 (TRC: its Time column).
        source: The file read.
        prefixes: M subject prefixes as read (``"ADL003"``; ``""`` when a name has none).
        metadata: Header fields as read, as strings (e.g. a TRC's declared ``NumFrames``).
    """

    positions: FloatArray
    names: tuple[str, ...]
    rate: float
    units: str
    gaps: BoolArray
    frames: IntArray
    time: FloatArray
    source: str
    prefixes: tuple[str, ...] = ()
    metadata: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        src = self.source
        positions = np.array(self.positions, dtype=np.float64)
        if positions.ndim != 3 or positions.shape[2] != 3:
            raise DataFormatError(src, f"positions must be (N, M, 3), got {positions.shape}")
        n, m = positions.shape[:2]
        names = tuple(str(name) for name in self.names)
        prefixes = tuple(self.prefixes) if self.prefixes else ("",) * m
        gaps = np.array(self.gaps, dtype=bool)
        frames = np.array(self.frames)  # copies: the trial never aliases the caller's arrays
        time = np.array(self.time, dtype=np.float64)
        problems = [
            f"{label} has shape {got}, expected {want}"
            for label, got, want in (
                ("names", (len(names),), (m,)),
                ("prefixes", (len(prefixes),), (m,)),
                ("gaps", gaps.shape, (n, m)),
                ("frames", frames.shape, (n,)),
                ("time", time.shape, (n,)),
            )
            if got != want
        ]
        if problems:
            raise DataFormatError(src, "; ".join(problems))
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise DataFormatError(src, f"duplicate marker names {duplicates}")
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise DataFormatError(src, f"rate must be a positive number [Hz], got {self.rate}")
        gaps |= ~np.isfinite(positions).all(axis=-1)
        positions[gaps] = np.nan
        set_ = object.__setattr__
        set_(self, "positions", _frozen(positions, np.float64))
        set_(self, "gaps", _frozen(gaps, bool))
        set_(self, "frames", _frozen(frames, np.int64))
        set_(self, "time", _frozen(time, np.float64))
        set_(self, "names", names)
        set_(self, "prefixes", prefixes)
        set_(self, "rate", float(self.rate))
        set_(self, "source", str(src))
        set_(self, "metadata", MappingProxyType(dict(self.metadata)))

    @property
    def n_frames(self) -> int:
        """Number of frames N."""
        return int(self.positions.shape[0])

    @property
    def n_markers(self) -> int:
        """Number of markers M."""
        return int(self.positions.shape[1])

    @property
    def subject_prefix(self) -> str | None:
        """The subject prefix shared by every marker (``"ADL003"``), or None if not unique."""
        unique = set(self.prefixes)
        return unique.pop() if len(unique) == 1 and "" not in unique else None

    @property
    def full_names(self) -> tuple[str, ...]:
        """Marker names as written in the file, prefix included (``"ADL003:RSHO1"``)."""
        return tuple(f"{p}:{n}" if p else n for p, n in zip(self.prefixes, self.names, strict=True))

    def index(self, name: str) -> int:
        """Column of a marker, by short name or by full (prefixed) name.

        Raises:
            MissingMarkerError: The marker is not in the trial.
        """
        for names in (self.names, self.full_names):
            if name in names:
                return names.index(name)
        raise self._missing([name])

    def marker(self, name: str) -> FloatArray:
        """(N, 3) trajectory of one marker [m], NaN in its gaps.

        Raises:
            MissingMarkerError: Naming the file, the marker and the markers available.
        """
        return self.positions[:, self.index(name), :]

    def require(self, names: Iterable[str]) -> None:
        """Check that every marker in ``names`` is in the trial.

        Raises:
            MissingMarkerError: Listing all the missing markers at once and those available.
        """
        known = set(self.names) | set(self.full_names)
        missing = [name for name in names if name not in known]
        if missing:
            raise self._missing(missing)

    def _missing(self, missing: Sequence[str]) -> MissingMarkerError:
        return MissingMarkerError(
            self.source,
            f"marker(s) {', '.join(missing)} not in the trial; "
            f"available ({self.n_markers}): {', '.join(self.names)}",
        )

    def select(self, names: Sequence[str]) -> MarkerTrial:
        """A trial with only the markers ``names``, in that order.

        Raises:
            MissingMarkerError: A marker is not in the trial.
        """
        self.require(names)
        cols = [self.index(name) for name in names]
        return self._replace(cols=cols)

    def subset(self, frames: slice | ArrayLike) -> MarkerTrial:
        """A trial with only some frames.

        Args:
            frames: Frame numbers as in :attr:`frames` (e.g. ``range(100, 201)``), or a
                boolean mask of length N, or a ``slice`` of row positions.

        Raises:
            DataFormatError: A frame number is not in the trial, or the mask has a wrong length.
        """
        if isinstance(frames, slice):
            return self._replace(rows=np.arange(self.n_frames)[frames])
        wanted = np.asarray(frames)
        if wanted.dtype == bool:
            if wanted.shape != (self.n_frames,):
                raise DataFormatError(
                    self.source, f"frame mask has shape {wanted.shape}, expected ({self.n_frames},)"
                )
            return self._replace(rows=np.flatnonzero(wanted))
        wanted = wanted.reshape(-1)
        lookup = {int(f): i for i, f in enumerate(self.frames)}
        absent = [int(f) for f in wanted if int(f) not in lookup]
        if absent:
            span = f"{self.frames[0]}..{self.frames[-1]}" if self.n_frames else "none"
            raise DataFormatError(
                self.source, f"frames {absent[:10]} not in the trial (frames {span})"
            )
        return self._replace(rows=np.array([lookup[int(f)] for f in wanted], dtype=int))

    def _replace(self, rows: Any = None, cols: Any = None) -> MarkerTrial:
        r = slice(None) if rows is None else rows
        c = list(range(self.n_markers)) if cols is None else list(cols)
        return MarkerTrial(
            positions=self.positions[r][:, c],
            names=tuple(self.names[i] for i in c),
            rate=self.rate,
            units=self.units,
            gaps=self.gaps[r][:, c],
            frames=self.frames[r],
            time=self.time[r],
            source=self.source,
            prefixes=tuple(self.prefixes[i] for i in c),
            metadata=self.metadata,
        )


def split_prefixes(full_names: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Split ``"ADL003:RSHO1"`` into name ``"RSHO1"`` and prefix ``"ADL003"``.

    A name that would collide with another once stripped keeps its prefix (two subjects in one
    C3D may both carry ``"RSHO1"``).

    Returns:
        (names, prefixes), prefixes being ``""`` where nothing was stripped.
    """
    split = [n.rpartition(":") for n in full_names]
    short = [s[2] for s in split]
    names, prefixes = [], []
    for full, (prefix, _, name) in zip(full_names, split, strict=True):
        if prefix and short.count(name) == 1:
            names.append(name)
            prefixes.append(prefix)
        else:
            names.append(full)
            prefixes.append("")
    return tuple(names), tuple(prefixes)


def make_trial(
    positions: FloatArray,
    full_names: Sequence[str],
    *,
    rate: float,
    units: str,
    frames: ArrayLike,
    time: ArrayLike,
    source: PathLike,
    metadata: Mapping[str, str] | None = None,
    gaps: BoolArray | None = None,
    expected_units: str | None = None,
    check_units: bool = True,
) -> MarkerTrial:
    """Build a trial from positions in the file's unit: convert to metres, check, strip prefixes.

    Args:
        positions: (N, M, 3) positions in ``units``; NaN for gaps (an infinite coordinate
            makes its sample a gap too, with a line in ``metadata["repairs"]``).
        full_names: M marker names as written (prefixes included).
        rate: Sampling rate [Hz].
        units: Declared length unit.
        frames: (N,) frame numbers.
        time: (N,) time [s].
        source: The file.
        metadata: Header fields to keep.
        gaps: (N, M) extra gap mask (e.g. negative C3D residuals); NaN positions are gaps anyway.
        expected_units: If given, the unit the caller expects the file to declare.
        check_units: Run :func:`~rhubm_qp.datasets.io.units.check_plausible_units`.

    Raises:
        UnitError: Unknown unit, not the expected one, or implausible values for it.
    """
    check_expected_units(units, expected_units, source)
    positions_m = np.asarray(positions, dtype=np.float64) * metres_per_unit(units, source)
    if gaps is not None:
        positions_m[np.asarray(gaps, dtype=bool)] = np.nan
    infinite = np.isinf(positions_m)
    if infinite.any():  # an "inf" cell is no position: a gap, said in the repairs
        samples = int(np.any(infinite, axis=-1).sum())
        positions_m[np.any(infinite, axis=-1)] = np.nan
        metadata = dict(metadata or {})
        line = f"{samples} marker samples with an infinite coordinate in the file read as gaps"
        metadata["repairs"] = "\n".join(r for r in (metadata.get("repairs", ""), line) if r)
    names, prefixes = split_prefixes([n.strip() for n in full_names])
    if check_units:
        check_plausible_units(positions_m, units, source, names)
    return MarkerTrial(
        positions=positions_m,
        names=names,
        rate=rate,
        units=units,
        gaps=np.asarray(~np.isfinite(positions_m).all(axis=-1), dtype=np.bool_),
        frames=np.asarray(frames),
        time=np.asarray(time, dtype=np.float64),
        source=str(source),
        prefixes=prefixes,
        metadata=dict(metadata or {}),
    )
