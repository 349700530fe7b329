"""docs/errors.md, executed: every `bad input | command | message` row runs through `rtcn.cli.main` in this
process and must fail with one stderr line (no traceback) holding its message, writing nothing.

The stand-ins the rows name (DATASET, TRUNCATED_PARQUET, ...) are built here for real: collected by
`rtcn collect`, then damaged the way a disk or a person damages them.
"""

import json
import re
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest

from rtcn.cli.main import main
from rtcn.collect.recorder import FAULT_ENV
from rtcn.collect.run import collect_dataset
from rtcn.configs.collect import CollectConfig
from rtcn.errors import RtcnError
from rtcn.pretrained import DEFAULT_POLICY

REPO = Path(__file__).resolve().parent.parent
ERRORS_DOC = REPO / "docs" / "errors.md"
RUN_HEADER = ["bad input", "command", "message"]
ELSEWHERE_HEADER = ["failure", "message", "test"]
PLACEHOLDER = re.compile(r"\b[A-Z][A-Z0-9]*(?:_[A-Z0-9]+)*\b")


def markdown_tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """(header, rows) of every pipe table in `text`; cells stripped."""
    tables, lines = [], text.splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", lines[i + 1]):
            header = [c.strip() for c in lines[i].strip("|").split("|")]
            rows, i = [], i + 2
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            tables.append((header, rows))
        else:
            i += 1
    return tables


def code(cell: str) -> str:
    """The text of a cell that is one code span; anything else is a malformed row."""
    match = re.fullmatch(r"`([^`]+)`", cell)
    assert match, f"expected one `code` span, got {cell!r}"
    return match[1]


def rows(header: list[str]) -> list[list[str]]:
    return [row for head, table in markdown_tables(ERRORS_DOC.read_text()) if head == header for row in table]


BAD_INPUTS = [(code(cmd), code(msg)) for _, cmd, msg in rows(RUN_HEADER)]


def test_the_doc_has_its_tables():
    """The parser found the rows (so an unparsed table cannot pass by holding nothing), each an rtcn command."""
    assert len(BAD_INPUTS) >= 80, len(BAD_INPUTS)
    assert all(cmd.split()[0] == "rtcn" for cmd, _ in BAD_INPUTS)
    assert len({cmd for cmd, _ in BAD_INPUTS}) == len(BAD_INPUTS), "a command is listed twice"
    assert markdown_tables("| a | b |\n|---|---|\n| 1 | 2 |\n\ntext\n") == [(["a", "b"], [["1", "2"]])]


def test_failures_checked_elsewhere_name_existing_tests():
    named = [code(test) for _, _, test in rows(ELSEWHERE_HEADER)]
    assert named
    for spec in named:
        path, name = spec.split("::")
        assert re.search(rf"^def {re.escape(name)}\(", (REPO / path).read_text(), re.M), f"{spec} does not exist"


def _copy(source: Path, dest: Path, damage) -> Path:
    shutil.copytree(source, dest)
    damage(dest)
    return dest


