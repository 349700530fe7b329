"""rtcn.data.episode_table: LeRobot's episode table without the stats columns, the same as LeRobot's own read."""

import lerobot.datasets
import pytest
from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

import rtcn.data.locate  # noqa: F401  (installs the reader into LeRobot, as every rtcn command that opens a dataset does)
from rtcn.data import episode_table


def test_the_episode_table_is_lerobots_without_a_cache(tiny_dataset, new_arms_dataset):
    """Column for column, feature for feature, row for row what LeRobot's `load_episodes` returns (the package's
    export, which the install leaves alone), on two real collections, one of them with robosuite-models' arms."""
    for _, root in (tiny_dataset, new_arms_dataset):
        ours, lerobots = episode_table.load_episodes(root), lerobot.datasets.load_episodes(root)
        assert ours.column_names == lerobots.column_names
        assert not any(name.startswith(episode_table.STATS_PREFIX) for name in ours.column_names)
        assert ours.features == lerobots.features
        assert ours.to_list() == lerobots.to_list()
        assert not ours.cache_files  # in memory: no Hugging Face datasets cache written per dataset read


def test_lerobots_metadata_and_writer_read_it(tiny_dataset):
    repo_id, root = tiny_dataset
    assert all(module.load_episodes is episode_table.load_episodes for module in episode_table.LEROBOT_CALLERS)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    assert meta.episodes.to_list() == lerobot.datasets.load_episodes(root).to_list()


def test_a_folder_without_episodes_is_lerobots_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not contain any parquet file"):
        episode_table.load_episodes(tmp_path)
