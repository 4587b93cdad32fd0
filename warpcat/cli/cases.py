"""``warpcat cases``: list the shipped cases."""
from __future__ import annotations


def cmd_cases(args) -> int:
    import warpcat

    for name in warpcat.shipped_cases():
        print(name)
    return 0


def add_parser(sub) -> None:
    """Register the ``cases`` subcommand on the argparse subparsers ``sub``."""
    c = sub.add_parser("cases", help="list the shipped cases")
    c.set_defaults(func=cmd_cases)
