"""The tcn policy without the training loop: losses on hand-made embeddings, config checks, save/load."""

import numpy as np
import pytest
import torch
from lerobot.utils.feature_utils import dataset_to_policy_features

from rtcn.data.features import EEF_POS, STATE, image_key, make_features
from rtcn.errors import RtcnError
from rtcn.policies.tcn import TCNConfig, TCNPolicy
from rtcn.policies.tcn.augment import augment_images, random_shift
from rtcn.policies.tcn.losses import npairs_loss, triplet_loss
from rtcn.runs.train import run_training

CAMERAS = ["front", "side"]


def make_policy(cameras=CAMERAS, drop=(), **overrides) -> TCNPolicy:
    features = {k: v for k, v in dataset_to_policy_features(make_features(cameras, 32)).items() if k not in drop}
    stats = {
        EEF_POS: {"mean": np.array([0.0, 0.0, 1.0]), "std": np.array([0.1, 0.1, 0.1])},
        STATE: {"mean": np.zeros(8), "std": np.ones(8)},
    }
    config = TCNConfig(device="cpu", input_features=features, **overrides)
    return TCNPolicy(config, dataset_stats=stats)


def training_batch(policy: TCNPolicy, batch_size: int = 4) -> dict[str, torch.Tensor]:
    k = len(policy.config.frame_offsets)
    if k == 1:  # like LeRobot without delta indices: each sample's own frame, no frame axis, no pad masks
        batch = {key: torch.rand(batch_size, 3, 32, 32) for key in policy.config.camera_keys}
        return {**batch, EEF_POS: torch.randn(batch_size, 3), STATE: torch.randn(batch_size, 8)}
    batch = {key: torch.rand(batch_size, k, 3, 32, 32) for key in policy.config.camera_keys}
    batch[EEF_POS] = torch.randn(batch_size, k, 3)
    batch[STATE] = torch.randn(batch_size, k, 8)
    pad = torch.zeros(batch_size, k, dtype=torch.bool)
    pad[0, -1] = True  # one clamped frame: must be ignored, not crash
    batch[f"{EEF_POS}_is_pad"] = pad
    return batch


def test_triplet_loss_zero_when_positive_is_anchor_and_negative_far():
    anchor = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    far = -anchor
    ones = torch.ones(2, 1, dtype=torch.bool)
    loss, acc = triplet_loss(anchor, anchor[:, None], far[:, None], ones, ones, margin=0.2)
    assert loss.item() == 0.0 and acc.item() == 1.0
    swapped_loss, swapped_acc = triplet_loss(anchor, far[:, None], anchor[:, None], ones, ones, margin=0.2)
    assert swapped_loss.item() == pytest.approx(4.2) and swapped_acc.item() == 0.0


def test_triplet_loss_ignores_padded_candidates():
    anchor = torch.tensor([[1.0, 0.0]])
    negatives = torch.stack([-anchor, anchor], dim=1)  # the second "negative" equals the anchor...
    positive = anchor[:, None]
    loss, acc = triplet_loss(
        anchor, positive, negatives, torch.ones(1, 1, dtype=torch.bool), torch.tensor([[True, False]]), 0.2
    )
    assert loss.item() == 0.0 and acc.item() == 1.0  # ...but it is padding, so it does not count
    loss_all, _ = triplet_loss(
        anchor, positive, negatives, torch.ones(1, 1, dtype=torch.bool), torch.ones(1, 2).bool(), 0.2
    )
    assert loss_all.item() > 0.0


def test_npairs_loss_prefers_matching_pairs():
    anchor = torch.eye(4)
    loss, acc = npairs_loss(anchor, anchor, temperature=0.1)
    shuffled_loss, shuffled_acc = npairs_loss(anchor, anchor.roll(1, dims=0), temperature=0.1)
    assert acc.item() == 1.0 and shuffled_acc.item() == 0.0
    assert torch.isfinite(loss) and loss.item() < shuffled_loss.item()


