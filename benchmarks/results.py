"""Write a benchmark's table into docs/RESULTS.md under its own heading, with the command that made it.

Benchmark code, not library code: the rtcn package never writes the repository's docs.
"""

import argparse
import os
import re
import shlex
import sys
from datetime import UTC, datetime
from pathlib import Path

from rtcn.eval.report import markdown_table
from rtcn.robots import FIXED_ROBOTS

RESULTS_PATH = Path(__file__).resolve().parent.parent / "docs" / "RESULTS.md"
__all__ = ["RESULTS_PATH", "arms_title", "markdown_table", "markers", "write_section"]


def arms_title(title: str, robots: list[str]) -> str:
    """`title` for a per-arm table of every arm in rtcn.robots.ROBOTS; `title: A, B` for a run on some of
    them (as when arms are added), so that it writes a section of its own and keeps the others' table."""
    return title if list(robots) == list(FIXED_ROBOTS) else f"{title}: {', '.join(robots)}"


def markers(title: str) -> tuple[str, str]:
    """The comment lines that delimit the section this module writes for `title`."""
    return f"<!-- BEGIN results {title} -->", f"<!-- END results {title} -->"


def write_section(title: str, body: str, command: str | None = None, path: Path = RESULTS_PATH) -> Path:
    """Replace (or append) the `## title` section of the results file; other sections are kept.

    The section is written between `markers(title)`, so a check (tests/test_docs.py) can tell the text a
    script wrote, numbers and all, from hand-written prose; a section written before the markers existed
    (a bare `## title` up to the next heading) is replaced by the marked form.
    """
    # Copy-pasteable from the repository root, wherever the script ran from.
    command = command or shlex.join(["python", os.path.relpath(sys.argv[0], RESULTS_PATH.parent.parent), *sys.argv[1:]])
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    begin, end = markers(title)
    section = f"## {title}\n\n{begin}\nCommand: `{command}` ({stamp})\n\n{body.strip()}\n{end}\n"
    text = path.read_text() if path.exists() else "# Results\n\nEvery number here was measured by the command shown.\n"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        head = head.removesuffix(f"## {title}\n\n")
        text = head + section + rest.split(end, 1)[1].removeprefix("\n")
    else:
        pattern = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
        if pattern.search(text):
            text = pattern.sub(lambda _: section + "\n", text)
        else:
            text = text.rstrip() + "\n\n" + section
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def main() -> None:
    """`python benchmarks/results.py --title T [--command C] FILE...`: the files, joined, as section T."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--title", required=True, help="the `## title` of the section")
    parser.add_argument("--command", default=None, help="the command line the section names (default: this one)")
    parser.add_argument("files", type=Path, nargs="+", help="Markdown files whose text forms the body, in order")
    args = parser.parse_args()
    body = "\n\n".join(path.read_text().strip() for path in args.files)
    print(f"wrote {write_section(args.title, body, command=args.command)}")


if __name__ == "__main__":
    main()
