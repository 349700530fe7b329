"""An arm rtcn does not list, described in a file (`rtcn collect --arm-spec FILE`): which model, how many joints,
which gripper, where it stands and its home pose.

The spec travels with the data: the collector records it in meta/rtcn_collection.json, every command that opens
the dataset registers it again (rtcn.data.locate), and the processes they spawn inherit it through
ARM_SPECS_ENV, so a spec is given once, at collection. This module only reads and checks specs; registering one
is rtcn.robots' (`register_arm`), building it robosuite's (rtcn.sim.spec_arm).
"""

import importlib.util
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from rtcn.errors import RtcnError

# The specs registered in this process, as a JSON list of records: spawned workers and subprocesses
# (lerobot-train, eval workers) inherit it and register the same arms at import (rtcn.robots).
ARM_SPECS_ENV = "RTCN_ARM_SPECS"
REQUIRED = ("name", "joints", "gripper")
OPTIONAL = ("robot", "mjcf", "base_offset", "home_qpos", "lead_frames")
MAX_JOINTS = 7  # observation.state's arm joint slots (rtcn.data.features.N_ARM_JOINTS)
# An `mjcf` path with this prefix is in robosuite's own assets (robosuite/models/assets/), wherever it is installed.
ROBOSUITE_ASSET = "robosuite:"


@dataclass(frozen=True)
class ArmSpec:
    """One arm, built either from a robot robosuite has registered (`robot`, e.g. robosuite-models' "Z1") or
    from an MJCF file in robosuite's robot-model form (`mjcf`: a `base` body, one motor per arm joint, a
    `right_hand` body the gripper mounts on, as robosuite/models/assets/robots/*/robot.xml)."""

    name: str  # the arm's name in rtcn: --robots, --targets and its episodes' tasks
    joints: int  # arm joints (the model's count is checked against it when the arm is built)
    gripper: str  # one of rtcn.robots.ALL_GRIPPERS
    robot: str | None = None  # a robosuite robot's registered name; then `name` must be the same
    # The arm's MJCF file (`mjcf_path`): absolute once loaded, or robosuite:PATH, kept so (portable with the data)
    mjcf: str | None = None
    base_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # shift from robosuite's table placement (m)
    # Home joint positions; None: solved for the gripper pointing down at the workspace's centre, as a
    # generated arm's (rtcn.sim.generated_arm.solve_home)
    home_qpos: tuple[float, ...] | None = None
    lead_frames: float | None = None  # its controller lead at 20 fps (benchmarks/controller_lag.py); None: unmeasured

    def to_record(self) -> dict[str, Any]:
        """The spec as JSON-ready data (what meta/rtcn_collection.json and ARM_SPECS_ENV hold)."""
        record = asdict(self)
        return {key: list(value) if isinstance(value, tuple) else value for key, value in record.items()}

    @classmethod
    def from_record(cls, record: Any, where: str, base_dir: Path | None = None) -> "ArmSpec":
        """A checked spec from its JSON data; `where` names the source in errors. From a file (`base_dir`, its
        folder), a relative `mjcf` path is taken from there and must name a file; a recorded spec's path is
        checked only when the arm is built (a dataset trains and evaluates as robot A without its MJCF)."""
        if not isinstance(record, dict):
            raise RtcnError(f"{where}: an arm spec is a JSON object with {', '.join(REQUIRED)}; got {record!r}")
        missing = [key for key in REQUIRED if key not in record]
        unknown = [key for key in record if key not in (*REQUIRED, *OPTIONAL)]
        if missing or unknown:
            what = f"lacks {', '.join(missing)}" if missing else f"has unknown keys {', '.join(unknown)}"
            raise RtcnError(
                f"{where} {what}; an arm spec has {', '.join(REQUIRED)} and optionally {', '.join(OPTIONAL)}"
            )
        name, joints, gripper = record["name"], record["joints"], record["gripper"]
        if not isinstance(name, str) or not name.isidentifier():
            raise RtcnError(f"{where}: name must be a Python identifier (it names a robosuite model), got {name!r}")
        if not isinstance(joints, int) or isinstance(joints, bool) or not 1 <= joints <= MAX_JOINTS:
            raise RtcnError(f"{where}: joints must be an integer in 1..{MAX_JOINTS}, got {joints!r}")
        if not isinstance(gripper, str):
            raise RtcnError(f"{where}: gripper must be a gripper's name, got {gripper!r}")
        robot, mjcf = record.get("robot"), record.get("mjcf")
        if (robot is None) == (mjcf is None):
            raise RtcnError(f"{where}: give exactly one of robot (a robosuite robot's name) and mjcf (a file)")
        if robot is not None and robot != name:
            raise RtcnError(f"{where}: an arm of robosuite's keeps its name: robot {robot!r} but name {name!r}")
        if mjcf is not None and base_dir is not None:
            mjcf = mjcf if mjcf.startswith(ROBOSUITE_ASSET) else str((base_dir / mjcf).resolve())
            if not mjcf_path(mjcf).is_file():
                raise RtcnError(f"{where}: mjcf {str(mjcf_path(mjcf))!r} is not a file")
        base_offset = _numbers(record.get("base_offset", [0.0, 0.0, 0.0]), 3, "base_offset", where)
        home = record.get("home_qpos")
        home = None if home is None else _numbers(home, joints, "home_qpos", where)
        lead = record.get("lead_frames")
        if lead is not None and _numbers([lead], 1, "lead_frames", where)[0] < 0:
            raise RtcnError(f"{where}: lead_frames must be >= 0, got {lead}")
        return cls(name, joints, gripper, robot, mjcf, base_offset, home, None if lead is None else float(lead))


def mjcf_path(mjcf: str) -> Path:
    """The file a spec's `mjcf` names: a path, or with ROBOSUITE_ASSET one in robosuite's models/assets/ of this
    installation (found without importing robosuite, which loads MuJoCo)."""
    if not mjcf.startswith(ROBOSUITE_ASSET):
        return Path(mjcf)
    package = importlib.util.find_spec("robosuite")
    return Path(next(iter(package.submodule_search_locations))) / "models" / "assets" / mjcf[len(ROBOSUITE_ASSET) :]


def _numbers(value: Any, count: int, key: str, where: str) -> tuple[float, ...]:
    ok = isinstance(value, list) and len(value) == count
    ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    if not ok:
        raise RtcnError(f"{where}: {key} must be a list of {count} finite numbers, got {value!r}")
    return tuple(float(x) for x in value)


def load_arm_spec(path: Path) -> ArmSpec:
    """The checked spec in the JSON file at `path`; one RtcnError for a missing file, bad JSON or a bad field."""
    path = Path(path)
    if not path.is_file():
        raise RtcnError(f"--arm-spec {path}: no such file")
    try:
        record = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RtcnError(f"--arm-spec {path} is not valid JSON ({err})") from None
    return ArmSpec.from_record(record, f"--arm-spec {path}", base_dir=path.parent)
