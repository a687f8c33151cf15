"""From a plan to joint angles: gait targets, swing trajectories and their timing, leg reach,
the placo IK (:mod:`slipplan.motion.ik`, the only module that imports placo), the joint
trajectory it returns, the placo walk baseline and the hand-made walks.
"""
