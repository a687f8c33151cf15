"""Sub-commands of the ``slipplan`` CLI, one module each (see :mod:`slipplan.cli`)."""
