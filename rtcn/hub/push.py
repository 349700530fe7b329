"""`rtcn push`: publish a collected dataset with `LeRobotDataset.push_to_hub`, card and v3.0 tag included.

LeRobot pushes in steps (create the repo, upload the files in one commit, upload the card, tag v3.0);
a failure part-way says which steps are done, so the user knows what is on the Hub and that a rerun
finishes the job.
"""

import traceback

from lerobot.datasets.dataset_metadata import CODEBASE_VERSION
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from rtcn.configs.hub import PushConfig
from rtcn.data.summary import check_complete, summary_of
from rtcn.data.validate import validate_dataset
from rtcn.errors import RtcnError
from rtcn.hub.dataset_card import CardConfig, card_kwargs, card_tags
from rtcn.hub_access import check_repo_id, hub_error, require_online, require_token

# `LeRobotDataset.push_to_hub` calls in order (lerobot 0.6.1), each with what is on the Hub if it fails.
PUSH_STEPS: tuple[tuple[str, str, str], ...] = (
    ("create_repo", "creating the repository", "nothing was uploaded"),
    (
        "create_branch",
        "creating the branch",
        f"nothing was uploaded (LeRobot branches from the {CODEBASE_VERSION} tag: push to main once first)",
    ),
    (
        "upload_folder",
        "uploading the dataset files",
        "the repository exists; the files go up as one commit, so none of them landed",
    ),
    ("card.push_to_hub", "uploading the card", "the dataset files are on the Hub, the card README.md is not"),
    (
        "_tag",
        f"tagging {CODEBASE_VERSION}",
        f"files and card are on the Hub, the {CODEBASE_VERSION} tag is not",
    ),
)
RETRY = "rerun the same `rtcn push` command to finish (it reuses the repository and uploads only what changed)"


def failed_step(err: BaseException) -> tuple[str, str] | None:
    """(step, what is on the Hub) for the `push_to_hub` call that raised `err`, read from its traceback."""
    lines = [
        frame.line or ""
        for frame in traceback.extract_tb(err.__traceback__)
        if frame.name == "push_to_hub" and frame.filename.endswith("lerobot_dataset.py")
    ]
    for call, step, state in PUSH_STEPS:
        if lines and call in lines[-1]:
            return step, state
    return None


def push_failure(err: Exception, config: PushConfig) -> RtcnError | None:
    cause = hub_error(err, config.repo_id)
    if cause is None:
        return None
    step = failed_step(err)
    where = f"the push stopped while {step[0]}: {step[1]}" if step else "the push stopped part-way"
    return RtcnError(f"{cause}; {where}; {RETRY}")


def push_dataset(config: PushConfig) -> str:
    """Check the dataset is complete, then publish it with its card; returns the dataset's Hub URL."""
    check_repo_id(config.repo_id)
    require_online("rtcn push")
    require_token()
    check_complete(config.root, config.allow_partial)  # a dataset, complete, every file LeRobot opens readable
    dataset = LeRobotDataset(config.repo_id, root=config.root)  # its metadata serves the card's figures too
    summary = summary_of(config.root, dataset.meta)
    report = validate_dataset(config.root)  # every video decoded, every value checked
    if not report.ok:
        raise RtcnError(
            f"{config.root} failed validation, nothing was uploaded: {report.problems[0]} "
            f"({len(report.problems)} problem(s); `rtcn validate --root {config.root}` lists them)"
        )
    card = CardConfig(repo_id=config.repo_id, license=config.license, tags=config.tags)
    try:
        dataset.push_to_hub(
            branch=config.branch,
            tags=card_tags(summary, card),
            license=config.license,
            tag_version=True,
            push_videos=True,
            private=config.private,
            **card_kwargs(summary, card),
        )
    except Exception as err:
        failure = push_failure(err, config)
        if failure is None:
            raise
        raise failure from err
    return f"https://huggingface.co/datasets/{config.repo_id}"
