"""A synthetic data set in which every person carries a signature only they have (test-only;
nothing here is in the package), and a test-only method that predicts the prior's posture.

Everyone moves the torso and the shoulder along smooth paths (so the hand poses vary and span
the same region). The other joints are held at the constants :data:`C_DEG` by everyone, except
that each person holds one joint of their own away from it: :data:`SIGNATURE` (person -> joint,
offset). Person ``S1``'s elbow is 25 deg more flexed than anyone else's, and so on.

A regressor or table trained on people who all hold joint ``j`` at ``C_DEG[j]`` sees a constant
target column and predicts exactly that constant for *any* hand pose (ridge coefficients of a
centred constant column are zero; every neighbour of a lookup holds the constant). So a prior,
a lookup table or an out-of-fold prior that never saw person ``k`` predicts
``C_DEG[j_k]`` on ``k``'s frames, to rounding, and its error on that joint is the signature
itself; one that saw ``k`` (any of ``k``'s frames) predicts part of the signature. The same
holds for the frames the marker pipeline flagged: :data:`FLAGGED` gives one trial frames that
carry a signature of their own (``valid`` False there), which nothing may learn.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rhubm_qp.body.model import JOINT_NAMES, UpperBodyModel
from rhubm_qp.body.subject import Subject
from rhubm_qp.datasets.io import write_mot

RATE_HZ = 100.0
N_FRAMES = 80
#: The people and their (height [m], mass [kg]).
PEOPLE = {"S1": (1.60, 55.0), "S2": (1.72, 68.0), "S3": (1.84, 82.0)}
#: The held joints' common value [deg] (joints 6-9; joints 0-5 move). Multiples of 0.1 deg,
#: the lookup table's quantum, so that the table stores them exactly.
C_DEG = {6: 60.0, 7: 40.0, 8: 10.0, 9: 5.0}
#: person -> (joint, offset [deg]) held on every frame of every trial of that person.
SIGNATURE = {"S1": (6, 25.0), "S2": (8, 20.0), "S3": (9, -15.0)}
#: (person, trial) -> (flagged frames, joint, offset [deg]) held on those frames only.
FLAGGED = {("S2", 1): (range(20, 40), 7, 30.0)}
TASK = "reach"
TRIALS = (1, 2)

_BASE = np.array([3.0, -2.0, 4.0, 35.0, 40.0, -20.0])  # joints 0-5 [deg]
_AMP = np.array([6.0, 5.0, 8.0, 30.0, 25.0, 20.0])


def model_of(person: str) -> UpperBodyModel:
    height, mass = PEOPLE[person]
    return UpperBodyModel(Subject(height=height, mass=mass, name=person))


def time_of(n: int = N_FRAMES) -> np.ndarray:
    return np.arange(n) / RATE_HZ


def posture_deg(person: str, number: int, flagged: bool = True) -> np.ndarray:
    """The person's measured angles [deg] (N, 10) in trial ``number`` (module docstring); with
    ``flagged`` the :data:`FLAGGED` frames carry their own signature."""
    t = time_of()[:, None]
    phase = 0.7 * number + 0.3 * list(PEOPLE).index(person) + np.arange(6)
    q = np.zeros((N_FRAMES, 10))
    q[:, :6] = _BASE + _AMP * np.sin(2.0 * np.pi * t / (N_FRAMES / RATE_HZ) + phase)
    for j, value in C_DEG.items():
        q[:, j] = value
    joint, offset = SIGNATURE[person]
    q[:, joint] += offset
    if flagged and (person, number) in FLAGGED:
        frames, j, extra = FLAGGED[(person, number)]
        q[list(frames), j] += extra
    return q


def valid_of(person: str, number: int) -> np.ndarray:
    ok = np.ones(N_FRAMES, bool)
    if (person, number) in FLAGGED:
        ok[list(FLAGGED[(person, number)][0])] = False
    return ok


def training_trials(people: Any = None) -> list[Any]:
    """:class:`~rhubm_qp.prior.TrainingTrial` s of ``people`` (default all), both trials each,
    flagged frames marked ``valid`` False."""
    from rhubm_qp.prior import TrainingTrial

    out = []
    for person in PEOPLE if people is None else people:
        model = model_of(person)
        for number in TRIALS:
            out.append(
                TrainingTrial(
                    person,
                    model,
                    np.deg2rad(posture_deg(person, number)),
                    TASK,
                    valid_of(person, number),
                    time_of(),
                    "R",
                    number,
                )
            )
    return out


def write_folder(folder: Path) -> Path:
    """The ``.mot`` folder of the data set (right arm; no flagged frames: a ``.mot`` flags a
    frame by a NaN row, which carries no signature) with its ``subjects.csv``."""
    folder.mkdir(parents=True)
    lines = ["participant,height,mass"] + [f"{p},{h},{m}" for p, (h, m) in PEOPLE.items()]
    (folder / "subjects.csv").write_text("\n".join(lines) + "\n")
    for person in PEOPLE:
        for number in TRIALS:
            q = np.deg2rad(posture_deg(person, number, flagged=False))
            write_mot(folder / f"{person}_{TASK}_{number}.mot", time_of(), q, list(JOINT_NAMES))
    return folder


# ------------------------------------------------------------------- a test-only method
class PriorPosture:
    """The prior's posture for each hand pose, no IK (a method without steps, as ``lookup``).

    It does not declare ``training_participants``: the value checks of the leak tests must
    fail on their own, not only through the evaluation's leak guards."""

    name = "prior_posture"
    uses_criterion = False
    hard_limits = False

    def __init__(self, prior: Any) -> None:
        self.prior = prior

    def step(self, model: Any, q: Any, error6: Any, state: Any) -> Any:
        raise AssertionError("prior_posture predicts postures directly")

    def predict_trajectory(
        self, model: Any, hand: Any, q0: Any, tol_p: float, tol_r: float, **_: Any
    ) -> Any:
        from rhubm_qp.ik.result import TrackResult
        from rhubm_qp.ik.state import Status

        n = hand.shape[0]
        q = self.prior.predict(model, hand).q
        return TrackResult(
            q=q,
            converged=np.ones(n, bool),
            position_error=np.zeros(n),
            angle_error=np.zeros(n),
            iterations=np.zeros(n, dtype=np.int64),
            weights=np.full((n, 3, 10), np.nan),
            flags=np.zeros(n, bool),
            damped=np.zeros(n, bool),
            outside_limits=np.zeros(n, bool),
            status=(Status.OK,) * n,
            phase=(None,) * n,
            criterion=(None,) * n,
            method=self.name,
            schedule=None,
            start_violations=(),
            messages=(),
            errors=("",) * n,
        )


def prior_posture(prior: str = "") -> PriorPosture:
    """The recipe ``signatures:prior_posture:prior=FILE``."""
    from rhubm_qp.prior import load_prior

    return PriorPosture(load_prior(prior))
