"""Checking joint angles against slipping: forward kinematics of a joint trajectory and
:func:`~slipplan.verification.verify.verify`."""
