"""The body: the person and the 10-joint chain, from the chain facts up to the model.

Bottom to top (a module imports only those above it in this list; ``lint-imports`` checks it):

======================  ==================================================================
module                  what it holds
======================  ==================================================================
``joints``              chain facts: joint names, count, the DH frames of the landmarks
``validation``          the input checks of postures, hand poses, weights and options
``rotations``           rotation math (axis-angle, pose errors, Euler angles)
``rajagopal``           the Rajagopal 2016 model's coordinate ranges
``conventions``         the model's q vs OpenSim's Rajagopal coordinates and the MATLAB angles
``adlinfo``             the ADLinfo.xlsx reader behind ``Subject.from_adlinfo``
``subject``             :class:`~rhubm_qp.body.subject.Subject` and its link weights
``subject_from_data``   a Subject from segment lengths measured on a static trial
``joint_ranges``        :class:`~rhubm_qp.body.joint_ranges.JointRanges` (Table 3.8)
``anatomical_ranges``   the human ranges of motion the learned prior's IK keeps
``joint_speeds``        human joint speeds and the speed limits learned from data
``geometry``            :class:`~rhubm_qp.body.geometry.ChainGeometry`: the DH parameters
``inertials``           segment masses, centres of mass and inertias on the chain
``osim_xml``, ``osim``  the OpenSim 4 model of a chain (``model.osim()``)
``mjcf``                the MuJoCo model of a chain (``model.mjcf()``)
``kinematics``          frames, Jacobians and Hessians (batched; one posture)
``model``               :class:`~rhubm_qp.body.model.UpperBodyModel`
``swivel``              posture measures: the swivel angle and the elbow error
======================  ==================================================================

Nothing here imports the criteria, the IK or the data side.
"""
