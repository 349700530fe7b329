"""What lets a collection be stopped and continued: one collector per root, the plan a resume must repeat, and
the finished episode parts it keeps."""

import contextlib
import fcntl
import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rtcn.collect.plan import EpisodeJob
from rtcn.collect.recorder import EPISODE_FILE
from rtcn.configs.collect import PLAN_FILE, CollectConfig
from rtcn.data.locate import read_collection
from rtcn.data.merge import differing_setting
from rtcn.errors import RtcnError
from rtcn.output_dir import sync_dir, sync_tree


@contextlib.contextmanager
def lock(parts: Path) -> Iterator[None]:
    """One collector per root; the kernel drops the lock with the process, even after SIGKILL."""
    with open(parts / "lock", "a") as handle:  # "a": taking the lock changes nothing on disk
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RtcnError(f"another rtcn collect is writing to {parts.parent}; wait for it or stop it") from None
        yield


def finished_parts(parts: Path, jobs: list[EpisodeJob]) -> dict[EpisodeJob, dict[str, Any]]:
    """The tracking records of the jobs whose parts are already written (by an earlier run), by job."""
    return {
        job: json.loads((parts / job.name / EPISODE_FILE).read_text()) for job in jobs if (parts / job.name).is_dir()
    }


def check_plan(parts: Path, config: CollectConfig) -> None:
    """Write the plan on the first run; on a resume, refuse settings that differ from it."""
    plan = parts / PLAN_FILE
    if plan.is_file():
        diff = differing_setting(json.loads(plan.read_text()), config.settings())
        if diff is not None:
            raise RtcnError(f"--resume with different settings: {diff}; repeat the original arguments")
        return
    tmp = plan.with_suffix(".tmp")
    tmp.write_text(json.dumps(config.settings(), indent=2))
    sync_tree(tmp)
    os.replace(tmp, plan)
    sync_dir(parts)


def check_finished(config: CollectConfig, root: Path) -> None:
    """A resume of a finished collection: the same settings or a clear refusal."""
    recorded = read_collection(root)
    if recorded is None:
        raise RtcnError(f"--resume: {root} is a dataset, but not one `rtcn collect` wrote; choose a new --root")
    wanted = config.settings()
    recorded = {"shard": 0, "num_shards": 1, "episodes": recorded.get("episodes_per_robot")} | {
        k: v for k, v in recorded.items() if k in wanted
    }
    diff = differing_setting(recorded, config.settings())
    if diff is not None:
        raise RtcnError(f"--resume with different settings: {diff}; repeat the original arguments")
