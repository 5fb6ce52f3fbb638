"""The chain's joints and the DH frames of its landmarks and segments, written once.

Every other module imports these facts from here (the model, the joint ranges, the
conventions, the kinematics, the weights, the tasks and limits, the data sets).

Joints in chain order (:data:`JOINT_NAMES`; their zeros, signs and axes are in the docstring of
:mod:`rhubm_qp.body.model`). DH frame ``i`` (0..10) is the frame after joint ``i`` (frame 0 the
chain's base), so joint ``j`` (0-based) moves the frames ``j + 1 .. 10``: a point fixed to frame
``i`` is moved by the joints ``0 .. i - 1``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

#: Joint names in chain order (the order of ``q``).
JOINT_NAMES: tuple[str, ...] = (
    "torso_lateral_flexion",
    "torso_flexion",
    "torso_rotation",
    "shoulder_horizontal_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
)
#: Number of joints (the length of ``q``).
NUM_JOINTS = len(JOINT_NAMES)
#: Index in ``q`` of each joint, by name.
JOINT_INDEX: Mapping[str, int] = MappingProxyType({name: i for i, name in enumerate(JOINT_NAMES)})

#: DH frame (0..10) whose origin is each joint centre (the hand, the palm centre, is the tool
#: frame beyond frame 10: ``model.transform_10_to_hand``).
LANDMARK_FRAME: Mapping[str, int] = MappingProxyType({"shoulder": 4, "elbow": 6, "wrist": 8})
#: DH frame (0..10) fixed to each segment (its anatomical frame up to a constant rotation).
SEGMENT_FRAME: Mapping[str, int] = MappingProxyType(
    {"torso": 3, "humerus": 6, "ulna": 7, "forearm": 8, "hand": 10}
)

__all__ = ["JOINT_INDEX", "JOINT_NAMES", "LANDMARK_FRAME", "NUM_JOINTS", "SEGMENT_FRAME"]
