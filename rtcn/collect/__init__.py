"""Collect domain-randomized, multi-camera episodes of the six arms into one LeRobotDataset v3.

Each (robot, episode) pair draws its own path and randomization from a seed derived from the collection
seed, so results are identical whatever the number of workers, shards or interruptions. Every episode is
written as its own small LeRobotDataset under `ROOT/.parts/` and moved to its final name only once it is
complete, so a kill (even SIGKILL) loses at most the episodes being recorded; each part, and then its new
name, is fsynced, so a power cut loses no more. When every episode of the plan is there, the parts are
joined in plan order with LeRobot's `aggregate_datasets` into ROOT, checked with `rtcn.data.validate`,
flushed and moved into place, and `.parts/` is removed (its plan first: the collection is complete once the
plan is gone). Until then ROOT holds no `meta/info.json`, so neither
LeRobot nor rtcn mistakes it for a dataset; `--resume` continues it.

`plan` lists a shard's episodes and their seeds; `recorder` runs one episode in the simulator and writes it
as a part; `pool` records the episodes in this process or in worker processes, with one retry each; `resume`
holds the lock, the plan check and the finished parts a resume keeps; `run` is the whole collection
(`collect_dataset`) and its `meta/rtcn_collection.json`. Nothing is imported here: importing one module
loads only what that module needs.
"""
