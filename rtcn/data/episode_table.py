"""LeRobot's episode table, read without the per-feature stats columns it drops anyway.

LeRobot 0.6.1's `load_episodes` (lerobot.datasets.io_utils) builds a Hugging Face `datasets` cache of the whole
`meta/episodes` table, every feature's stats columns included (310 of an rtcn dataset's 331), then selects the
other columns. That costs seconds per dataset: each collection part pays it when it is written and again when
the parts are joined (LeRobot's aggregate opens every part), and each command that opens the dataset pays it
once. `load_episodes` here reads only the kept columns, into memory: the same columns, features and rows.
`use_in_lerobot` makes LeRobot's metadata and writer call it; rtcn.data.locate does so on import.
"""

from pathlib import Path

import datasets
import pyarrow as pa
import pyarrow.parquet as pq
from datasets.table import InMemoryTable
from lerobot.datasets import dataset_metadata, dataset_writer, io_utils
from lerobot.datasets.utils import EPISODES_DIR

STATS_PREFIX = "stats/"
# The modules that bound LeRobot's `load_episodes` by name at their import.
LEROBOT_CALLERS = (io_utils, dataset_metadata, dataset_writer)


def load_episodes(local_dir: Path) -> datasets.Dataset:
    """`local_dir`'s episode table without its `stats/` columns, as LeRobot's `load_episodes` returns it."""
    paths = sorted((Path(local_dir) / EPISODES_DIR).glob("*/*.parquet"))
    if not paths:
        raise FileNotFoundError(f"Provided directory does not contain any parquet file: {local_dir / EPISODES_DIR}")
    columns = [name for name in pq.read_schema(paths[0]).names if not name.startswith(STATS_PREFIX)]
    table = pa.concat_tables([pq.read_table(path, columns=columns) for path in paths], promote_options="default")
    return datasets.Dataset(InMemoryTable(table))


def use_in_lerobot() -> None:
    """Point LeRobot's callers of `load_episodes` at this one (idempotent)."""
    for module in LEROBOT_CALLERS:
        module.load_episodes = load_episodes
