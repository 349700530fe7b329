"""`rtcn` console script: one subcommand per job, each a thin layer over a library function.

Every subcommand module exposes `register(subparsers)`, which adds its parser and sets `func`
(called with the parsed namespace). Bad input raises `RtcnError`, printed here as one line.
"""

import argparse
import importlib
import sys

from rtcn import __version__
from rtcn.errors import RtcnError

# Modules that each add one or more subcommands, in the order `rtcn --help` lists them.
COMMAND_MODULES: list[str] = [
    "rtcn.collect_cli",
    "rtcn.replay_cli",
    "rtcn.demo",
    "rtcn.hub.cli",
    "rtcn.eval.cli",
    "rtcn.policies.tcn.cli",
]


def add_command(
    subparsers: argparse._SubParsersAction, name: str, help: str, description: str
) -> argparse.ArgumentParser:
    """A subcommand parser whose --help shows every flag's default."""
    return subparsers.add_parser(
        name, help=help, description=description, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rtcn",
        description="Robot-to-robot imitation from video with Time-Contrastive Networks, inside LeRobot.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"rtcn {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except RtcnError as err:
        print(f"rtcn {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"rtcn {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
