"""Find a dataset from `--root` or `--repo-id`, and a policy from a path or a Hub repo id.

With only a repo id the dataset comes through LeRobot, which downloads it into its cache under
`HF_LEROBOT_HOME`; offline, the cached copy is used as is.
"""

from pathlib import Path

from huggingface_hub import snapshot_download
from lerobot.datasets.dataset_metadata import CODEBASE_VERSION
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.utils import INFO_PATH
from lerobot.utils.constants import HF_LEROBOT_HUB_CACHE

from rtcn.errors import RtcnError
from rtcn.hub.access import check_repo_id, hub_error, is_offline


def download_dataset(repo_id: str) -> Path:
    """Root of the Hub dataset `repo_id` in LeRobot's cache, downloading it unless offline."""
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


def resolve_dataset(repo_id: str | None, root: Path | None) -> tuple[str, Path]:
    """(repo id, local root) of the dataset named by a command's `--repo-id` and `--root`.

    A root wins: it is read in place, and the repo id (default `local/<folder name>`) is only a label.
    """
    if root is not None:
        root = Path(root)
        if not (root / INFO_PATH).is_file():
            raise RtcnError(
                f"--root {root} is not a LeRobot dataset (no {INFO_PATH}); pass the folder `rtcn collect` "
                "wrote, or --repo-id USER/NAME to download one"
            )
        return repo_id or f"local/{root.name}", root
    if repo_id is None:
        raise RtcnError("no dataset given: pass --root DIR (a local dataset) or --repo-id USER/NAME (on the Hub)")
    check_repo_id(repo_id)
    try:
        return repo_id, download_dataset(repo_id)
    except Exception as err:
        failure = hub_error(err, repo_id)
        if failure is None:
            raise
        raise failure from err


def resolve_policy(checkpoint: str | Path) -> Path:
    """Local folder of a policy: `checkpoint` itself when it exists, else the Hub model repo it names.

    A repo pushed by `rtcn push-policy` downloads into the Hugging Face cache; offline, the cached copy is used.
    """
    if Path(checkpoint).exists():
        return Path(checkpoint)
    if str(checkpoint).count("/") != 1:
        raise RtcnError(f"no policy at {checkpoint}: it is neither a local folder nor a Hub repo id USER/NAME")
    repo_id = check_repo_id(str(checkpoint))
    try:
        return Path(snapshot_download(repo_id, repo_type="model", local_files_only=is_offline()))
    except Exception as err:
        failure = hub_error(err, repo_id, repo_type="model")
        if failure is None:
            raise
        raise failure from err
