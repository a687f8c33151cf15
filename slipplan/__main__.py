"""``python -m slipplan``: the command line."""

from slipplan.cli import entry_point

if __name__ == "__main__":
    entry_point()
