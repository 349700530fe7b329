"""Join LeRobot datasets with LeRobot's `aggregate_datasets`: collection parts, and shards (`rtcn merge`).

A join is written into a hidden folder beside its destination and moved into place with `meta/` last, so
the destination only gets LeRobot's `meta/info.json`, the mark of a dataset, once every file is there.
Shards of one `rtcn collect` plan are joined in shard order, so the result equals a one-machine collection.
"""

import contextlib
import json
import os
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from rtcn.data.locate import COLLECTION_PATH, read_collection, require_dataset
from rtcn.data.validate import Report, check_readable, validate_dataset
from rtcn.errors import RtcnError
from rtcn.output_dir import sync_dir, sync_tree

MERGING_DIR = ".merging"
DATASET_DIRS = ("data", "videos", "meta")  # moved in this order: meta/ (with info.json) comes last
# Collection settings that may differ between shards of one plan (they do not change the episodes).
SHARD_KEYS = (
    "shard",
    "num_shards",
    "workers",
    "rtcn_version",
    "tracking_error_cm",
    "episode_tracking_cm",
    "redrawn",
)
DERIVED_KEYS = ("arm_joints",)  # follows from --robots: a difference there is reported as --robots


@contextlib.contextmanager
def quiet_progress(verbose: bool = False) -> Iterator[None]:
    """Hide the `datasets` library's `Map:` bars and LeRobot's aggregate bar (warnings still show)."""
    if verbose:
        yield
        return
    import datasets

    was_enabled = datasets.is_progress_bar_enabled()
    datasets.disable_progress_bars()
    # tqdm bars write to sys.stderr as it is when they start; logging handlers keep the real stream.
    with open(os.devnull, "w") as devnull, contextlib.redirect_stderr(devnull):
        try:
            yield
        finally:
            if was_enabled:
                datasets.enable_progress_bars()


# Collection record keys whose flag has another name.
RECORD_FLAGS = {"episodes_per_robot": "episodes"}


def flag(setting: str) -> str:
    """The command-line flag of a collection setting (`image_size` -> `--image-size`)."""
    return "--" + RECORD_FLAGS.get(setting, setting).replace("_", "-")


def differing_setting(recorded: dict[str, Any], requested: dict[str, Any], ignore: tuple[str, ...] = ()) -> str | None:
    """'--name was A, now B' for the first setting that differs between two collection records, else None; a
    setting one record lacks is named as not recorded (collected before rtcn recorded it), not as None."""

    def shown(record: dict[str, Any], key: str) -> str:
        return repr(record[key]) if key in record else "not recorded (collected before rtcn recorded it)"

    for key in sorted(set(recorded) | set(requested)):
        if key not in ignore and recorded.get(key) != requested.get(key):
            return f"{flag(key)} was {shown(recorded, key)}, now {shown(requested, key)}"
    return None


