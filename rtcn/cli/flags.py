"""Flag helpers shared by every command: one parser style, one dataset-flag pair, flags from config dataclasses.

A command whose library call takes a config dataclass gets its flags from the dataclass fields (type,
default, required-ness), so a default lives in one place; `config_from_args` builds the config back.
"""

import argparse
import dataclasses
import types
import typing
from pathlib import Path
from typing import Any

from rtcn.errors import RtcnError

# Every command that reads a dataset takes either flag, meaning the same thing (rtcn.data.locate_dataset).
ROOT_HELP = "local dataset folder (from `rtcn collect`); or give --repo-id alone"
REPO_ID_HELP = (
    "dataset repo id USER/NAME; alone, the dataset is downloaded into LeRobot's cache (offline: the cached "
    "copy); with --root, only its label (unset: the one the collection recorded)"
)
OUT_HELP = "output folder"
LEAD_HELP = (
    "frames ahead on the path robot B is commanded, to make up for its controller lag (fractional, linearly "
    "interpolated, the path's end held); unset: each arm's measured lead (rtcn.sim.lead); 0: off"
)

VERBOSE_HELP = (
    "on an error, print its traceback above the one-line message; collect and merge: also the libraries' own "
    "progress bars and logs"
)


class DefaultsHelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every flag's default in --help, but for an unset (None) default: "(default: None)" would be a second,
    empty default beside the one a help text states ("unset: ...")."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        return action.help if action.default is None else super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with every flag's default in --help and a bad flag reported as one line, like every other
    rtcn error: `rtcn COMMAND: error: MESSAGE (see rtcn COMMAND --help)`, exit status 2 (no usage block)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", DefaultsHelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_command(
    subparsers: argparse._SubParsersAction, name: str, help: str, description: str
) -> argparse.ArgumentParser:
    """A subcommand parser (a `Parser`): --help shows every flag's default, a bad flag is one line; with
    `--verbose`, an error's traceback too."""
    parser = subparsers.add_parser(name, help=help, description=description, formatter_class=DefaultsHelpFormatter)
    parser.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    return parser


def add_dataset_flags(parser: argparse.ArgumentParser) -> None:
    """`--root DIR` and/or `--repo-id USER/NAME`, as every dataset-reading command takes them."""
    parser.add_argument("--root", type=Path, default=None, metavar="DIR", help=ROOT_HELP)
    parser.add_argument("--repo-id", default=None, metavar="USER/NAME", help=REPO_ID_HELP)


def add_lead_flag(parser: argparse.ArgumentParser) -> None:
    """`--lead FRAMES`, as every command that replays a path on an arm takes it (unset: the measured lead)."""
    parser.add_argument("--lead", type=float, default=None, metavar="FRAMES", help=LEAD_HELP)


def _flag_type(hint: Any) -> tuple[Any, bool]:
    """(element type, is a list) of a field annotation such as `int`, `Path | None` or `list[str] | None`."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        (hint,) = [arg for arg in typing.get_args(hint) if arg is not type(None)]
    if typing.get_origin(hint) is list:
        return typing.get_args(hint)[0], True
    return hint, False


def field_default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return dataclasses.MISSING


def add_config_flags(
    parser: argparse.ArgumentParser, config_cls: type, helps: dict[str, str], **extra: dict[str, Any]
) -> None:
    """One `--field-name` flag per entry of `helps` (field -> help), typed and defaulted from `config_cls`.

    A field without a default is a required flag; a bool field is a switch; a list field takes one or more
    values. `extra[field]` adds argparse keywords (metavar, choices, nargs) or overrides derived ones.
    """
    fields = {f.name: f for f in dataclasses.fields(config_cls)}
    hints = typing.get_type_hints(config_cls)
    for name, help in helps.items():
        element, is_list = _flag_type(hints[name])
        default = field_default(fields[name])
        kwargs: dict[str, Any] = {"help": help}
        if element is bool:
            kwargs |= {"action": "store_true"}
        else:
            kwargs |= {"type": element}
            if is_list:
                kwargs["nargs"] = "+"
        if default is dataclasses.MISSING:
            kwargs["required"] = True
        else:
            kwargs["default"] = default
        parser.add_argument(f"--{name.replace('_', '-')}", **(kwargs | extra.get(name, {})))


def config_from_args(config_cls: type, args: argparse.Namespace, **values: Any):
    """`config_cls` from the parsed flags named like its fields; `values` set the others (or override)."""
    names = {f.name for f in dataclasses.fields(config_cls)}
    return config_cls(**{k: v for k, v in vars(args).items() if k in names} | values)


def prefixed_overrides(overrides: list[str], prefix: str) -> dict[str, str]:
    """{field: value} of the `--PREFIX.FIELD=VALUE` (or `--PREFIX.FIELD VALUE`) words of a pass-through list."""
    found, words = {}, list(overrides)
    for i, word in enumerate(words):
        if not word.startswith(f"--{prefix}."):
            continue
        key, has_value, value = word[len(prefix) + 3 :].partition("=")
        if not has_value:
            following = words[i + 1] if i + 1 < len(words) else ""
            value = "" if following.startswith("--") else following
        found[key] = value
    return found


def check_overrides(
    config_cls: type,
    prefix: str,
    overrides: list[str],
    passed_on: tuple[str, ...] = (),
    fixed: dict[str, str] | None = None,
) -> Any:
    """`config_cls` built (with draccus, as lerobot-train builds it) from the `--PREFIX.FIELD=VALUE` overrides
    meant for another program, so a bad value fails here, as one line, before that program starts.

    Keys in `passed_on` are left to the other program (it reads them itself); `fixed` are the values the
    caller sets itself (they win). An unknown key, a value of the wrong type and the config's own checks
    (`RtcnError` from `__post_init__`) each raise one RtcnError.
    """
    import draccus

    values = {k: v for k, v in prefixed_overrides(overrides, prefix).items() if k not in passed_on}
    values |= fixed or {}
    names = [f.name for f in dataclasses.fields(config_cls)]
    for key in values:
        if key.split(".")[0] not in names:
            raise RtcnError(f"--{prefix}.{key} is not a field of {config_cls.__name__}; valid: {', '.join(names)}")
    try:
        return draccus.parse(config_class=config_cls, args=[f"--{k}={v}" for k, v in values.items()])
    except (draccus.utils.DecodingError, draccus.utils.ParsingError) as err:
        cause = err.__cause__ if isinstance(err.__cause__, draccus.utils.DecodingError) else err
        line = str(cause).splitlines()[0]
        # A DecodingError reads "`field`: Couldn't parse 'x' into an int".
        where = f"--{prefix}." if isinstance(cause, draccus.utils.DecodingError) else f"--{prefix} flags: "
        raise RtcnError(where + line.replace("`", "")) from None
