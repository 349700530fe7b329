"""The files that say what a folder is: a LeRobot dataset, an rtcn collection, or one still being written.

A leaf of `rtcn.data`: `locate` (which finds datasets) and `validate` (which checks them) both read these
markers, so they live below both and neither has to import the other for them.
"""

import json
from pathlib import Path
from typing import Any

from rtcn.errors import RtcnError
from rtcn.robots import register_recorded_arms

# LeRobot's lerobot.datasets.utils.INFO_PATH (tests/test_light_start.py checks they agree), not imported: that
# module loads torch and all of LeRobot's dataset code, which `rtcn collect`'s argument checks do not need.
INFO_PATH = "meta/info.json"
COLLECTION_PATH = "meta/rtcn_collection.json"  # written by rtcn.collect next to LeRobot's meta/info.json
UNFINISHED_PATH = ".parts/plan.json"  # rtcn.collect's plan: there from the start of a collection to its end


def is_unfinished_collection(root: Path) -> bool:
    return (Path(root) / UNFINISHED_PATH).is_file()


def is_dataset(root: Path) -> bool:
    """True when `root` holds LeRobot's meta/info.json (a dataset, finalized or being written)."""
    return (Path(root) / INFO_PATH).is_file()


def read_collection(root: Path) -> dict[str, Any] | None:
    """meta/rtcn_collection.json as the collector wrote it, or None when `root` has none."""
    path = Path(root) / COLLECTION_PATH
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:  # cut short, or overwritten with bytes
        raise RtcnError(f"{path} is not valid JSON ({err}); collect the dataset again with `rtcn collect`") from None
    if not isinstance(record, dict):
        raise RtcnError(f"{path} is not a collection record (a JSON object); collect the dataset again")
    return record


def register_collection_arms(root: Path, record: dict[str, Any] | None = None) -> list[str]:
    """Register the arms of the specs the collection at `root` recorded (`rtcn collect --arm-spec`), so that its
    episodes' robots are known without the spec files; the names registered (none for a dataset without).
    `record`: its meta/rtcn_collection.json when the caller has read it already."""
    record = (read_collection(root) if record is None else record) or {}
    specs = record.get("arm_specs", [])
    if not isinstance(specs, list):
        raise RtcnError(f"{Path(root) / COLLECTION_PATH}: 'arm_specs' must be a list of arm specs, got {specs!r}")
    return register_recorded_arms(specs)


def collection_embodiment(record: dict[str, Any]) -> str:
    """How the collection built its arms (`rtcn collect --embodiment`); a record from before the flag existed
    built every arm as robosuite does ("own")."""
    return record.get("embodiment", "own")


def collection_robots(record: dict[str, Any], root: Path) -> list[str]:
    """The arms the collection at `root` recorded, or one RtcnError when its record lacks them (edited by hand)."""
    if not isinstance(record.get("robots"), list):
        raise RtcnError(
            f"{Path(root) / COLLECTION_PATH} lacks 'robots' (the arms it recorded, a list): restore the file as "
            "`rtcn collect` wrote it, or collect the dataset again"
        )
    return record["robots"]
