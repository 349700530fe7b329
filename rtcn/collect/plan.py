"""A collection's plan: its episodes, robot-major, each with the seed, gripper and link scales it draws."""

from dataclasses import dataclass

import numpy as np

from rtcn.configs.collect import CollectConfig
from rtcn.robots import GRIPPERS, OWN_GRIPPERS, robot_index
from rtcn.sim.embodiment import draw_link_scales


@dataclass(frozen=True)
class EpisodeJob:
    robot: str
    episode: int  # index among this robot's episodes

    def seed(self, collection_seed: int, draw: int = 0) -> int:
        """Per-episode seed: independent of worker count and of which other robots are collected. Draw k > 0 is
        the episode drawn again after its arm did not follow draw k - 1 (rtcn.path_following); draw 0 is the
        seed every collection before those redraws used."""
        entropy = [collection_seed, robot_index(self.robot), self.episode] + ([3, draw] if draw else [])
        return int(np.random.SeedSequence(entropy).generate_state(1)[0])

    def gripper(self, config: "CollectConfig") -> str:
        """The episode's gripper: the arm's own, or with `--grippers mixed` one drawn from its seed."""
        if config.grippers == "own":
            return OWN_GRIPPERS[self.robot]
        seq = np.random.SeedSequence([config.seed, robot_index(self.robot), self.episode, 1])
        return GRIPPERS[np.random.default_rng(seq).integers(len(GRIPPERS))]

    def link_scales(self, config: "CollectConfig", draw: int = 0) -> list[float] | None:
        """With `--embodiment scaled`, the episode's link scales drawn from its seed (rtcn.sim.embodiment); a
        redraw (`draw` > 0, see `seed`) gets an arm of its own too."""
        if config.embodiment == "own":
            return None
        seq = np.random.SeedSequence([config.seed, robot_index(self.robot), self.episode, 2] + ([draw] if draw else []))
        return draw_link_scales(np.random.default_rng(seq))

    @property
    def name(self) -> str:
        return f"ep_{self.robot}_{self.episode:05d}"

    def __str__(self) -> str:
        return f"{self.robot} episode {self.episode}"


def _split(jobs: list[EpisodeJob], n: int) -> list[list[EpisodeJob]]:
    """Contiguous chunks, so joined chunks keep the robot-major episode order."""
    bounds = np.linspace(0, len(jobs), n + 1).round().astype(int)
    return [jobs[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


def plan_jobs(config: CollectConfig) -> list[EpisodeJob]:
    """This shard's episodes, robot-major; shards are contiguous slices of the whole plan."""
    jobs = [EpisodeJob(robot, ep) for robot in config.robots for ep in range(config.episodes)]
    return _split(jobs, config.num_shards)[config.shard]
