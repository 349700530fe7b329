"""A whole collection (`collect_dataset`): plan, record, join the parts into the dataset, with the collection
meta it records (meta/rtcn_collection.json)."""

import shutil
import sys
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from rtcn import __version__
from rtcn.collect.plan import plan_jobs
from rtcn.collect.pool import record_jobs
from rtcn.collect.recorder import MAX_DRAWS
from rtcn.collect.resume import check_finished, check_plan, finished_parts, lock
from rtcn.configs.collect import MIN_IMAGE_SIZE, PARTS_DIR, PLAN_FILE, CollectConfig
from rtcn.data.locate import is_dataset
from rtcn.data.merge import aggregate_into, redraw_summary, tracking_summary
from rtcn.output_dir import sync_dir
from rtcn.path_following import BOX_MARGIN_M, MAX_SPEED_M_S, MAX_TRACKING_M, SETTLE_S
from rtcn.robots import ARM_JOINTS, WORKSPACE
from rtcn.workers import worker_count


def collect_dataset(
    config: CollectConfig,
    show_progress: bool = True,
    resume: bool = False,
    verbose: bool = False,
    write: bool = True,
) -> Path:
    """Collect this shard's episodes (all of them by default) into `config.root`; return the dataset root.

    `write=False` does everything but the writing: the same checks, plan, worker processes, simulators,
    randomization, rendering and frame assembly, each episode's frames dropped once recorded; nothing is
    created under `config.root` (benchmarks/collect_speed.py times this as the floor of a collection).
    """
    config.validate(resume)
    check_spec_arms(config)
    # Unset workers: one per core (the eval's rule); the count that runs is the one meta/rtcn_collection.json records.
    config = replace(config, workers=worker_count(config.workers, len(plan_jobs(config))))
    root = Path(config.root)
    parts = root / PARTS_DIR
    if not write:
        record_jobs(config, plan_jobs(config), parts, {}, show_progress, verbose, write=False)
        return root
    if resume and is_dataset(root) and not (parts / PLAN_FILE).is_file():
        check_finished(config, root)
        shutil.rmtree(parts, ignore_errors=True)  # the parts of a run killed after it completed (below)
        print(f"{root} is already complete; nothing to collect", file=sys.stderr)
        return root
    parts.mkdir(parents=True, exist_ok=True)
    with lock(parts):
        check_plan(parts, config)
        for stale in parts.glob("tmp_*"):  # episodes that were being written when the last run died
            shutil.rmtree(stale, ignore_errors=True)
        jobs = plan_jobs(config)
        finished = record_jobs(config, jobs, parts, finished_parts(parts, jobs), show_progress, verbose)
        tracking = [finished[job] for job in jobs]
        meta = _collection_meta(config, tracking)
        # validated and synced, under a `join` bar after the recording one
        aggregate_into([parts / job.name for job in jobs], config.repo_id, root, meta, verbose, show_progress)
        # The collection is complete the moment its plan is gone; the parts left after a kill here are
        # deleted by a resume, which finds a finished dataset.
        (parts / PLAN_FILE).unlink()
        sync_dir(parts)
    shutil.rmtree(parts)
    return root


def check_spec_arms(config: CollectConfig) -> None:
    """Build each arm of the collection's specs once, unrendered, before any worker starts: a spec robosuite
    cannot build, or whose joints disagree with its model, is one RtcnError here rather than a failed episode."""
    from rtcn.sim.env import ArmSim

    for spec in config.arm_specs:
        ArmSim(spec["name"], [], MIN_IMAGE_SIZE, render=False).close()


def _collection_meta(config: CollectConfig, episode_tracking: list[dict[str, Any]]) -> dict[str, Any]:
    meta = asdict(config)
    del meta["root"]  # a local path: it would go public with the dataset
    meta["episodes_per_robot"] = meta.pop("episodes")
    meta["rtcn_version"] = __version__
    meta["workspace"] = {"low": list(WORKSPACE.low), "high": list(WORKSPACE.high), "frame": "world", "unit": "m"}
    meta["controller"] = {
        "type": "OSC_POSE",
        "input_type": "absolute",
        "input_ref_frame": "world",
        "kp": config.kp,
        "orientation": "held at the home pose (gripper down)",
    }
    # observation.state has 7 joint slots for every arm; the first `arm_joints[robot]` are real, the rest 0. A
    # generated arm's count is its episode's: the length of `arm_design.links` in its tracking record.
    meta["arm_joints"] = {robot: ARM_JOINTS[robot] for robot in config.robots if robot in ARM_JOINTS}
    meta["tracking_error_cm"] = tracking_summary(episode_tracking)
    meta["path_following"] = {  # the bounds every accepted episode kept (rtcn.path_following)
        "settle_s": SETTLE_S,
        "max_tracking_cm": 100 * MAX_TRACKING_M,
        "max_speed_m_s": MAX_SPEED_M_S,
        "box_margin_cm": 100 * BOX_MARGIN_M,
        "max_draws": MAX_DRAWS,
    }
    meta["redrawn"] = redraw_summary(episode_tracking)
    meta["episode_tracking_cm"] = episode_tracking
    return meta
