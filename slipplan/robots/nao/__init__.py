"""NAO H25 V5.0: documented parameters (:mod:`~slipplan.robots.nao.params`) and URDF generator
(:mod:`~slipplan.robots.nao.generate`)."""
