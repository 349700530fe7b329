"""What the live-filter benchmarks share: a policy watching a dataset's episodes, and how to name that dataset.

Benchmark code, not library code (as results.py).
"""

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from rtcn.data.episodes import EpisodeReader
from rtcn.data.index import DatasetIndex, read_index
from rtcn.data.locate import read_collection
from rtcn.policies.tcn.inference import TCNRunner, load_tcn
from rtcn.pretrained import DEFAULT_POLICY


def watch_parser(doc: str, targets: list[str]) -> argparse.ArgumentParser:
    """--root, --policy (default: the shipped one), --episodes (default: all) and --targets (default `targets`)."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", type=Path, required=True)
    parser.add_argument("--policy", default=os.path.relpath(DEFAULT_POLICY))
    parser.add_argument("--episodes", type=int, nargs="+", default=None, help="source episodes (default: all)")
    parser.add_argument("--targets", nargs="+", default=targets)
    return parser


@dataclass
class Watch:
    """The dataset, the policy and the episodes a benchmark's policy watches."""

    index: DatasetIndex
    runner: TCNRunner
    reader: EpisodeReader
    episodes: list[int]

    @classmethod
    def open(cls, args: argparse.Namespace) -> "Watch":
        index = read_index(args.root, None)
        return cls(index, load_tcn(args.policy), EpisodeReader(index), args.episodes or list(range(len(index.robots))))

    @property
    def gripper(self) -> float:
        """The policy's held gripper command, as the eval and the env give robot B."""
        return float(self.runner.policy.config.held_gripper)

    def dataset_phrase(self) -> str:
        """The collection's settings, as recorded (robots, episodes, frames, size, seed, embodiment)."""
        made = read_collection(self.index.root) or {}
        keys = ("robots", "episodes", "frames", "image_size", "seed", "embodiment")
        return "; ".join(
            f"{k} {' '.join(made[k]) if isinstance(made[k], list) else made[k]}" for k in keys if k in made
        )
