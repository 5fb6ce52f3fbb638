"""Learned human posture priors: from a hand pose to the posture a person would take.

A prior maps the hand pose relative to the shoulder, scaled by the arm length
(:mod:`rhubm_qp.prior.features`), to the 10 joint angles and the elbow position people take
there, with a ridge regression on Gaussian radial basis functions
(:mod:`rhubm_qp.prior.rbf_ridge`) trained on measured trials
(:func:`train_prior`, hyper-parameters chosen by leave-one-participant-out CV inside the
training data). It is stored in one ``.npz`` file that lists its training participants, the
package version, the feature definition and the hyper-parameters, read without pickle
(:mod:`rhubm_qp.prior.io`).

This subpackage depends on the model and numpy/scipy only, not on the IK: a QP posture task
(in the null space of the hand task) consumes its predictions::

    from rhubm_qp.prior import TrainingTrial, train_prior, load_prior

    prior, cv = train_prior([TrainingTrial(t.participant, t.model, t.q, t.task) for t in trials])
    prior.save("prior.npz")
    q_star, elbow = load_prior("prior.npz").predict(model, hand)   # (N, 10), (N, 3)
    bound = prior.for_model(model); q1, e1 = bound.predict_one(hand[0])   # one frame
"""

from __future__ import annotations

from rhubm_qp.prior.features import FEATURE_DEFINITION, PriorFeatures
from rhubm_qp.prior.io import FORMAT, FORMAT_VERSION
from rhubm_qp.prior.posture_prior import (
    ARM_COLUMNS,
    TARGETS,
    ModelPrior,
    PosturePrior,
    PriorPrediction,
    TrainingTrial,
    load_prior,
    save_prior,
    train_prior,
    training_targets,
)
from rhubm_qp.prior.rbf_ridge import CVResult, RBFRidge, fit_rbf_ridge

__all__ = [
    "ARM_COLUMNS",
    "FEATURE_DEFINITION",
    "FORMAT",
    "FORMAT_VERSION",
    "TARGETS",
    "CVResult",
    "ModelPrior",
    "PosturePrior",
    "PriorFeatures",
    "PriorPrediction",
    "RBFRidge",
    "TrainingTrial",
    "fit_rbf_ridge",
    "load_prior",
    "save_prior",
    "train_prior",
    "training_targets",
]
