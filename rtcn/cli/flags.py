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

# Every command that reads a dataset takes either flag, meaning the same thing (rtcn.data.locate_dataset).
ROOT_HELP = "local dataset folder (from `rtcn collect`); or give --repo-id alone"
REPO_ID_HELP = (
    "dataset repo id USER/NAME; alone, the dataset is downloaded into LeRobot's cache (offline: the cached "
    "copy); with --root, only its label (unset: the one the collection recorded)"
)
OUT_HELP = "output folder"


def add_command(
    subparsers: argparse._SubParsersAction, name: str, help: str, description: str
) -> argparse.ArgumentParser:
    """A subcommand parser whose --help shows every flag's default."""
    return subparsers.add_parser(
        name, help=help, description=description, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )


def add_dataset_flags(parser: argparse.ArgumentParser) -> None:
    """`--root DIR` and/or `--repo-id USER/NAME`, as every dataset-reading command takes them."""
    parser.add_argument("--root", type=Path, default=None, metavar="DIR", help=ROOT_HELP)
    parser.add_argument("--repo-id", default=None, metavar="USER/NAME", help=REPO_ID_HELP)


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
