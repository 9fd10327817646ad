"""Command line: ``python -m study <command>``."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m study", description="Multi-objective design studies of vehicle suspensions."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    rep = commands.add_parser(
        "reproduce", help="evaluate the paper's three configurations and compare with every printed number"
    )
    rep.add_argument("--out", default="reports/reproduction", help="output directory (default: reports/reproduction)")
    rep.add_argument(
        "--arb-convention",
        choices=("paper_lever", "torsion_bar"),
        default="paper_lever",
        help="anti-roll bar convention of the ACS rows of modes.csv and indexes.csv",
    )
    rep.add_argument(
        "--original-reading",
        choices=("adopted_ratios", "appendix2_rod"),
        default="adopted_ratios",
        help="reading of Appendix 2's D_B for the original APR-IHPS",
    )
    conv = commands.add_parser("convergence", help="print every index against grid density and band")
    conv.add_argument("--configuration", choices=("acs", "apr_ihps_original", "apr_ihps_optimized"), default="acs")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command == "reproduce":
        from .reproduce import reproduce

        return reproduce(args.out, arb=args.arb_convention, reading=args.original_reading)
    if args.command == "convergence":
        from .convergence import main as convergence

        return convergence(args.configuration)
    raise AssertionError(args.command)  # argparse restricts the choices


if __name__ == "__main__":
    sys.exit(main())
