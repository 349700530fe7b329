"""The ground-truth-replay floor, computed once per (dataset, episode, target robot, fps, held gripper, lead).

The floor is robot B replaying robot A's *true* path without rendering: it depends on the episode's recorded
path, the target, the frame rate, the gripper command B holds and the lead it is commanded with (the
compensated floor at the arm's lead, the uncompensated one at 0), never on the policy under test. `rtcn compare`
evaluates several policies on the same episodes, so it shares one cache across its runs (and keeps it as
OUT/floor_cache.json, so a rerun skips them too); `rtcn eval` alone uses a fresh in-memory one. With
`--workers`, each worker process starts from a copy of the cache and hands the floors it replayed back to it.
"""

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtcn.errors import RtcnError
from rtcn.sim.replay import SimPool, replay_trajectory

FLOOR_CACHE_FILE = "floor_cache.json"
# Bump when the replay's physics or control changes, so old files are not reused; 2: the lead joined the key.
CACHE_VERSION = 2


@dataclass(frozen=True)
class FloorKey:
    """What a floor depends on. The path's digest stands for the dataset's episode content, so a dataset
    re-collected under the same repo id and episode number does not reuse stale floors."""

    repo_id: str
    episode: int
    target: str
    fps: int
    held_gripper: float
    lead: float  # frames ahead on the path B is commanded (rtcn.sim.lead); 0: uncompensated
    path_sha256: str

    @classmethod
    def of(
        cls, repo_id: str, episode: int, target: str, fps: int, held_gripper: float, lead: float, true: np.ndarray
    ) -> "FloorKey":
        digest = hashlib.sha256(np.ascontiguousarray(true, dtype=np.float64).tobytes()).hexdigest()
        return cls(repo_id, int(episode), target, int(fps), float(held_gripper), float(lead), digest)

    def name(self) -> str:
        return (
            f"{self.repo_id}|ep{self.episode}|{self.target}|{self.fps}fps|gripper{self.held_gripper!r}"
            f"|lead{self.lead!r}|{self.path_sha256}"
        )


class FloorCache:
    """Achieved paths of floor replays by `FloorKey`; with `path`, read from and written back to that file."""

    def __init__(self, path: Path | None = None) -> None:
        self.path = None if path is None else Path(path)
        self.replays = 0  # floors this cache computed (the rest it answered from memory or the file)
        self._achieved: dict[str, np.ndarray] = {}
        self._replayed: list[str] = []  # names of the floors replayed since the last `hand_over`
        if self.path is not None and self.path.is_file():
            self._achieved = _read(self.path)

    @classmethod
    def holding(cls, floors: dict[str, np.ndarray]) -> "FloorCache":
        """An in-memory cache that already holds `floors` (another cache's `known()`), for a worker process."""
        cache = cls()
        cache._achieved = dict(floors)
        return cache

    def known(self) -> dict[str, np.ndarray]:
        """Every floor held, by key name."""
        return dict(self._achieved)

    def hand_over(self) -> dict[str, np.ndarray]:
        """The floors replayed since the last call, for `add_replayed` of the cache this one was copied from."""
        floors = {name: self._achieved[name] for name in self._replayed}
        self._replayed.clear()
        return floors

    def add_replayed(self, floors: dict[str, np.ndarray]) -> None:
        """Keep the floors another process replayed for this cache (its `hand_over`), counted as replays."""
        self._achieved.update(floors)
        self.replays += len(floors)

    def __len__(self) -> int:
        return len(self._achieved)

    def achieved(self, key: FloorKey, true: np.ndarray, image_size: int, pool: SimPool | None = None) -> np.ndarray:
        """Robot `key.target`'s achieved path replaying `true`, replayed only the first time `key` is asked
        (on `pool`'s simulator when given)."""
        name = key.name()
        if name not in self._achieved:
            gripper = np.full(len(true), key.held_gripper)
            replay = replay_trajectory(key.target, true, gripper, [], image_size, fps=key.fps, lead=key.lead, pool=pool)
            self._achieved[name] = replay.achieved
            self._replayed.append(name)
            self.replays += 1
        return self._achieved[name]

    def save(self) -> None:
        """Write the file (atomically: an interrupted write leaves the previous one), if the cache has one."""
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        data = {"version": CACHE_VERSION, "floors": {k: v.tolist() for k, v in self._achieved.items()}}
        tmp = self.path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(data))
        os.replace(tmp, self.path)


def _read(path: Path) -> dict[str, np.ndarray]:
    """The file's floors; none from a file of another cache version (they are recomputed and overwritten)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise RtcnError(f"cannot read the floor cache {path} ({err}); delete it to recompute the floors") from err
    if not isinstance(data, dict) or data.get("version") != CACHE_VERSION:
        return {}
    return {k: np.asarray(v, dtype=np.float64).reshape(-1, 3) for k, v in data["floors"].items()}