def _set_info(root: Path, **changes) -> None:
    path = root / "meta/info.json"
    path.write_text(json.dumps(json.loads(path.read_text()) | changes))


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _other_dataset(root: Path) -> Path:
    """A LeRobot v3 dataset that rtcn did not write: another camera size, state and action, fps."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    names = {"names": ["a", "b"], "dtype": "float32", "shape": (2,)}
    features = {
        "observation.images.front": {"dtype": "video", "shape": (32, 32, 3), "names": ["height", "width", "channels"]},
        "observation.state": names,
        "action": names,
    }
    dataset = LeRobotDataset.create("other/dataset", fps=10, root=root, features=features, use_videos=True)
    rng = np.random.default_rng(0)
    for _ in range(5):
        dataset.add_frame(
            {
                "observation.images.front": rng.integers(0, 255, (32, 32, 3), dtype=np.uint8),
                "observation.state": np.zeros(2, np.float32),
                "action": np.zeros(2, np.float32),
                "task": "push the block",
            }
        )
    dataset.save_episode()
    dataset.finalize()
    return root


def _act_checkpoint(root: Path) -> Path:
    from lerobot.policies.act.configuration_act import ACTConfig

    ACTConfig(device="cpu").save_pretrained(root)
    return root


def _small(root: Path, repo_id: str, **settings) -> CollectConfig:
    base = dict(robots=["Panda"], frames=2, image_size=32, seed=0)
    return CollectConfig(root=root, repo_id=repo_id, **(base | settings))


@pytest.fixture(scope="module")
def stand_ins(tiny_dataset, tmp_path_factory) -> dict[str, Path]:
    """Every placeholder of docs/errors.md but NEW, built once."""
    base = tmp_path_factory.mktemp("bad_input")
    dataset = tiny_dataset[1]
    unfinished = base / "unfinished"
    with pytest.MonkeyPatch.context() as env:
        env.setenv(FAULT_ENV, "Panda:0:2")
        with pytest.raises(RtcnError, match="failed twice"):
            collect_dataset(_small(unfinished, "me/unfinished", episodes=1), show_progress=False)
    shards = {}
    for shard in (0, 2):
        shards[f"SHARD{shard}_OF_3"] = base / f"shard{shard}"
        config = _small(
            shards[f"SHARD{shard}_OF_3"], "me/shards", episodes=3, cameras=["front"], num_shards=3, shard=shard
        )
        collect_dataset(config, show_progress=False)
    rig = base / "random_rig"  # cameras rig0, rig1: none of the shipped policy's named ones
    collect_dataset(_small(rig, "me/rig", episodes=1, camera_rig="random", cameras_per_episode=2), show_progress=False)
    (base / "file").write_text("not a dataset\n")
    front_video = "videos/observation.images.front/chunk-000/file-000.mp4"
    return {
        "DATASET": dataset,
        "FILE": base / "file",
        "OTHER_DATASET": _other_dataset(base / "other"),
        "RANDOM_RIG": rig,
        "UNFINISHED": unfinished,
        **shards,
        "TRUNCATED_PARQUET": _copy(
            dataset, base / "truncated", lambda r: _truncate(r / "data/chunk-000/file-000.parquet")
        ),
        "DELETED_VIDEO": _copy(dataset, base / "no_video", lambda r: (r / front_video).unlink()),
        "INFO_NOT_JSON": _copy(dataset, base / "info_not_json", lambda r: (r / "meta/info.json").write_text("{")),
        "INFO_TAMPERED": _copy(dataset, base / "info_tampered", lambda r: _set_info(r, total_frames=99)),
        "POLICY": DEFAULT_POLICY,
        "ACT_CHECKPOINT": _act_checkpoint(base / "act"),
    }


def _fill(text: str, paths: dict[str, Path]) -> str:
    def sub(match: re.Match) -> str:
        return str(paths[match[0]]) if match[0] in paths else match[0]

    return PLACEHOLDER.sub(sub, text)


def _snapshot(paths: dict[str, Path]) -> dict[str, tuple[int, int]]:
    """(size, mtime) of every file under the stand-ins: a command that fails must leave them as they were."""
    found = {}
    for path in paths.values():
        for f in [path] if path.is_file() else sorted(path.rglob("*")):
            if f.is_file():
                found[str(f)] = (f.stat().st_size, f.stat().st_mtime_ns)
    return found


@pytest.mark.parametrize("command, message", BAD_INPUTS, ids=[cmd for cmd, _ in BAD_INPUTS])
def test_bad_input_is_one_line(command, message, stand_ins, tmp_path, capsys, hub):
    """`hub`: push and push-policy talk to the Hub stand-in (with a token), never to the network."""
    paths = stand_ins | {"NEW": tmp_path / "new"}
    words = shlex.split(command)
    before = _snapshot(stand_ins)
    capsys.readouterr()
    try:
        code = main([_fill(word, paths) for word in words[1:]])
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    err = capsys.readouterr().err.strip()
    assert code == 2, f"exit {code} (docs/errors.md promises 2); stderr: {err}"
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert _fill(message, paths) in err
    assert not paths["NEW"].exists(), "a failed command left NEW behind"
    assert _snapshot(stand_ins) == before, "a failed command changed its input"