@pytest.mark.parametrize("tcn_loss", ["triplet", "mv_triplet", "npairs"])
@pytest.mark.parametrize("backbone", ["conv_softargmax", "resnet18", "encdec"])
def test_forward_finite_and_trains(tcn_loss, backbone):
    policy = make_policy(tcn_loss=tcn_loss, tcn_weight=0.4, backbone=backbone, regress_state=True)
    policy.train()
    loss, logs = policy.forward(training_batch(policy))
    assert set(logs) == {"tcn_loss", "reg_loss", "eef_err_cm", "triplet_acc"}
    assert torch.isfinite(loss) and all(np.isfinite(v) for v in logs.values())
    loss.backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in policy.encoder.parameters())


def test_delta_indices_follow_the_loss():
    triplet = TCNConfig(device="cpu", tcn_weight=0.4, tcn_loss="triplet", pos_window=2, neg_window=5)
    assert triplet.observation_delta_indices == [0, -1, 1, -2, 2, -5, 5]
    mv_triplet = TCNConfig(device="cpu", tcn_weight=0.4, tcn_loss="mv_triplet", neg_window=5)
    assert mv_triplet.observation_delta_indices == [0, -5, 5]
    # n-pairs and regression only (the default) need no neighbours: every sample of the batch is an independent
    # moment, which LeRobot loads without delta queries.
    for single in (TCNConfig(device="cpu", tcn_weight=0.4, tcn_loss="npairs"), TCNConfig(device="cpu")):
        assert single.frame_offsets == [0] and single.observation_delta_indices is None


def test_save_load_gives_identical_outputs(tmp_path):
    policy = make_policy(backbone="conv_softargmax")
    policy.save_pretrained(tmp_path)
    loaded = TCNPolicy.from_pretrained(tmp_path)
    assert loaded.config.tcn_loss == policy.config.tcn_loss and loaded.config.backbone == policy.config.backbone
    batch = {image_key(cam): torch.rand(3, 3, 32, 32) for cam in CAMERAS}
    policy.eval()
    expected = policy.select_action(batch)
    assert expected.shape == (3, 4)
    torch.testing.assert_close(loaded.select_action(batch), expected, rtol=0, atol=0)
    torch.testing.assert_close(loaded.target_mean, policy.target_mean)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"tcn_loss": "contrastive"}, "unknown tcn_loss 'contrastive'"),
        ({"backbone": "vit"}, "unknown backbone 'vit'"),
        ({"pos_window": 6, "neg_window": 6}, "pos_window"),
        ({"tcn_weight": 0, "regression_weight": 0}, "nothing to train"),
        ({"conv_norm": "layer"}, "unknown conv_norm 'layer'.*batch, group, none"),
        ({"fusion": "max"}, "unknown fusion 'max'.*concat, mean"),
        ({"scheduler": "step"}, "unknown scheduler 'step'.*cosine, constant"),
        ({"image_size": 8}, "image_size must be 0 .* or >= 16 pixels, got 8"),
        ({"view_dropout": 1.0}, r"view_dropout must be in \[0, 1\), got 1.0"),
        ({"conv_keypoints": -1}, r"conv_keypoints must be 0 \(2 \* conv_channels\) or >= 1, got -1"),
    ],
)
def test_bad_config_fails_with_clear_message(overrides, message):
    with pytest.raises(RtcnError, match=message):
        TCNConfig(device="cpu", **overrides)


def test_dataset_without_eef_pos_is_refused():
    with pytest.raises(RtcnError, match="observation.eef_pos"):
        make_policy(drop=(EEF_POS,))


def test_multi_view_loss_needs_two_cameras():
    with pytest.raises(RtcnError, match="two or more cameras"):
        make_policy(cameras=["front"], tcn_loss="npairs", tcn_weight=0.4)
    make_policy(cameras=["front"], tcn_loss="triplet", tcn_weight=0.4)  # single-view is fine with one camera
    make_policy(cameras=["front"], tcn_loss="npairs")  # no TCN loss (the default weight 0): no second view needed


