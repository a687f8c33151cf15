"""From a plan to joint angles: gait targets, swing trajectories and their timing, leg reach,
the whole-body IK (:mod:`slipplan.motion.ik` runs the placo problem of
:mod:`slipplan.motion.ik_problem`, which with :mod:`slipplan.motion.ik_walk` is the only module
that imports placo; :mod:`slipplan.motion.ik_errors` measures its tracking errors), the joint
trajectory it returns, the placo walk baseline and the hand-made walks.
"""
