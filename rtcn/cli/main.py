"""`rtcn` console script: one subcommand per job, each a thin layer over a library function.

Bad input and damaged files raise `RtcnError`, printed here as one line (after its traceback with --verbose), exit 2;
a check's findings (`FindingsError`) exit 1.
"""

import argparse
import sys
import traceback

from rtcn import __version__
from rtcn.cli import adapt, collect, compare, demo, eval, hub, replay, train, validate
from rtcn.cli.flags import Parser
from rtcn.errors import RtcnError

# Command modules, in the order `rtcn --help` lists their commands.
COMMAND_MODULES = (collect, validate, replay, demo, hub, eval, compare, train, adapt)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="rtcn",
        description="Robot-to-robot imitation from video with Time-Contrastive Networks, inside LeRobot.",
    )
    parser.add_argument("--version", action="version", version=f"rtcn {__version__}")
    # Subcommand parsers are Parsers too (argparse makes them of the parent's class).
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except RtcnError as err:
        if args.verbose:
            traceback.print_exception(err)
        print(f"rtcn {args.command}: error: {err}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print(f"rtcn {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
