"""`rtcn push`, `rtcn card` and loading by repo id, against the local Hub stand-in.

The Hub is unreachable from these machines: `HubStandIn` (tests/conftest.py) replaces the HTTP
client at its boundary and writes what is uploaded into a folder laid out as the Hub repo. LeRobot's
push and download code and rtcn's run for real, and the assertions read the uploaded folder back
with `LeRobotDataset`.
"""

import json
import shutil
from pathlib import Path

import gymnasium as gym
import httpx
import numpy as np
import pytest
from huggingface_hub import DatasetCard
from huggingface_hub.errors import HfHubHTTPError
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from rtcn.cli.main import main
from rtcn.data.locate import locate_dataset
from rtcn.envs.configuration import RtcnImitationEnvConfig
from rtcn.errors import RtcnError
from rtcn.hub import CardConfig, PushConfig, push_dataset, write_dataset_card
from rtcn.robots import robot_from_task

REPO_ID = "alice/rtcn_tiny"


def copy_dataset(root: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    return copy


def files_under(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def assert_same_frames(a: LeRobotDataset, b: LeRobotDataset) -> None:
    assert len(a) == len(b)
    for i in range(len(a)):
        fa, fb = a[i], b[i]
        assert fa.keys() == fb.keys()
        for key in fa:
            if key == "task":
                assert fa[key] == fb[key]
            else:
                np.testing.assert_array_equal(fa[key].numpy(), fb[key].numpy(), err_msg=f"{key} of frame {i}")


def test_push_uploads_a_loadable_copy_with_its_card(hub, tiny_dataset, tmp_path: Path) -> None:
    _, root = tiny_dataset
    url = push_dataset(PushConfig(root=root, repo_id=REPO_ID, tags=["unit-test"]))
    assert url == f"https://huggingface.co/datasets/{REPO_ID}"
    repo = hub.repo_dir(REPO_ID, "dataset")

    # Every dataset file went up (the collection config included), plus the card.
    assert files_under(repo) == files_under(root) | {"README.md"}
    assert "meta/rtcn_collection.json" in files_under(repo)
    assert hub.called("create_tag") == [{"repo_id": REPO_ID, "tag": "v3.0", "revision": None, "repo_type": "dataset"}]
    assert hub.called("validate_card"), "the card was not validated before upload"

    # The uploaded folder is a LeRobot dataset with the source's frames and stats.
    source, uploaded = LeRobotDataset("local/src", root=root), LeRobotDataset(REPO_ID, root=repo)
    assert_same_frames(source, uploaded)
    for key, stats in source.meta.stats.items():
        for name, value in stats.items():
            np.testing.assert_array_equal(uploaded.meta.stats[key][name], value, err_msg=f"{key}/{name}")

    # The card parses as the Hub reads it, and its figures are the dataset's.
    card = DatasetCard.load(repo / "README.md")
    assert card.data.task_categories == ["robotics"]
    assert {"LeRobot", "rtcn", "unit-test"} <= set(card.data.tags)
    assert card.data.configs == [{"config_name": "default", "data_files": "data/*/*.parquet"}]
    info = json.loads((root / "meta/info.json").read_text())
    collection = json.loads((root / "meta/rtcn_collection.json").read_text())
    episodes_per_robot: dict[str, int] = {}
    for task in source.meta.episodes["tasks"]:
        robot = robot_from_task(task[0])
        episodes_per_robot[robot] = episodes_per_robot.get(robot, 0) + 1
    for robot, n in episodes_per_robot.items():
        assert f"{robot} ({n} episode{'s' if n != 1 else ''})" in card.text
    height, width, _ = info["features"][f"observation.images.{collection['cameras'][0]}"]["shape"]
    assert f"| Episodes | {info['total_episodes']} |" in card.text
    assert f"| Frames | {info['total_frames']} in all" in card.text
    assert f"| Frame rate | {info['fps']} fps" in card.text
    assert f"{', '.join(collection['cameras'])}: {height}x{width} RGB" in card.text
    parts = ", ".join(collection["randomize_parts"])
    assert f"| Domain randomization | {collection['randomize']} ({parts}) |" in card.text
    assert f"| Collection seed | {collection['seed']} |" in card.text
    assert f"(`--mesh-detail {collection['mesh_detail']}`)" in card.text
    assert f"x [{collection['workspace']['low'][0]:.3f}, {collection['workspace']['high'][0]:.3f}]" in card.text
    assert f'LeRobotDataset("{REPO_ID}")' in card.text
    assert "Time-Contrastive Networks" in card.text and "robosuite" in card.text

    # `rtcn card` writes byte for byte what was pushed.
    local = write_dataset_card(root, CardConfig(repo_id=REPO_ID, tags=["unit-test"]), tmp_path / "card.md")
    assert local.read_text() == (repo / "README.md").read_text()


def test_load_by_repo_id_downloads_the_v3_revision(hub, tiny_dataset, lerobot_home: Path) -> None:
    _, root = tiny_dataset
    push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    repo_id, downloaded = locate_dataset(None, REPO_ID)
    assert repo_id == REPO_ID
    assert downloaded.is_relative_to(lerobot_home / "hub")
    assert {call["revision"] for call in hub.called("snapshot_download")} == {"v3.0"}
    assert_same_frames(LeRobotDataset("local/src", root=root), LeRobotDataset(REPO_ID, root=downloaded))


def test_replay_by_repo_id_after_push(hub, tiny_dataset, lerobot_home: Path, tmp_path, capsys) -> None:
    """`rtcn replay --repo-id` with no --root: the pushed dataset comes back through LeRobot's download."""
    push_dataset(PushConfig(root=tiny_dataset[1], repo_id=REPO_ID))
    out = tmp_path / "replay"
    assert main(["replay", "--repo-id", REPO_ID, "--episode", "0", "--robot", "Sawyer", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    episode = LeRobotDataset("local/src", root=tiny_dataset[1]).meta.episodes[0]
    assert summary["source_robot"] == robot_from_task(episode["tasks"][0])
    assert summary["frames"] == episode["length"]
    assert hub.called("snapshot_download") and Path(summary["video"]).is_file()


def test_dataset_readers_take_a_repo_id(hub, tiny_dataset, lerobot_home: Path, tmp_path, capsys) -> None:
    """`rtcn episodes`, `rtcn card`, `rtcn validate` and the env's `--env.repo_id`, given a repo id and no root
    (as their --help and docs/hub.md offer): each reads the pushed dataset through LeRobot's download, here
    from the stand-in into an empty cache, and reports on it."""
    root = tiny_dataset[1]
    push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    source = LeRobotDataset("local/src", root=root).meta
    _, downloaded = locate_dataset(None, REPO_ID)
    assert downloaded.is_relative_to(lerobot_home / "hub")

    assert main(["episodes", "--repo-id", REPO_ID]) == 0
    assert capsys.readouterr().out.strip() == ",".join(map(str, range(source.total_episodes)))

    # The card of a dataset named by repo id alone is the one `rtcn push` uploaded.
    out = tmp_path / "card.md"
    assert main(["card", "--repo-id", REPO_ID, "--output", str(out)]) == 0
    assert out.read_text() == (hub.repo_dir(REPO_ID, "dataset") / "README.md").read_text()
    capsys.readouterr()

    assert main(["validate", "--repo-id", REPO_ID]) == 0
    report = capsys.readouterr().out
    assert report.startswith(f"{downloaded}: {source.total_episodes} episodes, {source.total_frames} frames"), report

    # `--env.repo_id=USER/NAME` (lerobot-eval's flag, here the config it parses into): the env's features and
    # its first rollout come from the downloaded episodes.
    robot = robot_from_task(source.episodes["tasks"][0][0])
    config = RtcnImitationEnvConfig(repo_id=REPO_ID, source_robot=robot, target_robot="Sawyer")
    assert config.features["pixels/front"].shape == (64, 64, 3)
    env = gym.make(config.gym_id, **config.gym_kwargs)
    observation, info = env.reset(seed=0)
    assert info["episode_index"] == 0 and observation["pixels"]["front"].shape == (64, 64, 3)
    env.close()
    assert {call["repo_id"] for call in hub.called("snapshot_download")} == {REPO_ID}


def test_train_takes_a_repo_id(hub, tiny_dataset, lerobot_home: Path, tmp_path) -> None:
    """`rtcn train --repo-id USER/NAME` without --root: lerobot-train runs on the downloaded copy, under the
    repo id, so the checkpoint records where its data came from."""
    push_dataset(PushConfig(root=tiny_dataset[1], repo_id=REPO_ID))
    out = tmp_path / "run"
    argv = ["train", "--repo-id", REPO_ID, "--out", str(out), "--steps", "1", "--batch-size", "2"]
    assert main([*argv, "--eval-split", "0", "--num-workers", "0"]) == 0
    dataset = json.loads((out / "checkpoints/last/pretrained_model/train_config.json").read_text())["dataset"]
    assert dataset["repo_id"] == REPO_ID
    assert Path(dataset["root"]) == locate_dataset(None, REPO_ID)[1]
    assert Path(dataset["root"]).is_relative_to(lerobot_home / "hub")


def test_a_local_root_is_read_in_place(tiny_dataset, tmp_path: Path) -> None:
    """A root keeps the repo id its collection recorded; without the record it is labelled local/<name>."""
    repo_id, root = tiny_dataset
    assert locate_dataset(root, None) == (repo_id, root)
    assert locate_dataset(root, REPO_ID) == (REPO_ID, root)
    copy = copy_dataset(root, tmp_path)
    (copy / "meta" / "rtcn_collection.json").unlink()
    assert locate_dataset(copy, None) == (f"local/{copy.name}", copy)


def test_card_command_writes_the_card(tiny_dataset, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    _, root = tiny_dataset
    out = tmp_path / "README.md"
    assert main(["card", "--root", str(root), "--output", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    assert f'LeRobotDataset("USER/{root.name}")' in DatasetCard.load(out).text


def test_no_token_says_how_to_log_in(hub, tiny_dataset, monkeypatch, tmp_path: Path) -> None:
    monkeypatch.delenv("HF_TOKEN")
    monkeypatch.setattr("huggingface_hub.constants.HF_TOKEN_PATH", str(tmp_path / "no_token"))
    with pytest.raises(RtcnError, match="hf auth login"):
        push_dataset(PushConfig(root=tiny_dataset[1], repo_id=REPO_ID))
    assert hub.calls == []


def test_offline_push_fails_at_once(hub, tiny_dataset, monkeypatch, capsys) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    assert main(["push", "--root", str(tiny_dataset[1]), "--repo-id", REPO_ID]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "HF_HUB_OFFLINE is set" in err and "unset HF_HUB_OFFLINE" in err
    assert hub.calls == []


def test_offline_load_of_an_uncached_dataset(monkeypatch, lerobot_home: Path) -> None:
    """Real huggingface_hub in offline mode: the cache is empty, so the message says how to get the data."""
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(RtcnError, match="not in the local cache.*unset HF_HUB_OFFLINE.*--root"):
        locate_dataset(None, REPO_ID)


def test_offline_load_uses_the_cached_copy(tiny_dataset, monkeypatch, lerobot_home: Path) -> None:
    """Real huggingface_hub in offline mode, on a cache laid out as a download leaves it (refs/ -> snapshots/)."""
    repo_cache = lerobot_home / "hub" / f"datasets--{REPO_ID.replace('/', '--')}"
    commit = "0123456789abcdef0123456789abcdef01234567"
    shutil.copytree(tiny_dataset[1], repo_cache / "snapshots" / commit)
    (repo_cache / "refs").mkdir()
    (repo_cache / "refs" / "v3.0").write_text(commit)
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    assert locate_dataset(None, REPO_ID) == (REPO_ID, repo_cache / "snapshots" / commit)


@pytest.mark.parametrize("repo_id", ["rtcn_tiny", "alice/rtcn/tiny", "alice/rtcn tiny", "/rtcn_tiny", "alice/a--b"])
def test_malformed_repo_id(hub, tiny_dataset, repo_id: str) -> None:
    with pytest.raises(RtcnError, match="repo id"):
        push_dataset(PushConfig(root=tiny_dataset[1], repo_id=repo_id))
    with pytest.raises(RtcnError, match="repo id"):
        locate_dataset(None, repo_id)
    assert hub.calls == []


def test_unfinalized_dataset_is_refused(hub, tiny_dataset, tmp_path: Path) -> None:
    root = copy_dataset(tiny_dataset[1], tmp_path)
    shutil.rmtree(root / "meta/episodes")  # what a collection killed before finalize() leaves
    with pytest.raises(RtcnError, match="not finalized"):
        push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    assert hub.calls == []


def test_incomplete_dataset_is_refused(hub, tiny_dataset, tmp_path: Path) -> None:
    root = copy_dataset(tiny_dataset[1], tmp_path)
    collection_path = root / "meta/rtcn_collection.json"
    collection = json.loads(collection_path.read_text())
    collection_path.write_text(json.dumps({**collection, "episodes_per_robot": collection["episodes_per_robot"] + 1}))
    with pytest.raises(RtcnError, match="incomplete.*asks for.*--allow-partial"):
        push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    assert hub.calls == []
    # A collection stopped early is published on request; its card counts the episodes it really has.
    push_dataset(PushConfig(root=root, repo_id=REPO_ID, allow_partial=True))
    card = DatasetCard.load(hub.repo_dir(REPO_ID, "dataset") / "README.md")
    assert f"| Episodes | {json.loads((root / 'meta/info.json').read_text())['total_episodes']} |" in card.text
    hub.calls.clear()
    collection_path.write_text(json.dumps(collection))
    next((root / "videos").rglob("*.mp4")).unlink()
    with pytest.raises(RtcnError, match="incomplete.*needs videos/"):
        push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    assert hub.calls == []


def test_network_failure_mid_upload_then_retry(hub, tiny_dataset) -> None:
    root = tiny_dataset[1]
    hub.fail["upload_folder"] = httpx.ConnectError("connection reset by peer")
    with pytest.raises(RtcnError) as failure:
        push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    message = str(failure.value)
    assert "cannot reach the Hub" in message and "uploading the dataset files" in message
    assert "none of them landed" in message and "rerun the same `rtcn push`" in message
    assert not hub.called("create_tag")

    push_dataset(PushConfig(root=root, repo_id=REPO_ID))  # the retry the message asks for
    assert files_under(hub.repo_dir(REPO_ID, "dataset")) == files_under(root) | {"README.md"}
    assert hub.tags[("dataset", REPO_ID)] == {"v3.0": "main"}


def test_failure_after_the_upload_says_what_is_on_the_hub(hub, tiny_dataset) -> None:
    hub.fail["create_tag"] = httpx.ReadTimeout("timed out")
    with pytest.raises(RtcnError, match="tagging v3.0: files and card are on the Hub, the v3.0 tag is not"):
        push_dataset(PushConfig(root=tiny_dataset[1], repo_id=REPO_ID))


def test_branch_push_needs_a_first_push_to_main(hub, tiny_dataset) -> None:
    root = tiny_dataset[1]
    with pytest.raises(RtcnError, match="creating the branch: nothing was uploaded.*push to main once first"):
        push_dataset(PushConfig(root=root, repo_id=REPO_ID, branch="dev"))
    push_dataset(PushConfig(root=root, repo_id=REPO_ID))
    push_dataset(PushConfig(root=root, repo_id=REPO_ID, branch="dev"))
    assert files_under(hub.repo_dir(REPO_ID, "dataset", "dev")) == files_under(root) | {"README.md"}
    assert hub.tags[("dataset", REPO_ID)] == {"v3.0": "dev"}


def test_refused_token_says_how_to_log_in(hub, tiny_dataset) -> None:
    response = httpx.Response(401, request=httpx.Request("POST", "https://huggingface.co/api/repos/create"))
    hub.fail["create_repo"] = HfHubHTTPError("401 Unauthorized", response=response)
    with pytest.raises(RtcnError, match=r"HTTP 401.*hf auth login.*creating the repository: nothing was uploaded"):
        push_dataset(PushConfig(root=tiny_dataset[1], repo_id=REPO_ID))


def test_network_failure_while_loading(hub, lerobot_home: Path) -> None:
    hub.fail["list_repo_refs"] = httpx.ConnectError("Name or service not known")
    with pytest.raises(RtcnError, match="cannot reach the Hub for alice/rtcn_tiny.*check the network"):
        locate_dataset(None, REPO_ID)


def test_dataset_argument_errors(tmp_path: Path) -> None:
    with pytest.raises(RtcnError, match="pass --root DIR"):
        locate_dataset(None, None)
    with pytest.raises(RtcnError, match="not a LeRobot dataset"):
        locate_dataset(tmp_path, None)
