"""One error type for bad user input: the CLI prints it as a single line, without a traceback."""

import json
from pathlib import Path
from typing import Any


class RtcnError(Exception):
    """Raised for invalid input or state the user can fix; the message says what and how."""

    exit_code = 2  # what the `rtcn` command exits with


class FindingsError(RtcnError):
    """A check ran on sound input and found what it looks for (`rtcn validate`: episodes to drop): exit 1, as
    a linter's findings, apart from bad input and damaged files (2)."""

    exit_code = 1


def check_choice(kind: str, value: str, valid: list[str] | tuple[str, ...]) -> str:
    """Return `value` if it is one of `valid`, else raise naming the bad value and the valid ones."""
    if value not in valid:
        raise RtcnError(f"unknown {kind} {value!r}; valid: {', '.join(valid)}")
    return value


def check_positive(name: str, value: int | float) -> int | float:
    """Return `value` if it is > 0, else raise naming the flag."""
    if value <= 0:
        raise RtcnError(f"{name} must be positive, got {value}")
    return value


class DamagedFileError(RtcnError):
    """A file rtcn reads is missing, truncated or garbage. One line: the file, what is wrong with it, and what
    to run to get a good copy (`rtcn validate`, re-export, re-download); `path` tells callers which file (the
    eval skips a source episode whose video it is, with --skip-bad-episodes)."""

    def __init__(self, path: str | Path, problem: str, fix: str) -> None:
        super().__init__(f"{path} {problem}; {fix}")
        self.path, self.problem, self.fix = Path(path), problem, fix

    def __reduce__(self) -> tuple:
        # Rebuilt from its parts when it crosses from an eval worker process (the default passes the message).
        return type(self), (self.path, self.problem, self.fix)


def read_json(path: str | Path, fix: str) -> Any:
    """The parsed JSON file at `path`, or a DamagedFileError naming it: missing, not text, or not JSON."""
    path = Path(path)
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError as err:
        raise DamagedFileError(path, "is missing", fix) from err
    except UnicodeDecodeError as err:
        raise DamagedFileError(path, "is not text (overwritten or corrupt)", fix) from err
    except json.JSONDecodeError as err:
        raise DamagedFileError(path, f"is not valid JSON (truncated or corrupt: {err})", fix) from err
