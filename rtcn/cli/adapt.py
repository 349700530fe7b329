"""`rtcn adapt`: fine-tune a policy on a few labelled episodes of a new arm (rtcn.runs.adapt), in lerobot-train."""

import argparse

from rtcn.cli.flags import REPO_ID_HELP, ROOT_HELP, add_command, add_config_flags, config_from_args
from rtcn.configs.adapt import AdaptConfig


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "adapt",
        help="fine-tune a policy on a few labelled episodes of a new arm (lerobot-train --policy.path)",
        description="Fine-tune POLICY inside lerobot-train on the labelled frames of --episodes of the dataset (its "
        "other episodes are not read), and write OUT/pretrained_model, which `rtcn eval --policy` loads.",
    )
    add_config_flags(
        p,
        AdaptConfig,
        {
            "policy": "the policy to adapt: a run folder, checkpoints/<step>, its pretrained_model/, or a Hub model "
            "repo id USER/NAME",
            "root": ROOT_HELP,
            "repo_id": REPO_ID_HELP,
            "episodes": "the labelled episodes to train on (indices into the dataset)",
            "out": "new folder for the lerobot-train run; OUT/pretrained_model is the adapted policy",
            "steps": "optimizer steps",
            "batch_size": "samples per step",
            "lr": "peak learning rate (unset: a tenth of the policy's own)",
            "frames": "labelled frames per episode, evenly spaced (unset: every frame)",
            "num_workers": "lerobot-train data loader processes",
            "pixel_labels": "a JSON file of clicked gripper pixels (docs/policy.md) that train the keypoint reader in "
            "place of the dataset's labels",
        },
        episodes={"metavar": "E"},
        root={"metavar": "DIR"},
        repo_id={"metavar": "USER/NAME"},
        pixel_labels={"metavar": "FILE"},
    )
    p.set_defaults(func=handle_adapt)


def handle_adapt(args: argparse.Namespace) -> None:
    from rtcn.runs.adapt import plan_adapt, run_adapt

    plan = plan_adapt(config_from_args(AdaptConfig, args))
    run_adapt(plan, quiet=not args.verbose)
    print(plan.summary())
