"""Known answers for the report tests (importable by every test; nothing here is in the
package): a test-only IK method whose output is known frame by frame, and a ``.mot``-folder
data set built for it, with every RMS in closed form.

:class:`OffsetStep` (the recipe ``known_answers:offset``) moves every joint by a fixed
``offset`` [rad] on its first step and never again. On a measured trajectory that holds a
posture ``A`` up to a frame ``K`` and ``A + jump`` from ``K`` on (a step in the hand's path),
the tracker starts at the measured first reliable frame and converges there without a step; the
hand's jump at ``K`` calls the method, which lands at ``A + offset`` and stays there (the hand
then never converges; frames a method does not converge on stay in the RMS). So the method's
angles are known frame by frame::

    q_method[k] = A              for start <= k < K
    q_method[k] = A + offset     for k >= K

and its error against the measured angles is 0 before ``K`` and ``offset - jump`` from ``K``
on. :data:`TRIALS` holds gaps (NaN rows, flagged) at the start, in the middle and at the end
of trials, and one trial with too few reliable frames (left out of the means);
:data:`OFFSETS` the methods, under the labels of the package's methods (the summary asks
"does wln_cwm beat ln?" of whatever carries those labels). :func:`expected_rms` is the closed
form of every RMS.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rhubm_qp.body.model import JOINT_NAMES
from rhubm_qp.datasets.io import write_mot
from rhubm_qp.evaluate import MethodSpec
from rhubm_qp.ik import StepResult


class OffsetStep:
    """First step: ``dq = offset``; every later step: ``dq = 0`` (module docstring)."""

    name = "offset"
    uses_criterion = False
    hard_limits = False

    def __init__(self, offset: np.ndarray) -> None:
        self.offset = np.asarray(offset, dtype=float).reshape(10)

    def step(self, model, q, error6, state):
        first = state.q_prev is None  # None until the tracker's first step of a trajectory
        return StepResult(self.offset.copy() if first else np.zeros(10))


def offset(degrees: str = "0,0,0,0,0,0,0,0,0,0") -> OffsetStep:
    """The recipe: ``degrees`` is the offset of the ten joints [deg], comma-separated."""
    values = np.array([float(v) for v in degrees.split(",")])
    return OffsetStep(np.deg2rad(values))


def as_option(offset_deg: np.ndarray) -> str:
    """The ``degrees`` option of :func:`offset` for an offset (10,) [deg]."""
    return ",".join(repr(float(v)) for v in offset_deg)


N, K = 40, 10  # frames per trial; the hand's jump
A_DEG = np.array([5.0, 10.0, 5.0, 40.0, 50.0, -20.0, 60.0, 40.0, 10.0, 5.0])
SUBJECTS = {"P01": (1.75, 70.0), "P02": (1.62, 58.0)}
#: (participant, task, trial) -> (the jump at K [deg] per joint, the flagged (NaN) frames)
TRIALS: dict[tuple[str, str, int], tuple[list[float], list[int]]] = {
    ("P01", "reach", 1): ([1, 2, -1, 3, 2, -2, 4, -3, 2, 1], []),
    ("P01", "reach", 2): ([2, -1, 1, -2, 3, 1, -4, 2, 1, -1], list(range(20, 25))),  # middle
    ("P02", "reach", 1): ([5, 8, 6, 7, 9, 11, 8, 7, 10, 9], [0, 1, 2, 37, 38, 39]),  # ends
    ("P02", "reach", 2): ([-8] * 10, list(range(12, 22))),  # 30 of 40 reliable: left out
    ("P01", "lift", 1): ([2, 1, 1, 2, 2, 1, 3, 2, 1, 1], []),  # a task with one trial
}
LEFT_OUT = ("P02", "reach", 2)
#: label -> the method's offset [deg] per joint
OFFSETS: dict[str, np.ndarray] = {
    "ln": np.array([6.0, 9, 7, 8, 10, 12, 9, 8, 11, 10]),
    "wln": np.array([7.0, 9, 8, 9, 11, 12, 10, 7, 11, 11]),
    "wln_cwm": np.array([3.0, 2, 4, 5, 6, 13, 7, 9, 4, 6]),
}
OFFSETS["qp_cwm"] = OFFSETS["wln_cwm"] + np.array([0, 0, 0, 0, 0, 0, 0.01, 0, 0, 0])  # a tie


def measured_of(jump: list[float], gaps: list[int]) -> np.ndarray:
    """The measured angles [deg] (N, 10) of a trial with this jump and these flagged frames."""
    q = np.tile(A_DEG, (N, 1))
    q[K:] += np.array(jump, float)
    q[gaps] = np.nan
    return q


def reliable(gaps: list[int]) -> np.ndarray:
    """(N,) True on the reliable frames of a trial with these flagged frames."""
    ok = np.ones(N, bool)
    ok[gaps] = False
    return ok


def rms_of(jump: list[float], gaps: list[int], label: str) -> np.ndarray:
    """RMS per joint [deg] in closed form: the error is ``offset - jump`` on the reliable frames
    from K on and 0 on those before (the method starts at the first reliable frame)."""
    ok = reliable(gaps)
    share = np.count_nonzero(ok[K:]) / np.count_nonzero(ok)
    return np.abs(OFFSETS[label] - np.array(jump, float)) * np.sqrt(share)


def measured_deg(key: tuple[str, str, int]) -> np.ndarray:
    """The measured angles [deg] (N, 10) of a trial, NaN on its flagged frames."""
    return measured_of(*TRIALS[key])


def valid(key: tuple[str, str, int]) -> np.ndarray:
    return reliable(TRIALS[key][1])


def expected_rms(key: tuple[str, str, int], label: str) -> np.ndarray:
    """:func:`rms_of` of a trial of :data:`TRIALS`."""
    return rms_of(*TRIALS[key], label)


def method_deg(key: tuple[str, str, int], label: str) -> np.ndarray:
    """The method's angles [deg] (N, 10): NaN before the first reliable frame, A until K,
    A + offset from K on."""
    start = int(np.argmax(valid(key)))
    q = np.full((N, 10), np.nan)
    q[start:K] = A_DEG
    q[K:] = A_DEG + OFFSETS[label]
    return q


def included(key: tuple[str, str, int]) -> bool:
    return key != LEFT_OUT


def task_keys(task: str) -> list[tuple[str, str, int]]:
    return [k for k in TRIALS if k[1] == task and included(k)]


def sample_std(values: np.ndarray) -> np.ndarray:
    """Sample standard deviation over axis 0 (divisor n - 1), written out."""
    mean = values.sum(axis=0) / values.shape[0]
    return np.sqrt(((values - mean) ** 2).sum(axis=0) / (values.shape[0] - 1))


def write_dataset(
    folder: Path, left: dict[tuple[str, str, int], tuple[list[float], list[int]]] | None = None
) -> Path:
    """The ``.mot`` folder of :data:`TRIALS` (right arm, no side in the names), and of ``left``
    (``<participant>_<task>_<n>_L.mot``) if given, with ``subjects.csv``."""
    folder.mkdir(parents=True)
    lines = ["participant,height,mass"] + [f"{p},{h},{m}" for p, (h, m) in SUBJECTS.items()]
    (folder / "subjects.csv").write_text("\n".join(lines) + "\n")
    for suffix, trials in (("", TRIALS), ("_L", left or {})):
        for key, (jump, gaps) in trials.items():
            name = "{}_{}_{}".format(*key) + suffix + ".mot"
            q = np.deg2rad(measured_of(jump, gaps))
            write_mot(folder / name, np.arange(N) / 100.0, q, list(JOINT_NAMES))
    return folder


def table_rows(text: str, heading: str) -> dict[str, list[str]]:
    """The Markdown table after ``heading`` in ``text``: first cell -> the other cells."""
    lines = text.split(heading, 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| joint |"))
    rows = {}
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    return rows


def specs() -> list[MethodSpec]:
    return [
        MethodSpec(label, "known_answers:offset", (("degrees", as_option(offset)),))
        for label, offset in OFFSETS.items()
    ]
