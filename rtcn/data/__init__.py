"""The one reader of an rtcn LeRobotDataset: its features, where it is, its index, episodes and summary.

`features` names the columns the collector writes; `layout` names the marker files (LeRobot's
meta/info.json, `meta/rtcn_collection.json`, an unfinished collection's plan) and reads the collection
record; `validate` checks a dataset end to end from its files; `locate` turns `--root`/`--repo-id` into a
local folder (downloading by repo id); `index` reads the per-episode robots and lengths from metadata
alone; `episodes` decodes one episode; `summary` checks a dataset is complete and reads the figures its
card shows.
"""
