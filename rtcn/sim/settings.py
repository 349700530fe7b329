"""The simulator settings a command takes as flags, with their checks: the controller gain, how the arm
looks and how finely it is drawn, the randomization schedule and parts.

Light on purpose (no robosuite or MuJoCo), so that `rtcn collect --help` and a bad value answer at once;
rtcn.sim.env and rtcn.sim.randomization, which act on them, import them from here.
"""

from dataclasses import dataclass

from rtcn.errors import RtcnError

# OSC gain: kp 1500 tracks a smooth path to ~0.5-0.8 cm mean (kp 500: 1.1-1.9 cm, mostly lag); see docs/RESULTS.md for per-robot numbers.
DEFAULT_KP = 1500.0
# How the arm looks in the images: as rendered, or as its segmentation mask composited in one flat colour
# (robot, gripper and mount), the Shadow way of hiding an arm's appearance (../shared/ANCHORS.md).
ROBOT_APPEARANCES = ("rendered", "silhouette")
# How finely the arms are drawn: from a fifth of their visual triangles (rtcn.sim.meshes), or robosuite's own.
MESH_DETAILS = ("simplified", "full")


@dataclass(frozen=True)
class RandomizeSchedule:
    """When to re-randomize: every frame, every N frames, or never (`every` = 0)."""

    every: int

    @classmethod
    def parse(cls, text: str) -> "RandomizeSchedule":
        """Parse `every-frame`, `every:N` or `none`."""
        if text == "every-frame":
            return cls(1)
        if text == "none":
            return cls(0)
        if text.startswith("every:"):
            try:
                n = int(text.removeprefix("every:"))
            except ValueError:
                n = 0
            if n > 0:
                return cls(n)
        raise RtcnError(f"unknown randomize mode {text!r}; valid: every-frame, every:N (N >= 1), none")

    def due(self, frame: int) -> bool:
        return self.every > 0 and frame % self.every == 0


DEFAULT_PARTS = ("colours", "lighting", "camera")
# What rtcn.sim.randomization.DomainRandomizer can perturb.
PARTS = (*DEFAULT_PARTS, "colours-per-camera", "textures")


def check_parts(parts: list[str]) -> list[str]:
    """The randomization parts, each checked against `PARTS` (none given means no randomization at all)."""
    for part in parts:
        if part not in PARTS:
            raise RtcnError(f"unknown randomization part {part!r}; valid: {', '.join(PARTS)}")
    if {"colours", "colours-per-camera"} <= set(parts):
        raise RtcnError("randomization parts colours and colours-per-camera exclude each other; choose one")
    return list(parts)
