"""Generated arms' designs: the random kinematic parameters of a new manipulator per episode (`rtcn collect
--embodiment random`), so that a reader trained on them has seen thousands of arms rather than six.

A design is 5 to 7 revolute joints in one of three chains (yaw-pitch-pitch-pitch-roll; a 6-joint arm with a
rolling forearm; a 7-joint shoulder-roll-elbow-roll-wrist arm), each link a capsule, box or cylinder of random
length, radius and colour, with random sideways offsets at shoulder and elbow, on a random pedestal, carrying a
random gripper. Light on purpose (numpy only): the plan draws designs; rtcn.sim.generated_arm builds them.
"""

import json
from dataclasses import asdict, dataclass

import numpy as np

from rtcn.errors import RtcnError
from rtcn.robots import ALL_GRIPPERS

# Each chain, base to flange: "yaw" turns about the vertical (the link's own axis), "pitch" bends the arm in its
# plane, "roll" turns about the link's own axis. Index = number of joints - 5.
CHAINS: dict[int, tuple[str, ...]] = {
    5: ("yaw", "pitch", "pitch", "pitch", "roll"),
    6: ("yaw", "pitch", "pitch", "roll", "pitch", "roll"),
    7: ("yaw", "pitch", "roll", "pitch", "roll", "pitch", "roll"),
}
SHAPES = ("capsule", "box", "cylinder")
# Ranges every design draws from (metres). Upper arm + forearm 0.72-0.92 m: enough to reach the workspace's far
# corners from where the base stands (robosuite's table placement, x = -0.56), gripper down.
UPPER_ARM_M = (0.34, 0.48)
REACH_M = (0.72, 0.92)
SHOULDER_M = (0.06, 0.16)  # the yaw joint's body, up to the shoulder's pitch axis
WRIST_M = (0.06, 0.14)  # last pitch axis to the flange
LINK_RADIUS_M = (0.025, 0.06)
SIDE_OFFSET_M = (0.0, 0.12)  # sideways (y) step at shoulder and elbow, UR style; sign drawn too
PEDESTAL_HEIGHT_M = (0.75, 0.95)  # floor to the arm's base; the table top is at 0.85
PEDESTAL_RADIUS_M = (0.08, 0.16)


@dataclass(frozen=True)
class LinkDesign:
    """One joint's body: how it turns, how long it is up to the next joint, and how it looks."""

    kind: str  # "yaw", "pitch" or "roll"
    length: float  # to the next joint (m)
    radius: float
    shape: str  # one of SHAPES
    side: float  # sideways offset of the next joint (m; pitch joints only, else 0)
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class ArmDesign:
    """Everything that makes a generated arm: written to the episode's record, rebuilt from it."""

    links: tuple[LinkDesign, ...]
    pedestal_height: float
    pedestal_radius: float
    pedestal_shape: str  # "cylinder" or "box"
    pedestal_rgba: tuple[float, float, float, float]
    gripper: str  # one of rtcn.robots.ALL_GRIPPERS

    @property
    def joints(self) -> int:
        return len(self.links)

    def record(self) -> dict:
        return asdict(self)

    @classmethod
    def from_record(cls, record: dict) -> "ArmDesign":
        try:
            links = tuple(LinkDesign(**{**link, "rgba": tuple(link["rgba"])}) for link in record["links"])
            fields = {k: v for k, v in record.items() if k != "links"}
            return cls(links=links, **{**fields, "pedestal_rgba": tuple(fields["pedestal_rgba"])})
        except (KeyError, TypeError) as err:
            raise RtcnError(f"not a generated arm's design: {json.dumps(record)[:200]} ({err})") from None


def _rgba(rng: np.random.Generator) -> tuple[float, float, float, float]:
    return (*(round(float(c), 3) for c in rng.uniform(0.05, 1.0, size=3)), 1.0)


def draw_arm_design(rng: np.random.Generator, grippers: tuple[str, ...] = ALL_GRIPPERS) -> ArmDesign:
    """A random arm: chain, link lengths (upper arm and forearm summing to REACH_M), radii, shapes, offsets,
    colours, pedestal and gripper."""
    joints = int(rng.integers(5, 8))
    chain = CHAINS[joints]
    upper = rng.uniform(*UPPER_ARM_M)
    fore = rng.uniform(*REACH_M) - upper
    radius = rng.uniform(*LINK_RADIUS_M)
    # Lengths per joint body, by what follows it: shoulder, upper arm (halved around a roll), forearm (halved
    # around a roll), wrist, flange.
    pitches = [i for i, kind in enumerate(chain) if kind == "pitch"]
    lengths = np.zeros(joints)
    lengths[0] = rng.uniform(*SHOULDER_M)
    spans = [upper, fore]
    for span, (a, b) in zip(spans, zip(pitches[:2], pitches[1:3], strict=True), strict=True):
        lengths[a:b] = span / (b - a)  # a roll inside the span splits it evenly
    lengths[pitches[2]] = rng.uniform(*WRIST_M)
    lengths[pitches[2] + 1 :] = rng.uniform(0.01, 0.04)
    links = []
    for i, kind in enumerate(chain):
        side = 0.0
        if kind == "pitch" and i in pitches[:2]:
            side = float(rng.choice([-1, 1]) * rng.uniform(*SIDE_OFFSET_M))
        shrink = 1.0 - 0.5 * i / joints  # links thin towards the wrist
        links.append(
            LinkDesign(
                kind=kind,
                length=round(float(lengths[i]), 4),
                radius=round(float(radius * shrink * rng.uniform(0.85, 1.15)), 4),
                shape=str(rng.choice(SHAPES)),
                side=round(side, 4),
                rgba=_rgba(rng),
            )
        )
    return ArmDesign(
        links=tuple(links),
        pedestal_height=round(float(rng.uniform(*PEDESTAL_HEIGHT_M)), 4),
        pedestal_radius=round(float(rng.uniform(*PEDESTAL_RADIUS_M)), 4),
        pedestal_shape=str(rng.choice(["cylinder", "box"])),
        pedestal_rgba=_rgba(rng),
        gripper=str(rng.choice(grippers)),
    )
