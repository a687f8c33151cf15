"""Checking joint angles against slipping: forward kinematics of a joint trajectory and
:func:`~slipplan.verification.verify.verify` (the models), and
:func:`~slipplan.verification.simulate.simulate` (the physics: a MuJoCo replay)."""
