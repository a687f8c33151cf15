"""The paper's model: contact (eq. 1-6), the leg model (eq. 7-15), the hip regions (Algorithm
1), the safe step, the frictional oscillator and the robot parameters (Table 1).

Each concept is a module of its own; import from them (``slipplan.model.stance``) or use the
curated public API in :mod:`slipplan`.
"""
