"""``warpcat sweep`` (being written)."""


def add_parser(sub) -> None:
    """Register the ``sweep`` subcommand on the argparse subparsers ``sub``."""
