"""Write a benchmark's table into docs/RESULTS.md under its own heading, with the command that made it.

Benchmark code, not library code: the rtcn package never writes the repository's docs.
"""

import os
import re
import sys
from datetime import UTC, datetime
from pathlib import Path

from rtcn.eval.report import markdown_table

RESULTS_PATH = Path(__file__).resolve().parent.parent / "docs" / "RESULTS.md"
__all__ = ["RESULTS_PATH", "markdown_table", "write_section"]


def write_section(title: str, body: str, command: str | None = None, path: Path = RESULTS_PATH) -> Path:
    """Replace (or append) the `## title` section of the results file; other sections are kept."""
    command = command or " ".join(["python", os.path.relpath(sys.argv[0]), *sys.argv[1:]])
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    section = f"## {title}\n\nCommand: `{command}` ({stamp})\n\n{body.strip()}\n"
    text = path.read_text() if path.exists() else "# Results\n\nEvery number here was measured by the command shown.\n"
    pattern = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
    text = pattern.sub(lambda _: section + "\n", text) if pattern.search(text) else text.rstrip() + "\n\n" + section
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
