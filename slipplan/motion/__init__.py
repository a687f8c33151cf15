"""From a plan to joint angles: gait targets, swing trajectories and their timing, leg reach,
the placo IK (:mod:`.ik`, the only module that imports placo), the joint trajectory it
returns, the placo walk baseline and the hand-made walks.
"""