def test_training_refuses_bad_values_before_running(tmp_path):
    """What each loss sets in the trained policy is checked through lerobot-train (tests/test_tcn_train.py)."""
    with pytest.raises(RtcnError, match="unknown loss 'tcn'"):
        run_training("data", "local/x", tmp_path / "out", loss="tcn")
    with pytest.raises(RtcnError, match="steps must be positive, got 0"):
        run_training("data", "local/x", tmp_path / "out", steps=0)
    assert not (tmp_path / "out").exists()


def test_random_shift_is_a_whole_pixel_translation():
    images = torch.rand(6, 3, 16, 16)
    shifted = random_shift(images, 2)
    for image, out in zip(images, shifted, strict=True):
        matches = [
            (dy, dx)
            for dy in range(-2, 3)
            for dx in range(-2, 3)
            if torch.equal(out[:, 2:-2, 2:-2], image[:, 2 + dy : 14 + dy, 2 + dx : 14 + dx])
        ]
        assert matches, "the centre of each shifted image is the input moved by whole pixels"
    assert torch.equal(random_shift(images, 0), images)
    # Colour jitter alone rescales each image's intensities: every image changes, its content does not.
    jittered = augment_images(images, 0, 0.5)
    assert jittered.shape == images.shape
    for image, out in zip(images, jittered, strict=True):
        assert not torch.allclose(out, image)
        assert torch.corrcoef(torch.stack([image.flatten(), out.flatten()]))[0, 1] > 0.9


@pytest.mark.parametrize("fusion", ["concat", "mean"])
def test_any_camera_subset_yields_a_prediction(fusion):
    policy = make_policy(fusion=fusion).eval()
    front, side = (torch.rand(5, 3, 32, 32) for _ in CAMERAS)
    both = policy.predict_targets({image_key("front"): front, image_key("side"): side})
    alone = {
        cam: policy.predict_targets({image_key(cam): img}) for cam, img in zip(CAMERAS, (front, side), strict=True)
    }
    assert both.shape == alone["front"].shape == alone["side"].shape == (5, 3)
    assert not torch.allclose(alone["front"], alone["side"])  # each camera's view counts, absent ones do not
    if fusion == "mean":  # per-camera heads: the fused prediction is the plain average of the single views
        torch.testing.assert_close(both, (alone["front"] + alone["side"]) / 2)


def test_view_dropout_hides_all_cameras_but_one_for_a_share_of_samples():
    policy = make_policy(view_dropout=0.5).train()
    torch.manual_seed(0)
    present = policy._training_views(400, 3, 2, torch.device("cpu"))
    views_seen = present.sum(-1)
    assert set(views_seen.unique().tolist()) == {1, 2}
    assert 0.4 < (views_seen[:, 0] == 1).float().mean() < 0.6
    assert (views_seen == views_seen[:, :1]).all()  # a sample's frames all see the same cameras
    assert policy.eval()._training_views(400, 3, 2, torch.device("cpu")).all()  # never at inference


def test_label_episodes_limit_regression_but_not_the_tcn_loss():
    torch.manual_seed(0)
    unlabelled = make_policy(tcn_loss="npairs", tcn_weight=0.4, label_episodes=[7]).train()
    batch = training_batch(unlabelled)
    batch["episode_index"] = torch.tensor([0, 0, 1, 1])
    loss, logs = unlabelled.forward(batch)
    assert logs["reg_loss"] == 0.0 and logs["tcn_loss"] > 0.0 and loss.item() > 0.0
    batch["episode_index"] = torch.tensor([0, 7, 1, 1])
    assert unlabelled.forward(batch)[1]["reg_loss"] > 0.0


def test_label_frames_limit_regression_to_those_frames():
    torch.manual_seed(0)
    policy = make_policy(label_frames=[12, 40]).train()
    batch = training_batch(policy)
    batch["index"] = torch.tensor([0, 1, 2, 3])
    assert policy.forward(batch)[1]["reg_loss"] == 0.0
    batch["index"] = torch.tensor([0, 40, 2, 3])
    assert policy.forward(batch)[1]["reg_loss"] > 0.0


