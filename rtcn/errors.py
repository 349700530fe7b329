"""One error type for bad user input: the CLI prints it as a single line, without a traceback."""


class RtcnError(Exception):
    """Raised for invalid input or state the user can fix; the message says what and how."""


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