def tracking_summary(episode_tracking: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per robot (in first-seen order), the mean over its episodes of each episode's tracking error `mean` and
    `p95` (cm; the per-episode records carry `rtcn.metrics.error_stats_cm`'s keys)."""
    robots = list(dict.fromkeys(e["robot"] for e in episode_tracking))
    return {
        robot: {
            stat: float(np.mean([e[stat] for e in episode_tracking if e["robot"] == robot])) for stat in ("mean", "p95")
        }
        for robot in robots
    }


def redraw_summary(episode_tracking: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per robot (in first-seen order), its episodes drawn again because the arm did not follow its path
    (rtcn.collect.recorder): how many episodes, how many draws were rejected, and by which check."""
    summary: dict[str, dict[str, Any]] = {}
    for record in episode_tracking:
        robot = summary.setdefault(record["robot"], {"episodes": 0, "redrawn_episodes": 0, "rejected_draws": {}})
        robot["episodes"] += 1
        rejected = record.get("rejected", [])
        robot["redrawn_episodes"] += bool(rejected)
        for fault in rejected:
            robot["rejected_draws"][fault["check"]] = robot["rejected_draws"].get(fault["check"], 0) + 1
    return summary


# LeRobot's aggregate_datasets loops over its sources under a tqdm bar of this name (lerobot 0.6.1).
LEROBOT_COPY_BAR = "Copy data and videos"


@contextlib.contextmanager
def join_progress(parts: int, show: bool) -> Iterator[Callable[[str], None]]:
    """A `join` bar counting the parts LeRobot's aggregate_datasets has copied (its own bars stay hidden with the
    rest of its output; --verbose shows them instead); yields a function that sets the bar's status text.

    The bar starts with the copying, once LeRobot has checked that the parts fit together: a join refused
    there (another fps, other features) leaves its one error line alone on the screen."""
    from lerobot.datasets import aggregate

    bars: list[tqdm] = []
    screen = sys.stderr  # as it is now: quiet_progress hides sys.stderr while LeRobot copies

    def counting(iterable: Iterable[Any]) -> Iterator[Any]:
        bars.append(tqdm(total=parts, desc="join", unit="part", disable=not show, dynamic_ncols=True, file=screen))
        for item in iterable:
            yield item
            bars[0].update()  # asked for the next part: this one is copied

    def lerobot_bar(iterable: Iterable[Any], desc: str | None = None, **_: Any) -> Iterable[Any]:
        return counting(iterable) if desc == LEROBOT_COPY_BAR else iterable

    def status(text: str) -> None:
        for bar in bars:
            bar.set_postfix_str(text)

    lerobot_tqdm, aggregate.tqdm = aggregate.tqdm, SimpleNamespace(tqdm=lerobot_bar)
    try:
        yield status
    finally:
        aggregate.tqdm = lerobot_tqdm
        for bar in bars:
            bar.close()


def aggregate_into(
    roots: list[Path],
    repo_id: str,
    dest: Path,
    collection: dict[str, Any] | None = None,
    verbose: bool = False,
    show_progress: bool = False,
) -> Report:
    """Join the datasets at `roots`, in order, into `dest` (which may hold hidden folders, no dataset); with
    `show_progress` (and not `verbose`) under a `join` bar (`join_progress`).

    The join is validated (rtcn.data.validate) and flushed to disk before it is moved into place; returns that
    report.
    """
    from lerobot.datasets.aggregate import aggregate_datasets

    dest = Path(dest)
    staging = dest / MERGING_DIR
    shutil.rmtree(staging, ignore_errors=True)
    for name in DATASET_DIRS:  # left by a join that was killed while moving into place
        shutil.rmtree(dest / name, ignore_errors=True)
    dest.mkdir(parents=True, exist_ok=True)
    with join_progress(len(roots), show_progress and not verbose) as status:
        with quiet_progress(verbose):
            aggregate_datasets(
                repo_ids=[repo_id] * len(roots), aggr_repo_id=repo_id, roots=[Path(r) for r in roots], aggr_root=staging
            )
        if collection is not None:
            (staging / COLLECTION_PATH).write_text(json.dumps(collection, indent=2))
        status("validating")
        report = validate_dataset(staging)
        status("validated")
    if not report.ok:
        raise RtcnError(
            f"the joined dataset failed validation, so {dest} was left without it: {'; '.join(report.problems[:3])}"
        )
    sync_tree(staging)  # on disk before it is moved into place (a power cut keeps all of it or none)
    for name in DATASET_DIRS:
        os.replace(staging / name, dest / name)
    sync_dir(dest)
    shutil.rmtree(staging)
    report.root = dest
    return report


def _shard_order(roots: list[Path], records: list[dict[str, Any]]) -> tuple[list[Path], list[dict[str, Any]]]:
    """The roots sorted by shard, after checking they are the complete set of shards of one plan."""
    first = records[0]
    for root, record in zip(roots[1:], records[1:], strict=True):
        diff = differing_setting(first, record, ignore=SHARD_KEYS + DERIVED_KEYS)
        if diff is not None:
            raise RtcnError(f"{root} is not a shard of the same collection as {roots[0]}: {diff}")
    total = first.get("num_shards", 1)
    shards = [r.get("shard", 0) for r in records]
    if len(set(shards)) != len(shards):
        dup = next(s for s in shards if shards.count(s) > 1)
        raise RtcnError(f"shard {dup} is given twice; pass each of the {total} shards once")
    missing = sorted(set(range(total)) - set(shards))
    if missing:
        raise RtcnError(f"shard(s) {', '.join(map(str, missing))} of {total} missing; pass every shard's --root")
    order = np.argsort(shards)
    return [roots[i] for i in order], [records[i] for i in order]


def merge_datasets(
    roots: list[Path], out: Path, repo_id: str | None = None, verbose: bool = False, show_progress: bool = False
) -> Report:
    """Join datasets into a new one at `out`: shards of one rtcn collection in shard order, others as given."""
    roots = [check_readable(require_dataset(r, flag="--roots")) for r in roots]
    if len(roots) < 2:
        raise RtcnError("--roots needs at least two datasets to merge")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise RtcnError(f"--out {out} exists and is not empty; choose a new folder")
    records = [read_collection(r) for r in roots]
    collection = None
    if all(r is not None for r in records):
        roots, records = _shard_order(roots, records)
        tracking = [e for r in records for e in r.get("episode_tracking_cm", [])]
        collection = records[0] | {
            "shard": 0,
            "num_shards": 1,
            "episode_tracking_cm": tracking,
            "tracking_error_cm": tracking_summary(tracking),
            "redrawn": redraw_summary(tracking),
        }
        repo_id = repo_id or records[0]["repo_id"]
        collection["repo_id"] = repo_id
    repo_id = repo_id or f"local/{out.name}"
    created = not out.exists()
    try:
        return aggregate_into(roots, repo_id, out, collection, verbose, show_progress)
    except (ValueError, KeyError) as err:  # LeRobot's validate_all_metadata: fps, robot type or features differ
        raise RtcnError(f"cannot merge {', '.join(map(str, roots))}: {err}") from err
    finally:
        if not (out / "meta").is_dir():  # failed: leave no partial join, and no folder it created
            shutil.rmtree(out / MERGING_DIR, ignore_errors=True)
            if created:
                shutil.rmtree(out, ignore_errors=True)
