"""Verification of joint trajectories: placement in the world, the ground wrench the motion
needs, and its distribution over the soles."""
