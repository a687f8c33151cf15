"""Checking joint angles against slipping and tipping: forward kinematics of a joint trajectory
placed in the world, the ground wrench the motion needs and its distribution over the soles,
and :func:`~slipplan.verification.verify.verify`."""