def test_non_finite_loss_stops_training_naming_the_step():
    policy = make_policy().train()
    batch = training_batch(policy)
    policy.forward(batch)
    batch[EEF_POS][1] = float("nan")
    with pytest.raises(RtcnError, match="non-finite training loss .* at step 2"):
        policy.forward(batch)


def test_cosine_schedule_anneals_over_the_run_and_constant_has_none():
    assert TCNConfig(device="cpu", scheduler="constant").get_scheduler_preset() is None
    preset = TCNConfig(device="cpu", scheduler_warmup_steps=10).get_scheduler_preset()
    optimizer = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=1.0)
    scheduler = preset.build(optimizer, num_training_steps=110)
    lrs = []
    for _ in range(110):
        lrs.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    assert lrs[0] == 0.0 and lrs[10] == pytest.approx(1.0) and lrs[60] == pytest.approx(0.5) and lrs[-1] < 0.01


def test_frames_are_resized_to_the_encoder_size():
    policy = make_policy(image_size=16).eval()
    small = policy.predict_targets({image_key(cam): torch.rand(2, 3, 16, 16) for cam in CAMERAS})
    large = torch.rand(2, 3, 48, 48)
    same = policy.predict_targets({image_key(cam): large for cam in CAMERAS})
    resized = torch.nn.functional.interpolate(large, size=(16, 16), mode="bilinear", antialias=True)
    torch.testing.assert_close(same, policy.predict_targets({image_key(cam): resized for cam in CAMERAS}))
    assert small.shape == same.shape == (2, 3)


def test_conv_keypoints_sets_the_soft_argmax_maps_and_still_trains():
    policy = make_policy(conv_channels=8, conv_keypoints=3)
    assert policy.encoder.convs[-1].out_channels == 3 and policy.encoder.project.in_features == 6
    assert make_policy(conv_channels=8).encoder.convs[-1].out_channels == 16  # 0: 2 * conv_channels
    loss, _ = policy.forward(training_batch(policy))
    loss.backward()
    assert torch.isfinite(loss) and policy.encoder.convs[-1].weight.grad.abs().sum() > 0


def test_fine_tuning_reads_targets_normalized_with_the_new_datasets_stats(tmp_path):
    """`lerobot-train --policy.path` (rtcn adapt) normalizes the targets with the new dataset's stats and hands
    those to from_pretrained, while the loaded weights keep the target_mean/std they trained in: the loss and the
    error it reports must be those of the true positions, whatever the new dataset's stats."""
    policy = make_policy()
    policy.save_pretrained(tmp_path)
    new = {EEF_POS: {"mean": np.array([0.05, -0.03, 1.02]), "std": np.array([0.06, 0.07, 0.12])}}
    tuned = TCNPolicy.from_pretrained(tmp_path, dataset_stats=new | {STATE: {"mean": np.zeros(8), "std": np.ones(8)}})
    batch = training_batch(policy)
    raw = batch[EEF_POS] * policy.target_std + policy.target_mean  # the positions, metres
    as_new = dict(batch) | {
        EEF_POS: (raw - torch.tensor(new[EEF_POS]["mean"]).float()) / torch.tensor(new[EEF_POS]["std"]).float()
    }
    outputs = []
    for model, model_batch in ((policy, batch), (tuned, as_new)):
        model.train()  # from_pretrained leaves it in eval mode
        torch.manual_seed(0)  # the same augmentation draws
        outputs.append(model.forward(model_batch))
    (loss, logs), (tuned_loss, tuned_logs) = outputs
    torch.testing.assert_close(tuned_loss, loss, rtol=1e-4, atol=1e-6)
    assert tuned_logs["eef_err_cm"] == pytest.approx(logs["eef_err_cm"], rel=1e-4)
