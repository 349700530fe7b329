"""The one reader of an rtcn LeRobotDataset: its features, where it is, its index, episodes and summary.

`features` names the columns the collector writes; `locate` turns `--root`/`--repo-id` into a local
folder (downloading by repo id) and owns `meta/rtcn_collection.json`; `index` reads the per-episode
robots and lengths from metadata alone; `episodes` decodes one episode; `summary` checks a dataset is
complete and reads the figures its card shows.
"""
