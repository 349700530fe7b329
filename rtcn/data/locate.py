"""Find a dataset from `--root` and/or `--repo-id`, and read the collector's `meta/rtcn_collection.json`.

With only a repo id the dataset comes through LeRobot, which downloads it into its cache under
`HF_LEROBOT_HOME`; offline, the cached copy is used as is. This module is the one place that decides
whether a folder is a LeRobot dataset (by the markers of `rtcn.data.layout`).
"""

import json
from pathlib import Path

from huggingface_hub import snapshot_download
from lerobot.datasets.dataset_metadata import CODEBASE_VERSION
from lerobot.datasets.utils import INFO_PATH
from lerobot.utils.constants import HF_LEROBOT_HUB_CACHE

from rtcn import quiet_libav
from rtcn.data.episode_table import use_in_lerobot
from rtcn.data.layout import (
    COLLECTION_PATH,
    UNFINISHED_PATH,
    is_dataset,
    is_unfinished_collection,
    read_collection,
    register_collection_arms,
)
from rtcn.data.validate import check_readable
from rtcn.errors import RtcnError
from rtcn.hub_access import check_repo_id, hub_error, is_offline

quiet_libav()  # LeRobot's dataset code (imported above) prints libav's statistics per video otherwise
use_in_lerobot()  # LeRobot's episode table read without the stats columns it drops (rtcn.data.episode_table)

# The markers are rtcn.data.layout's; the collector and the readers import them from here, with locate_dataset.
__all__ = [
    "COLLECTION_PATH",
    "UNFINISHED_PATH",
    "dataset_repo_id",
    "download_dataset",
    "finished_episodes",
    "is_dataset",
    "is_unfinished_collection",
    "locate_dataset",
    "read_collection",
    "require_dataset",
]


def require_dataset(root: Path, flag: str = "--root") -> Path:
    """`root` if it is a LeRobot dataset, else the one error every dataset-reading command raises."""
    root = Path(root)
    if is_unfinished_collection(root):
        raise RtcnError(
            f"{flag} {root} is an unfinished collection; complete it with `rtcn collect --resume` "
            "and the arguments it was started with"
        )
    if not is_dataset(root):
        why = f"no {INFO_PATH}" if root.is_dir() else "a file, not a folder" if root.exists() else "no such folder"
        raise RtcnError(
            f"{flag} {root} is not a LeRobot dataset ({why}); pass the folder `rtcn collect` "
            "wrote, or --repo-id USER/NAME to download one"
        )
    return root


def finished_episodes(root: Path) -> int:
    """Episodes LeRobot's meta/info.json counts (0 when there is no dataset at `root`)."""
    info = Path(root) / INFO_PATH
    return json.loads(info.read_text()).get("total_episodes", 0) if info.is_file() else 0


def download_dataset(repo_id: str) -> Path:
    """Root of the Hub dataset `repo_id` in LeRobot's cache, downloading it unless offline."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if is_offline():
        # LeRobot asks the Hub for the version tags before it looks in its cache; offline, look directly.
        return Path(
            snapshot_download(
                repo_id,
                repo_type="dataset",
                revision=CODEBASE_VERSION,
                cache_dir=HF_LEROBOT_HUB_CACHE,
                local_files_only=True,
            )
        )
    return Path(LeRobotDataset(repo_id).root)


def locate_dataset(root: Path | None, repo_id: str | None = None, readable: bool = True) -> tuple[str, Path]:
    """(repo id, local root) of the dataset named by a command's `--root` and/or `--repo-id`, the arms of its
    recorded arm specs registered (rtcn.arm_spec).

    A root wins: it is read in place, and the repo id (default: the one the collection recorded, else
    `local/<folder name>`) is only a label. A repo id alone downloads the dataset (or uses LeRobot's cache).
    Unless `readable` is False (`rtcn validate`, which reports every problem itself), the files LeRobot loads
    are checked first (`rtcn.data.validate.check_readable`): a damaged dataset is one line, not a traceback.
    """
    if root is not None:
        root = require_dataset(root)
        if readable:
            check_readable(root)
        record = read_collection(root) or {}
        register_collection_arms(root, record)
        return repo_id or record.get("repo_id") or f"local/{root.name}", root
    if repo_id is None:
        raise RtcnError("no dataset given: pass --root DIR (a local dataset) or --repo-id USER/NAME (on the Hub)")
    check_repo_id(repo_id)
    try:
        downloaded = download_dataset(repo_id)
    except Exception as err:
        failure = hub_error(err, repo_id)
        if failure is None:
            raise
        raise failure from err
    if readable:
        check_readable(require_dataset(downloaded, flag=f"the download of {repo_id}"))
    register_collection_arms(downloaded)
    return repo_id, downloaded


def dataset_repo_id(root: Path) -> str:
    """The repo id of the local dataset at `root` (the one its collection recorded, else `local/<name>`)."""
    return locate_dataset(root)[0]
