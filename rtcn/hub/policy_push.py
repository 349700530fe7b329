"""`rtcn push-policy`: publish a trained tcn checkpoint through LeRobot's hub mixin, with its model card.

The same pieces lerobot-train pushes go up, in its order: the policy (config.json and weights), the pre-
and post-processors, the training config, then the card. Each is its own commit, so a failure part-way
says which are on the Hub.
"""

from collections.abc import Callable

from huggingface_hub import HfApi

from rtcn.configs.hub import PolicyPushConfig
from rtcn.errors import RtcnError
from rtcn.hub.policy_card import PolicyCardConfig, build_policy_card
from rtcn.hub_access import check_repo_id, hub_error, require_online, require_token
from rtcn.runs.checkpoint import TRAIN_CONFIG_FILE, load_checkpoint

RETRY = "rerun the same `rtcn push-policy` command to finish (it reuses the repository)"


def push_policy(config: PolicyPushConfig) -> str:
    """Load the checkpoint (so a broken one never goes up), then push it and its card; returns the repo URL."""
    check_repo_id(config.repo_id)
    require_online("rtcn push-policy")
    require_token()
    resolved, runner = load_checkpoint(config.checkpoint)
    checkpoint = resolved.path
    card = build_policy_card(
        runner.policy,
        resolved,
        PolicyCardConfig(
            repo_id=config.repo_id,
            license=config.license,
            tags=config.tags,
            metrics=config.metrics,
            unseen_metrics=config.unseen_metrics,
            dataset_repo_id=config.dataset_repo_id,
        ),
    )
    repo_id = config.repo_id
    steps: list[tuple[str, Callable[[], object]]] = [
        (
            "the policy (config.json, model.safetensors)",
            lambda: runner.policy.push_to_hub(repo_id, private=config.private),
        ),
        ("the preprocessor", lambda: runner.preprocessor.push_to_hub(repo_id)),
        ("the postprocessor", lambda: runner.postprocessor.push_to_hub(repo_id)),
    ]
    if (checkpoint / TRAIN_CONFIG_FILE).is_file():
        steps.append(
            (
                TRAIN_CONFIG_FILE,
                lambda: HfApi().upload_file(
                    path_or_fileobj=checkpoint / TRAIN_CONFIG_FILE,
                    path_in_repo=TRAIN_CONFIG_FILE,
                    repo_id=repo_id,
                ),
            )
        )
    steps.append(("the model card README.md", lambda: card.push_to_hub(repo_id)))

    for done, (what, push) in enumerate(steps):
        try:
            push()
        except Exception as err:
            cause = hub_error(err, repo_id, repo_type="model")
            if cause is None:
                raise
            uploaded = ", ".join(name for name, _ in steps[:done]) or "nothing"
            raise RtcnError(f"{cause}; the push stopped at {what}; already uploaded: {uploaded}; {RETRY}") from err
    return f"https://huggingface.co/{repo_id}"
