"""The corruption table of docs/errors.md, executed: every file a reading command reads, deleted, cut to half
its bytes or overwritten with random bytes, makes the command fail (in this process, through
`rtcn.cli.main`) with exit status 2 and one stderr line naming the file, without a traceback, leaving every
other file as it was and writing nothing. The table in docs/errors.md is generated from `CASES`, and checked
to be it, so the two cannot drift.
"""

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest

from rtcn.cli.main import main
from rtcn.pretrained import DEFAULT_POLICY

REPO = Path(__file__).resolve().parent.parent
ERRORS_DOC = REPO / "docs" / "errors.md"
BEGIN = "<!-- corruption table: generated from tests/test_corruption.py CASES; edit them, not this table -->"
END = "<!-- end of the corruption table -->"
FAULTS = {
    "deleted": lambda path: path.unlink(),
    "truncated to half": lambda path: path.write_bytes(path.read_bytes()[: path.stat().st_size // 2]),
    "random bytes": lambda path: path.write_bytes(os.urandom(path.stat().st_size)),
}
# Episode 5 (UR5e) is in the second half of the tiny dataset's video files: a cut file decodes episode 0, not it.
COMMANDS = {
    "eval": "rtcn eval --policy POLICY --root DATASET --out NEW --episodes 5 --targets Panda",
    "replay": "rtcn replay --root DATASET --episode 5 --robot Panda --out NEW",
    "card": "rtcn card --root DATASET --out NEW",
    "export-policy": "rtcn export-policy --checkpoint POLICY --out NEW --repo-id me/policy",
}
DATASET_READERS, POLICY_READERS = ("eval", "replay", "card"), ("eval", "export-policy")
VIDEO = "videos/observation.images.front/chunk-000/file-000.mp4"


@dataclass(frozen=True)
class Case:
    file: str  # relative to the dataset (DATASET) or the checkpoint folder (POLICY)
    of: str  # "DATASET" or "POLICY"
    commands: tuple[str, ...]  # the commands that read it
    named: str = ""  # what the line says to name the file; unset: `file`
    # fault -> why it is no error for some of the commands (an optional file, one they do not read)
    not_faults: tuple[tuple[str, tuple[str, ...], str], ...] = ()

    def runs(self) -> list[tuple[str, str]]:
        """(fault, command) pairs that must fail."""
        skipped = {(fault, cmd) for fault, cmds, _ in self.not_faults for cmd in cmds}
        return [(f, c) for f in FAULTS for c in self.commands if (f, c) not in skipped]


POLICY_FILES = [p.name for p in sorted(DEFAULT_POLICY.iterdir()) if p.name != "README.md"]
CASES = [
    Case("meta/info.json", "DATASET", DATASET_READERS),
    Case("meta/stats.json", "DATASET", DATASET_READERS),
    Case("meta/tasks.parquet", "DATASET", DATASET_READERS),
    Case("meta/episodes/chunk-000/file-000.parquet", "DATASET", DATASET_READERS, named="meta/episodes"),
    Case("data/chunk-000/file-000.parquet", "DATASET", DATASET_READERS, named="data/"),
    Case(
        VIDEO,
        "DATASET",
        DATASET_READERS,
        not_faults=(("truncated to half", ("card",), "the card reads the metadata, no frame"),),
    ),
    Case(
        "meta/rtcn_collection.json",
        "DATASET",
        DATASET_READERS,
        not_faults=(("deleted", ("eval", "replay"), "optional: a dataset lerobot-edit-dataset wrote has none"),),
    ),
    *(
        Case(
            name,
            "POLICY",
            # The eval loads a checkpoint as export-policy does (load_tcn): its weights and config suffice here.
            POLICY_READERS if name in ("config.json", "model.safetensors") else ("export-policy",),
            not_faults=(
                (("deleted", POLICY_READERS, "optional: a checkpoint not from lerobot-train has none"),)
                if name == "train_config.json"
                else ()
            ),
        )
        for name in POLICY_FILES
    ),
]
RUNS = [(case, fault, cmd) for case in CASES for fault, cmd in case.runs()]


def corruption_table() -> str:
    """The Markdown table docs/errors.md shows, from CASES."""
    lines = [
        "| file | " + " | ".join(FAULTS) + " |",
        "|---|" + "---|" * len(FAULTS),
    ]
    for case in CASES:
        cells = []
        for fault in FAULTS:
            failing = [c for f, c in case.runs() if f == fault]
            cell = ", ".join(f"`rtcn {c}`" for c in failing) or "-"
            for not_fault, cmds, why in case.not_faults:
                if not_fault == fault:
                    cell += f" (not {', '.join(f'`rtcn {c}`' for c in cmds)}: {why})"
            cells.append(cell)
        lines.append(f"| `{case.of}/{case.file}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def test_docs_show_the_generated_table():
    text = ERRORS_DOC.read_text()
    match = re.search(re.escape(BEGIN) + r"\n(.*?)\n" + re.escape(END), text, re.S)
    assert match, f"docs/errors.md lacks the corruption table between {BEGIN!r} and {END!r}"
    # To regenerate: cd tests && python -c 'import test_corruption as t; print(t.corruption_table())'
    assert match[1] == corruption_table()
    assert len(RUNS) >= 60 and len(POLICY_FILES) >= 7


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("case, fault, command", RUNS, ids=[f"{c.file}-{f}-{cmd}" for c, f, cmd in RUNS])
def test_a_damaged_file_is_one_line_naming_it(case, fault, command, tiny_dataset, tmp_path, capsys):
    sources = {"DATASET": tiny_dataset[1], "POLICY": DEFAULT_POLICY}
    paths = {"NEW": tmp_path / "new"}
    for name, source in sources.items():
        # Only the damaged one is copied: the other is read in place, and must stay as it is too.
        paths[name] = shutil.copytree(source, tmp_path / name.lower()) if name == case.of else source
    damaged = paths[case.of] / case.file
    FAULTS[fault](damaged)
    before = {name: _files(paths[name]) for name in sources}
    argv = [str(paths.get(word, word)) for word in COMMANDS[command].split()[1:]]
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, f"exit {code}; stderr: {err[-2000:]}"
    # The eval's progress bar may come first: the error is one line, the last.
    lines = err.replace("\r", "\n").splitlines()
    assert "Traceback" not in err and [line for line in lines if "error:" in line] == lines[-1:], err
    assert (case.named or case.file) in lines[-1] and str(paths[case.of]) in lines[-1], err
    assert not paths["NEW"].exists(), "a failed command wrote its output"
    assert {name: _files(paths[name]) for name in sources} == before, "a failed command changed its input"
