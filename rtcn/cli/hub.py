"""`rtcn push`, `rtcn card` and `rtcn push-policy`: flags (from the config dataclasses) over rtcn.hub."""

import argparse
from pathlib import Path

from rtcn.cli.flags import OUT_HELP, ROOT_HELP, add_command, add_config_flags, config_from_args
from rtcn.configs.hub import CardConfig, PolicyExportConfig, PolicyPushConfig, PushConfig

PARTIAL_HELP = "accept a collection stopped early (fewer episodes than meta/rtcn_collection.json asked for)"
LICENSE_HELP = "license identifier for the card (https://huggingface.co/docs/hub/repositories-licenses)"
PRIVATE_HELP = "create the repository as private"
UNSEEN_HELP = "metrics.json of `rtcn eval` watching arms the policy never trained on, for the card's unseen-arm rows"
TAGS = {"tags": {"nargs": "*"}}


def handle_push(args: argparse.Namespace) -> None:
    from rtcn.hub.push import push_dataset

    url = push_dataset(config_from_args(PushConfig, args))
    print(f"pushed {args.root} to {url}")


def handle_card(args: argparse.Namespace) -> None:
    from rtcn.data.locate import locate_dataset
    from rtcn.hub.dataset_card import write_dataset_card

    if args.root is None:  # a Hub dataset: download it (or use the cache), and name it by its repo id
        repo_id, root = locate_dataset(None, args.repo_id)
    else:  # a local one: the card names the repo id it will be pushed under
        repo_id, root = args.repo_id or f"USER/{args.root.name}", args.root
    path = write_dataset_card(root, CardConfig(repo_id=repo_id, license=args.license), args.out, args.allow_partial)
    print(f"wrote the dataset card to {path}")


def handle_push_policy(args: argparse.Namespace) -> None:
    from rtcn.hub.policy_push import push_policy

    url = push_policy(config_from_args(PolicyPushConfig, args))
    print(f"pushed {args.checkpoint} to {url}")


def handle_export_policy(args: argparse.Namespace) -> None:
    from rtcn.hub.policy_export import export_policy

    out = export_policy(config_from_args(PolicyExportConfig, args))
    print(f"exported {args.checkpoint} to {out} (card: {out / 'README.md'})")


def register(subparsers: argparse._SubParsersAction) -> None:
    push = add_command(
        subparsers,
        "push",
        "publish a collected dataset on the Hugging Face Hub, with its card",
        "Check that the dataset is finalized and complete, then upload data/, meta/ and videos/ with "
        "LeRobotDataset.push_to_hub, its card as README.md, and tag the v3.0 revision LeRobot loads. "
        "Needs a write token (`hf auth login`).",
    )
    add_config_flags(
        push,
        PushConfig,
        {
            "root": "local dataset folder written by `rtcn collect` (what is uploaded)",
            "repo_id": "Hub dataset to create or update, USER/NAME",
            "private": PRIVATE_HELP,
            "branch": "push to this branch (created if missing) instead of main",
            "tags": "extra card tags besides LeRobot's and rtcn's",
            "license": LICENSE_HELP,
            "allow_partial": PARTIAL_HELP,
        },
        **TAGS,
    )
    push.set_defaults(func=handle_push)

    card = add_command(
        subparsers,
        "card",
        "write a dataset's Hub card locally, exactly as `rtcn push` uploads it",
        "Render the dataset card from the dataset's own files (the card `rtcn push` uploads), without pushing.",
    )
    card.add_argument("--root", type=Path, default=None, metavar="DIR", help=ROOT_HELP)
    card.add_argument(
        "--repo-id",
        default=None,
        metavar="USER/NAME",
        help="dataset repo id USER/NAME, the one the card names; alone, the dataset is downloaded into LeRobot's "
        "cache (offline: the cached copy); with --root, only that name (unset: USER/<root folder name>, the "
        "placeholder for where it will be pushed)",
    )
    card.add_argument(
        "--out",
        "--output",
        dest="out",
        type=Path,
        default=None,
        help=f"{OUT_HELP}: the card file; unset: <root>/README.md",
    )
    card.add_argument("--license", default=CardConfig.license, help=LICENSE_HELP)
    card.add_argument("--allow-partial", action="store_true", help=PARTIAL_HELP)
    card.set_defaults(func=handle_card)

    policy = add_command(
        subparsers,
        "push-policy",
        "publish a trained tcn checkpoint on the Hugging Face Hub, with its card",
        "Load the checkpoint, then push the policy, its processors and train_config.json with LeRobot's hub "
        "mixin, and a model card from its config, its train.log and (with --metrics) the `rtcn eval` errors.",
    )
    add_config_flags(
        policy,
        PolicyPushConfig,
        {
            "checkpoint": "lerobot-train output dir, a checkpoints/<step> dir, its pretrained_model/ folder, "
            "or a Hub model repo id",
            "repo_id": "Hub model repository to create or update, USER/NAME",
            "metrics": "metrics.json of `rtcn eval`, for the card",
            "unseen_metrics": UNSEEN_HELP,
            "dataset_repo_id": "Hub dataset the policy trained on, named and linked on the card; unset: the repo "
            "id in its train_config.json, linked only if lerobot-train read it from the Hub (no local root)",
            "private": PRIVATE_HELP,
            "tags": "extra card tags besides lerobot's and rtcn's",
            "license": LICENSE_HELP,
        },
        **TAGS,
    )
    policy.set_defaults(func=handle_push_policy)

    export = add_command(
        subparsers,
        "export-policy",
        "copy a trained tcn checkpoint into a standalone folder with its model card",
        "Load the checkpoint, then write its policy, processors and train_config.json into OUT with a README.md "
        "model card (the card push-policy would upload) naming the recipe that made it.",
    )
    add_config_flags(
        export,
        PolicyExportConfig,
        {
            "checkpoint": "lerobot-train output dir, a checkpoints/<step> dir, its pretrained_model/ folder, "
            "or a Hub model repo id",
            "out": f"{OUT_HELP} for the exported policy (replaced)",
            "repo_id": "the name the card gives the policy, USER/NAME",
            "metrics": "metrics.json of `rtcn eval` of this checkpoint, for the card",
            "unseen_metrics": UNSEEN_HELP,
            "recipe": "the command that made the checkpoint, shown on the card",
        },
        out={"metavar": "DIR"},
    )
    export.set_defaults(func=handle_export_policy)
