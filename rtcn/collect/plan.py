"""A collection's plan: its episodes, robot-major, each with the seed and the arm (gripper, link scales or a
generated design) it draws."""

from dataclasses import dataclass

import numpy as np

from rtcn.configs.collect import MIX_BLOCK, CollectConfig
from rtcn.robots import GENERATED, GRIPPERS, OWN_GRIPPERS, WORKSPACE, robot_index
from rtcn.sim.arm_design import ArmDesign, draw_arm_design
from rtcn.sim.cameras import CameraSpec, draw_rig
from rtcn.sim.embodiment import draw_link_scales


@dataclass(frozen=True)
class EpisodeArm:
    """The arm an episode shows: the robot its frames name, its gripper, and what makes it an arm of its own
    (rescaled links, or a generated design; neither: the arm as robosuite builds it)."""

    robot: str
    gripper: str
    link_scales: list[float] | None = None
    design: ArmDesign | None = None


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

    def embodiment(self, config: "CollectConfig") -> str:
        """How this episode's arm is built: `--embodiment`, or with `mix` its place in its block of MIX_BLOCK
        (the block's order drawn from the seed; the same for every draw); a Generated slot is always generated."""
        if self.robot == GENERATED:
            return "random"
        if config.embodiment != "mix":
            return config.embodiment
        block, place = divmod(self.episode, len(MIX_BLOCK))
        seq = np.random.SeedSequence([config.seed, robot_index(self.robot), block, 5])
        return MIX_BLOCK[np.random.default_rng(seq).permutation(len(MIX_BLOCK))[place]]

    def arm(self, config: "CollectConfig", draw: int = 0) -> EpisodeArm:
        """The arm of draw `draw`: rescaled links (rtcn.sim.embodiment) or a generated design
        (rtcn.sim.arm_design) are drawn from the episode's seed, and a redraw (`draw` > 0, see `seed`) gets an
        arm of its own too."""
        kind = self.embodiment(config)
        if kind == "own":
            return EpisodeArm(self.robot, self.gripper(config))
        tag = {"scaled": 2, "random": 4}[kind]
        rng = np.random.default_rng(
            np.random.SeedSequence([config.seed, robot_index(self.robot), self.episode, tag] + ([draw] if draw else []))
        )
        if kind == "scaled":
            return EpisodeArm(self.robot, self.gripper(config), link_scales=draw_link_scales(rng))
        design = draw_arm_design(rng)
        return EpisodeArm(GENERATED, design.gripper, design=design)

    def rig(self, config: "CollectConfig", draw: int = 0) -> dict[str, CameraSpec] | None:
        """With `--camera-rig random`, the episode's cameras drawn from its seed (a redraw gets its own)."""
        if config.camera_rig == "named":
            return None
        seq = np.random.SeedSequence([config.seed, robot_index(self.robot), self.episode, 6] + ([draw] if draw else []))
        centre = (np.asarray(WORKSPACE.low) + np.asarray(WORKSPACE.high)) / 2
        return draw_rig(np.random.default_rng(seq), config.cameras_per_episode, centre)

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
