"""Project exceptions.

Every error the package raises on purpose is a :class:`RhubmError`, so a caller can catch
the whole family with one ``except``. Messages say what was expected, what came, and the
valid options.
"""

from __future__ import annotations

from typing import Any


class RhubmError(Exception):
    """Base class of every rhubm-qp error."""


class RhubmWarning(UserWarning):
    """Base class of every rhubm-qp warning: something was estimated, repaired or replaced and
    the result should be read knowing it (an evaluation lists them per trial in its summary)."""


class DataWarning(RhubmWarning):
    """A file was read with a repair (duplicated or out-of-order rows, missing frames inserted as
    gaps), or a value was estimated because the data lack it."""


class InvalidSubjectError(RhubmError, ValueError):
    """A body measurement is missing, not finite, non-positive or inconsistent."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class InvalidConfigurationError(RhubmError, ValueError):
    """A joint configuration has the wrong shape, is not finite or looks like degrees."""


class JointLimitError(RhubmError, ValueError):
    """Joint limits are inconsistent (lower >= upper) or a posture lies outside them."""


class ConventionError(RhubmError, ValueError):
    """An angle set cannot be converted (unknown coordinate name, wrong shape)."""


class DataFormatError(RhubmError, ValueError):
    """A file cannot be read as the format it claims to be.

    Attributes:
        path: The file.
        line: 1-based line number where the problem was found, or None.
    """

    def __init__(self, path: Any, message: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        where = f"{self.path}" + (f", line {line}" if line is not None else "")
        super().__init__(f"{where}: {message}")


class MarkerSetError(DataFormatError):
    """A marker-set file (TOML) is not a valid marker set: the message names the file, the key
    and what was expected (:mod:`rhubm_qp.datasets.mocap.markersets`)."""


class MissingMarkerError(DataFormatError):
    """Markers the caller needs are absent from a trial."""


class UnitError(DataFormatError):
    """Values are inconsistent with their declared units (e.g. millimetres declared as metres)."""


class MissingStaticTrialError(DataFormatError):
    """A participant's folder has no ``<PID>_static.csv(.gz)``."""


class DatasetError(RhubmError, LookupError):
    """A participant, task or trial asked for is not in the dataset."""


class FitError(RhubmError, ValueError):
    """The model fit to measured motion cannot start: wrong shapes, or no frame with a measured
    humerus (:func:`rhubm_qp.datasets.mocap.fit_model`)."""


class CriterionError(RhubmError, ValueError):
    """A performance criterion is unknown or gets an invalid context."""


class ScheduleError(RhubmError, ValueError):
    """A phase schedule file is malformed."""


class PhaseNotPlacedError(ScheduleError):
    """A phase-segmentation rule cannot place a boundary on a trial (the segmentation then
    falls back to fractions of the trial, flagged; :mod:`rhubm_qp.ik.phases.segmentation`)."""


class AnalysisError(RhubmError, ValueError):
    """An analysis (:mod:`rhubm_qp.evaluate.analysis`) gets input it cannot use, e.g. curves on
    which the SPM paired t-test cannot run."""


class TrackingError(RhubmError, RuntimeError):
    """Tracking cannot start (bad trajectory, bad start pose)."""


class MethodError(TrackingError, ValueError):
    """A step method is unknown, cannot be imported, or gets an unknown or invalid option.

    Raised before any step (by :func:`rhubm_qp.ik.get_method`, and so up front by
    :func:`rhubm_qp.track`, :func:`rhubm_qp.evaluate.evaluate` and the CLI).

    Attributes:
        method: The method's name or ``module:recipe`` text, or None where not known yet.
        option: The option at fault, or None.
        expected: What the option should have been (``"a number >= 0"``, ...), or None.
    """

    def __init__(
        self,
        message: str,
        *,
        method: str | None = None,
        option: str | None = None,
        expected: str | None = None,
    ) -> None:
        self.method = method
        self.option = option
        self.expected = expected
        self.detail = message
        where = f"method {method!r}: " if method is not None else ""
        super().__init__(where + message)

    def for_method(self, method: str) -> MethodError:
        """The same error naming ``method`` (if it does not already)."""
        if self.method is not None:
            return self
        return MethodError(self.detail, method=method, option=self.option, expected=self.expected)


class QPError(RhubmError, RuntimeError):
    """A quadratic program could not be solved.

    Attributes:
        problem: The problem that failed, for inspection.
    """

    def __init__(self, message: str, problem: Any = None) -> None:
        self.problem = problem
        super().__init__(message)


class TaskDefinitionError(QPError, ValueError):
    """A QP task or limit gets invalid arguments (a weight, gain, margin, cost, bound or target).

    A :class:`QPError`, so that code catching ``QPError`` for a bad task keeps working; solver
    failures stay plain :class:`QPError`.
    """


class CacheEntryError(RhubmError):
    """Why an entry of the measured-trial cache is not used (:mod:`rhubm_qp.datasets.trial_cache`):
    raised and caught there, the entry then counts as absent and a note says why."""


class TermShapeError(TaskDefinitionError):
    """A task or limit (yours, typically) returned arrays of the wrong shape: its error and
    Jacobian disagree, a Jacobian is not (k, 10), ``G`` and ``h`` of a constraint disagree.
    Checked once per term at its first step (:func:`rhubm_qp.ik.build_ik`); the message names
    the class, the method and the shapes expected. The tracker does not turn it into flagged
    frames: the whole track stops, since no step of that term can be right.
    """


class ClusterTrackingError(DataFormatError):
    """A movement trial's marker cluster is never tracked where the measurement needs it.

    Attributes:
        path: The movement trial's file.
        cluster: The segment whose cluster is at fault (``"thorax"``, ``"humerus"``, ...).
    """

    def __init__(self, path: Any, cluster: str, message: str) -> None:
        self.cluster = cluster
        super().__init__(path, message)


class PriorError(RhubmError, ValueError):
    """A posture prior gets input it cannot use (bad hand poses, an unknown task, too little
    training data) or a prior file is not one (:mod:`rhubm_qp.prior`).

    Attributes:
        path: The prior file, when the error is about one, else None.
    """

    def __init__(self, message: str, path: Any = None) -> None:
        self.path = None if path is None else str(path)
        super().__init__(f"{self.path}: {message}" if path is not None else message)


class UnreachableHandError(RhubmError, ValueError):
    """A hand path is beyond the arm's reach for the person's lengths (``rhubm-qp predict``).

    Attributes:
        frame: 0-based index of the first frame out of reach.
        time: Its time [s].
        excess: How far it is out of reach [m].
        count: Frames out of reach.
    """

    def __init__(self, frame: int, time: float, excess: float, count: int, message: str) -> None:
        self.frame = int(frame)
        self.time = float(time)
        self.excess = float(excess)
        self.count = int(count)
        super().__init__(message)
