"""`--robot-appearance silhouette`: the arm drawn as its segmentation mask, everything else as rendered."""

import numpy as np
import pytest
from conftest import collect_tiny

from rtcn.configs.collect import CollectConfig
from rtcn.data.episodes import load_episode
from rtcn.data.locate import read_collection
from rtcn.errors import RtcnError
from rtcn.hub.dataset_card import CardConfig, write_dataset_card
from rtcn.sim.env import SILHOUETTE_RGB, ArmSim


@pytest.mark.parametrize("robot", ["Panda", "UR5e"])
def test_silhouette_paints_exactly_the_arms_pixels(robot):
    """Two simulators of one arm stepped alike: the silhouette image equals the rendered one off the arm and
    is the flat colour on it, and the arm covers a plausible share of the view."""
    with (
        ArmSim(robot, ["front", "side"], 48) as plain,
        ArmSim(robot, ["front", "side"], 48, appearance="silhouette") as sil,
    ):
        start = plain.reset().eef_pos
        sil.reset()
        a, b = plain.step(start + 0.03, -1.0), sil.step(start + 0.03, -1.0)
        np.testing.assert_array_equal(a.eef_pos, b.eef_pos)
        for cam in ("front", "side"):
            mask = sil.robot_pixels(cam)
            assert 0.02 < mask.mean() < 0.5
            assert (b.images[cam][mask] == SILHOUETTE_RGB).all()
            np.testing.assert_array_equal(b.images[cam][~mask], a.images[cam][~mask])


def test_collect_records_the_appearance_and_writes_silhouettes(tmp_path, tiny_dataset):
    _, root = collect_tiny(tmp_path / "sil", robots=["Jaco"], frames=3, robot_appearance="silhouette")
    assert read_collection(root)["robot_appearance"] == "silhouette"
    card = write_dataset_card(root, CardConfig(repo_id="USER/sil"), output=tmp_path / "README.md").read_text()
    assert "| Robot appearance | silhouette" in card
    plain = write_dataset_card(tiny_dataset[1], CardConfig(repo_id="USER/x"), output=tmp_path / "plain.md")
    assert "Robot appearance" not in plain.read_text()
    images = load_episode(root, 0).images["front"].reshape(-1, 3)
    # Video coding blurs the mask's edge; the inside stays the flat colour.
    assert (np.abs(images.astype(int) - SILHOUETTE_RGB).max(axis=1) < 8).mean() > 0.02


def test_unknown_appearance_names_the_valid_ones(tmp_path):
    config = CollectConfig(root=tmp_path / "x", repo_id="local/x", robot_appearance="mask")
    with pytest.raises(RtcnError, match="'mask'.*rendered, silhouette"):
        config.validate()
