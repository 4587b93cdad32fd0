"""``warpcat plot``: pictures of one run (being written)."""


def add_parser(sub) -> None:
    """Register the ``plot`` subcommand on the argparse subparsers ``sub``."""
