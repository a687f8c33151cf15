"""Verification: checking NAO joint trajectories against slipping (models and physics)."""
