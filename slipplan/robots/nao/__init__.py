"""NAO H25 V5.0: documented parameters (:mod:`.params`) and URDF generator (:mod:`.generate`)."""
