"""`rtcn push`, `rtcn card` and `rtcn push-policy`: thin parsers over rtcn.hub's library functions."""

import argparse
from pathlib import Path

from rtcn.cli import add_command
from rtcn.hub.dataset_card import CardConfig, write_dataset_card
from rtcn.hub.policy_push import PolicyPushConfig, push_policy
from rtcn.hub.push import PushConfig, push_dataset

PARTIAL_HELP = "accept a collection stopped early (fewer episodes than meta/rtcn_collection.json asked for)"
LICENSE_HELP = "license identifier for the card (https://huggingface.co/docs/hub/repositories-licenses)"


def run_push(args: argparse.Namespace) -> None:
    url = push_dataset(
        PushConfig(
            root=args.root,
            repo_id=args.repo_id,
            private=args.private,
            branch=args.branch,
            tags=args.tags,
            license=args.license,
            allow_partial=args.allow_partial,
        )
    )
    print(f"pushed {args.root} to {url}")


def run_card(args: argparse.Namespace) -> None:
    repo_id = args.repo_id or f"USER/{args.root.name}"
    config = CardConfig(repo_id=repo_id, license=args.license)
    path = write_dataset_card(args.root, config, args.output, args.allow_partial)
    print(f"wrote the dataset card to {path}")


def run_push_policy(args: argparse.Namespace) -> None:
    url = push_policy(
        PolicyPushConfig(
            checkpoint=args.checkpoint,
            repo_id=args.repo_id,
            private=args.private,
            tags=args.tags,
            license=args.license,
            metrics=args.metrics,
            dataset_repo_id=args.dataset_repo_id,
        )
    )
    print(f"pushed {args.checkpoint} to {url}")


def register(subparsers: argparse._SubParsersAction) -> None:
    push = add_command(
        subparsers,
        "push",
        "publish a collected dataset on the Hugging Face Hub, with its card",
        "Check that the dataset is finalized and complete, then upload data/, meta/ and videos/ with "
        "LeRobotDataset.push_to_hub, its card as README.md, and tag the v3.0 revision LeRobot loads. "
        "Needs a write token (`hf auth login`).",
    )
    push.add_argument("--root", type=Path, required=True, help="dataset folder written by `rtcn collect`")
    push.add_argument("--repo-id", required=True, help="Hub dataset to create or update, USER/NAME")
    push.add_argument("--private", action="store_true", help="create the repository as private")
    push.add_argument("--branch", default=None, help="push to this branch (created if missing) instead of main")
    push.add_argument("--tags", nargs="*", default=[], help="extra card tags besides LeRobot's and rtcn's")
    push.add_argument("--license", default="apache-2.0", help=LICENSE_HELP)
    push.add_argument("--allow-partial", action="store_true", help=PARTIAL_HELP)
    push.set_defaults(func=run_push)

    card = add_command(
        subparsers,
        "card",
        "write a dataset's Hub card locally, exactly as `rtcn push` uploads it",
        "Render the dataset card from the dataset's own files (the card `rtcn push` uploads), without pushing.",
    )
    card.add_argument("--root", type=Path, required=True, help="dataset folder written by `rtcn collect`")
    card.add_argument("--repo-id", default=None, help="repo id the card names; unset: USER/<root folder name>")
    card.add_argument("--output", type=Path, default=None, help="card file; unset: <root>/README.md")
    card.add_argument("--license", default="apache-2.0", help=LICENSE_HELP)
    card.add_argument("--allow-partial", action="store_true", help=PARTIAL_HELP)
    card.set_defaults(func=run_card)

    policy = add_command(
        subparsers,
        "push-policy",
        "publish a trained tcn checkpoint on the Hugging Face Hub, with its card",
        "Load the checkpoint, then push the policy, its processors and train_config.json with LeRobot's hub "
        "mixin, and a model card from its config, its train.log and (with --metrics) the `rtcn eval` errors.",
    )
    policy.add_argument(
        "--checkpoint",
        type=Path,
        required=True,
        help="lerobot-train output dir, a checkpoints/<step> dir or its pretrained_model/ folder",
    )
    policy.add_argument("--repo-id", required=True, help="Hub model repository to create or update, USER/NAME")
    policy.add_argument("--metrics", type=Path, default=None, help="metrics.json of `rtcn eval`, for the card")
    policy.add_argument(
        "--dataset-repo-id",
        default=None,
        help="Hub dataset the policy trained on, named on the card; unset: the repo id in its train_config.json",
    )
    policy.add_argument("--private", action="store_true", help="create the repository as private")
    policy.add_argument("--tags", nargs="*", default=[], help="extra card tags besides lerobot's and rtcn's")
    policy.add_argument("--license", default="apache-2.0", help=LICENSE_HELP)
    policy.set_defaults(func=run_push_policy)
