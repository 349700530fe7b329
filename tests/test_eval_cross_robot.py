"""End to end: a few-step lerobot-train checkpoint on the tiny dataset, evaluated by `rtcn eval` and by
`lerobot-eval --env.type=rtcn_imitation`, plus the clear errors for bad input."""

import shutil
from pathlib import Path

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
import pytest
from conftest import collect_tiny, run_lerobot_eval
from lerobot.configs import PreTrainedConfig
from lerobot.datasets import LeRobotDataset

from rtcn.cli.main import main as rtcn_main
from rtcn.data.episodes import load_episode
from rtcn.data.index import read_index
from rtcn.envs.configuration import GYM_NAMESPACE, GYM_TASK
from rtcn.errors import RtcnError
from rtcn.eval.cross_robot import METRICS_FILE, CrossRobotEvalConfig, choose_episodes, run_eval
from rtcn.eval.metrics_schema import ErrorStats, EvalMetrics, Holdout
from rtcn.eval.smoothing import smooth_path
from rtcn.metrics import error_stats_cm
from rtcn.runs.checkpoint import load_checkpoint, same_dataset, training_episodes
from rtcn.sim.lead import CONTROLLER_LEAD_FRAMES
from rtcn.sim.live_filter import filter_path
from rtcn.sim.replay import replay_trajectory

SOURCES = ["Panda", "Sawyer"]
TARGETS = ["Sawyer"]  # Panda -> Sawyer across robots, Sawyer -> Sawyer on itself
ENV_ID = f"{GYM_NAMESPACE}/{GYM_TASK}"
FIGURES = ["imitation_heatmap", "floor_heatmap", "paths", "pca", "similarity", "losses"]


@pytest.fixture(scope="module")
def checkpoint(tiny_run) -> Path:
    """The last checkpoint of the shared 2-step run (its step 1 is the supervised baseline of the eval below)."""
    return tiny_run / "checkpoints" / "last" / "pretrained_model"


@pytest.fixture(scope="module")
def eval_out(tiny_dataset, checkpoint, tmp_path_factory) -> Path:
    """`rtcn eval` through the CLI, with the run's step-1 checkpoint as the supervised baseline: a different
    policy than the one evaluated, so a mix-up of the two shows."""
    _, root = tiny_dataset
    out = tmp_path_factory.mktemp("eval") / "out"
    argv = ["eval", "--policy", str(checkpoint), "--root", str(root), "--out", str(out)]
    argv += ["--sources", *SOURCES, "--targets", *TARGETS, "--baseline-policy", str(_step_one(checkpoint))]
    assert rtcn_main(argv) == 0
    return out


def _step_one(checkpoint: Path) -> Path:
    """The first checkpoint of the run whose last one is `checkpoint` (.../checkpoints/last/pretrained_model)."""
    return checkpoint.parents[1] / "000001" / "pretrained_model"


def _finite_stats(stats: ErrorStats | None) -> bool:
    values = [stats.mean, stats.median, stats.p95, stats.max] if stats is not None else [float("nan")]
    return all(np.isfinite(v) and v >= 0 for v in values)


def test_metrics_json_has_every_number(eval_out, tiny_dataset):
    m = EvalMetrics.load(eval_out / METRICS_FILE)
    assert m.dataset.root == str(tiny_dataset[1]) and m.config["targets"] == TARGETS
    # The tiny run trains on every episode: the eval says so instead of pretending they are held out.
    assert m.episodes_seen_in_training == m.evaluated_episodes
    assert [m.dataset.episode_robots[e] for e in m.evaluated_episodes] == SOURCES
    assert len(m.pairs) == len(SOURCES) * len(TARGETS)
    # By default every replay on a target is led by that arm's measured lead, and metrics.json says so.
    assert m.lead_frames == {t: CONTROLLER_LEAD_FRAMES[t] for t in TARGETS}
    for pair in m.pairs:
        assert _finite_stats(pair.imitation_cm) and _finite_stats(pair.floor_cm)
        assert _finite_stats(pair.floor_uncompensated_cm) and pair.floor_uncompensated_cm != pair.floor_cm
        assert set(pair.baselines) == {"causal", "mean_position", "supervised", "unsmoothed"}
        emb = pair.embedding.source_vs_imitation
        assert set(emb.cameras) == {"front", "side"}
        assert 0 <= emb.mean.alignment_error <= 1 and -1 <= emb.mean.kendall_tau <= 1
    assert m.baseline_policy == str(_step_one(Path(m.policy.path)))
    for ep in m.episodes:
        assert _finite_stats(ep.prediction_cm) and "front_vs_side" in ep.embedding
    overall = m.aggregate.overall
    for stats in (overall.prediction_cm, overall.imitation_cm, overall.floor_cm, overall.floor_uncompensated_cm):
        assert _finite_stats(stats)
    assert _finite_stats(overall.baselines["mean_position"].prediction_cm)
    assert _finite_stats(overall.baselines["supervised"].imitation_cm)
    matrix = m.aggregate.matrix
    assert np.isfinite(np.array(matrix.imitation_mean_cm, dtype=float)).all()
    assert np.array(matrix.floor_mean_cm, dtype=float).shape == (len(SOURCES), len(TARGETS))
    # The aggregation's arithmetic (pooling over unequal episodes, imitation / floor, the matrix's
    # orientation) is checked against a hand computation in tests/test_eval_numbers.py.


def test_baseline_policy_is_scored_on_its_own_predictions(eval_out, checkpoint, tiny_dataset):
    """The supervised baseline's numbers are the step-1 checkpoint's, recomputed here from its own predictions
    (smoothed like the policy's), and not the evaluated policy's."""
    _, root = tiny_dataset
    m = EvalMetrics.load(eval_out / METRICS_FILE)
    _, baseline = load_checkpoint(_step_one(checkpoint))
    for ep_record in m.episodes:
        ep = load_episode(root, ep_record.episode)
        path = smooth_path(baseline.predict_eef({cam: ep.images[cam] for cam in m.policy.cameras}), ep.fps, 2.0)
        expected = error_stats_cm(path, np.asarray(ep.eef_pos, dtype=np.float64))
        got = ep_record.baselines["supervised"].prediction_cm
        np.testing.assert_allclose([got.mean, got.median, got.p95], [expected[k] for k in ("mean", "median", "p95")])
        assert (got.mean, got.p95) != (ep_record.prediction_cm.mean, ep_record.prediction_cm.p95)


def test_figures_video_and_report_are_written(eval_out):
    metrics = EvalMetrics.load(eval_out / METRICS_FILE)
    outputs = metrics.outputs
    for name in FIGURES:
        path = eval_out / outputs[name]
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert iio.imread(path).std() > 0, f"{name} is blank"
    frames = metrics.episodes[0].frames
    mp4 = iio.imread(eval_out / outputs["video_mp4"], plugin="pyav")
    gif = iio.imread(eval_out / outputs["video_gif"])
    assert mp4.shape[0] == frames and mp4.shape[2] > mp4.shape[1]  # two panels side by side
    assert gif.shape[0] > 1
    report = (eval_out / "report.md").read_text()
    for name in [*FIGURES, "video_gif"]:
        assert f"]({outputs[name]})" in report
    assert "measure fit, not generalisation" in report
    assert '<img src="figures/imitation_heatmap.png"' in (eval_out / "report.html").read_text()


def test_lerobot_eval_agrees_with_rtcn_eval(checkpoint, tiny_dataset, tmp_path):
    """The stock evaluator, on the same episode and pair, gives the mean imitation error of rtcn eval's `causal`
    baseline (lerobot-eval acts frame by frame, so it cannot smooth the whole path offline: the env filters each
    target from the past ones and leads it by the filter's velocity, rtcn.sim.live_filter), not the headline."""
    repo_id, root = tiny_dataset
    config = CrossRobotEvalConfig(
        policy=checkpoint,
        root=root,
        out=tmp_path / "eval",
        repo_id=repo_id,
        sources=["Panda"],
        targets=["Sawyer"],
        workers=1,
    )
    m = run_eval(config)
    assert m.lead_frames == {"Sawyer": CONTROLLER_LEAD_FRAMES["Sawyer"]}
    (pair,) = m.pairs
    out = tmp_path / "lerobot_eval"
    info = run_lerobot_eval(
        checkpoint, root, repo_id, out, "Panda", "Sawyer", "--eval.n_episodes=1", "--eval.batch_size=1"
    )
    (sum_reward,) = info["per_task"][0]["metrics"]["sum_rewards"]
    frames = next(e.frames for e in m.episodes if e.episode == pair.episode)
    assert -sum_reward / frames == pytest.approx(pair.baselines["causal"].imitation_cm.mean, abs=1e-3)
    assert list((out / "videos").rglob("*.mp4")), "lerobot-eval rendered no video"
    # The headline imitation follows the zero-phase smoothed path, so it is not that number.
    assert -sum_reward / frames != pytest.approx(pair.imitation_cm.mean, abs=1e-3)


def test_mean_position_imitation_is_its_own_replay_of_the_held_point(eval_out, checkpoint, tiny_dataset):
    """The eval replays the held mean position once per target and hands every pair its first T frames; each
    pair's number is still exactly that of the point replayed for that pair alone, on a new simulator."""
    m = EvalMetrics.load(eval_out / METRICS_FILE)
    gripper = PreTrainedConfig.from_pretrained(checkpoint).held_gripper
    assert len(m.pairs) > 1
    for pair in m.pairs:
        true = load_episode(tiny_dataset[1], pair.episode, repo_id=tiny_dataset[0]).eef_pos
        held = np.tile(m.mean_position_m, (len(true), 1))
        index = read_index(tiny_dataset[1], tiny_dataset[0])
        replay = replay_trajectory(
            pair.target, held, np.full(len(true), gripper), [], fps=index.fps, lead=m.lead_frames[pair.target]
        )
        assert pair.baselines["mean_position"].imitation_cm == ErrorStats(**error_stats_cm(replay.achieved, true))


def test_imitation_env_steps_like_rtcn_replay(tiny_dataset):
    """The env's reward is minus the cm distance to the source path, on the same physics as the eval: robot B
    follows the live filter's commands (rtcn.sim.live_filter.filter_path, at the arm's lead) as a replay of them
    at lead 0 does, which is `rtcn eval`'s `causal` baseline."""
    repo_id, root = tiny_dataset
    env = gym.make(ENV_ID, root=root, repo_id=repo_id, source_robot="Jaco", target_robot="IIWA")
    index = read_index(root, repo_id)
    obs, info = env.reset(seed=0)
    assert info["episode_index"] == index.episodes_of(["Jaco"])[0]
    assert set(obs["pixels"]) == set(index.cameras) and obs["agent_pos"].shape == (8,)
    unwrapped = env.unwrapped
    true = unwrapped._episode.eef_pos
    rewards, done = [], False
    while not done:
        _, reward, done, _, info = env.step(np.concatenate([true[len(rewards)], [-1.0]]))
        rewards.append(reward)
    assert len(rewards) == len(true) and info["mean_distance_cm"] == pytest.approx(-np.mean(rewards))
    commands = filter_path(true, CONTROLLER_LEAD_FRAMES["IIWA"])
    replay = replay_trajectory("IIWA", commands, np.full(len(true), -1.0), [], index.image_size, fps=index.fps, lead=0)
    expected = np.linalg.norm(replay.achieved - true, axis=1) * 100
    np.testing.assert_allclose(-np.array(rewards), expected, atol=1e-4)
    assert env.render().shape[1] == 2 * index.image_size
    env.close()


def test_training_split_and_default_episodes(tiny_dataset):
    index = read_index(tiny_dataset[1], tiny_dataset[0])
    assert training_episodes({"episodes": None, "eval_split": 0.0}, index) == set(range(len(index.robots)))
    # One episode per robot: a 0.5 split holds out each robot's only episode.
    assert training_episodes({"episodes": None, "eval_split": 0.5}, index) == set()
    cfg = CrossRobotEvalConfig(policy=Path("unused"), root=index.root, out=Path("unused"))
    assert choose_episodes(cfg, index, trained={0, 1}) == [2, 3, 4, 5]  # default: the held-out ones
    assert choose_episodes(cfg, index, trained=set(range(6))) == [0, 1, 2, 3, 4, 5]  # none held out: all
    holdout = CrossRobotEvalConfig(policy=Path("unused"), root=index.root, out=Path("unused"), holdout_robot="Jaco")
    assert choose_episodes(holdout, index, trained=set()) == index.episodes_of(["Jaco"])


def test_mean_position_is_the_policys_training_mean_and_seen_is_told_by_content(
    eval_out, tiny_dataset, checkpoint, tmp_path
):
    """The mean-position baseline is the mean end-effector position of the policy's own training data (its
    target_mean), whatever dataset is evaluated; an episode counts as seen in training only on that dataset,
    recognised by content: an untouched copy elsewhere is it, a re-collection under the same repo id is not."""
    repo_id, root = tiny_dataset
    _, runner = load_checkpoint(checkpoint)
    on_training_data = EvalMetrics.load(eval_out / METRICS_FILE)
    # The tiny run trained on every frame of the dataset, so its training mean is that of every frame.
    frames = LeRobotDataset(repo_id, root=root).hf_dataset.with_format("numpy")["observation.eef_pos"]
    np.testing.assert_allclose(on_training_data.mean_position_m, np.asarray(frames).mean(axis=0), rtol=1e-5)
    np.testing.assert_array_equal(on_training_data.mean_position_m, runner.training_mean_eef)
    assert "target_mean" in on_training_data.mean_position_source and repo_id in on_training_data.mean_position_source

    def evaluate(data_root: Path, out: str) -> EvalMetrics:
        argv = ["eval", "--policy", str(checkpoint), "--root", str(data_root), "--out", str(tmp_path / out)]
        assert rtcn_main([*argv, "--episodes", "0", "--targets", "Panda", "--smoothing-hz", "0"]) == 0
        return EvalMetrics.load(tmp_path / out / METRICS_FILE)

    copy = tmp_path / "copy"
    shutil.copytree(root, copy)
    assert evaluate(copy, "eval_copy").episodes_seen_in_training == [0]

    # The same repo id, collected again with another seed: other frames, so nothing of it was seen.
    recollected_repo, recollected = collect_tiny(tmp_path / "again", repo_id, robots=["Panda"], frames=8, seed=1)
    assert recollected_repo == repo_id
    fresh = evaluate(recollected, "eval_again")
    assert fresh.episodes_seen_in_training == [] and fresh.episodes[0].seen_in_training is False
    np.testing.assert_array_equal(fresh.mean_position_m, on_training_data.mean_position_m)
    fresh_frames = load_episode(recollected, 0).eef_pos
    assert not np.allclose(fresh.mean_position_m, fresh_frames.mean(axis=0), atol=1e-3)  # not a test-set oracle


def test_same_dataset_compares_the_recorded_stats():
    stats = {
        key: {"count": np.array([20.0]), "mean": np.ones(n), "std": np.ones(n), "min": np.zeros(n), "max": np.ones(n)}
        for key, n in (("observation.eef_pos", 3), ("observation.state", 8), ("action", 4))
    }
    assert same_dataset(stats, {key: dict(value) for key, value in stats.items()})
    shifted = {key: dict(value) for key, value in stats.items()}
    shifted["action"]["max"] = np.array([1.0, 1.0, 1.0, 1.001])
    assert not same_dataset(stats, shifted)
    assert not same_dataset(stats, {key: value for key, value in stats.items() if key != "observation.state"})


def test_holdout_robot_gets_its_own_table(tiny_dataset, checkpoint, tmp_path):
    repo_id, root = tiny_dataset
    cfg = CrossRobotEvalConfig(policy=checkpoint, root=root, out=tmp_path, repo_id=repo_id, targets=["Jaco"], workers=1)
    cfg.holdout_robot = "Jaco"
    m = run_eval(cfg)
    assert m.holdout == Holdout(robot="Jaco", robot_seen_in_training=True)
    assert list(m.aggregate.by_source) == ["Jaco"]
    assert EvalMetrics.load(tmp_path / METRICS_FILE) == m
    report = (tmp_path / "report.md").read_text()
    assert "## Leave-one-robot-out: Jaco as the source" in report and "not a true leave-one-robot-out" in report


def test_one_eval_opens_the_dataset_and_reads_the_checkpoint_once(tiny_dataset, checkpoint, tmp_path, monkeypatch):
    """One `run_eval` checks the dataset's files once (`check_readable`, which every `locate_dataset` runs), loads
    LeRobot's metadata once for the index and once inside the episode reader's LeRobotDataset, reads
    meta/stats.json once (the checkpoint trained on this dataset: its split comes from those stats), and
    resolves, loads and reads the train_config of its checkpoint once: every step shares the handle
    (`read_index`'s DatasetIndex) and the Checkpoint. Counted by wrapping the real functions, which still run."""
    import lerobot.datasets.io_utils as io_utils
    from lerobot.datasets import LeRobotDatasetMetadata

    import rtcn.data.locate as locate
    import rtcn.runs.checkpoint as runs_checkpoint

    calls: dict[str, int] = {}

    def counted(name: str, real, counts=lambda *args, **kwargs: True):
        def wrapper(*args, **kwargs):
            calls[name] = calls.get(name, 0) + bool(counts(*args, **kwargs))
            return real(*args, **kwargs)

        return wrapper

    monkeypatch.setattr(locate, "check_readable", counted("check_readable", locate.check_readable))
    monkeypatch.setattr(LeRobotDatasetMetadata, "__init__", counted("metadata", LeRobotDatasetMetadata.__init__))
    monkeypatch.setattr(io_utils, "load_stats", counted("stats", io_utils.load_stats))
    for name in ("resolve_checkpoint", "load_tcn"):
        monkeypatch.setattr(runs_checkpoint, name, counted(name, getattr(runs_checkpoint, name)))
    is_train_config = lambda path, *_: path.name == "train_config.json"  # noqa: E731
    monkeypatch.setattr(
        runs_checkpoint, "read_json", counted("train_config", runs_checkpoint.read_json, is_train_config)
    )
    repo_id, root = tiny_dataset
    cfg = CrossRobotEvalConfig(
        policy=str(checkpoint), root=root, repo_id=repo_id, out=tmp_path, episodes=[0], targets=["Panda"], workers=1
    )
    run_eval(cfg)
    once = {"check_readable": 1, "stats": 1, "resolve_checkpoint": 1, "load_tcn": 1, "train_config": 1}
    assert calls == once | {"metadata": 2}


# --- bad input ------------------------------------------------------------------------------------


def _cfg(root, policy, out, **kw) -> CrossRobotEvalConfig:
    return CrossRobotEvalConfig(policy=Path(policy), root=Path(root), out=Path(out), **kw)


def test_non_tcn_checkpoint_is_refused(tiny_dataset, tmp_path):
    act = tmp_path / "act"
    PreTrainedConfig.get_choice_class("act")().save_pretrained(act)
    with pytest.raises(RtcnError, match=r"holds a 'act' policy, not a 'tcn' one"):
        run_eval(_cfg(tiny_dataset[1], act, tmp_path / "out"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(RtcnError, match="no policy checkpoint"):
        run_eval(_cfg(tiny_dataset[1], tmp_path / "empty", tmp_path / "out"))
    with pytest.raises(RtcnError, match="neither a local folder nor a Hub repo id"):
        run_eval(_cfg(tiny_dataset[1], tmp_path / "nothing", tmp_path / "out"))


def test_dataset_without_rtcn_features_is_refused(tmp_path, checkpoint):
    root = tmp_path / "plain"
    features = {"action": {"dtype": "float32", "shape": (4,), "names": ["x", "y", "z", "g"]}}
    ds = LeRobotDataset.create("local/plain", fps=20, root=root, features=features, use_videos=False)
    for _ in range(2):
        ds.add_frame({"action": np.zeros(4, np.float32), "task": "Panda: random end-effector motion"})
    ds.save_episode()
    ds.finalize()
    with pytest.raises(RtcnError, match=r"lacks the features rtcn needs: observation.eef_pos"):
        run_eval(_cfg(root, checkpoint, tmp_path / "out"))
    with pytest.raises(RtcnError, match="is not a LeRobot dataset"):
        run_eval(_cfg(tmp_path / "missing", checkpoint, tmp_path / "out"))


def test_unknown_robot_and_episode_out_of_range(tiny_dataset, checkpoint, tmp_path, capsys):
    repo_id, root = tiny_dataset
    with pytest.raises(
        RtcnError,
        match=r"unknown robot 'Baxter'; valid: Panda, Sawyer, IIWA, Jaco, Kinova3, UR5e, Arx5, VX300S, Generated",
    ):
        run_eval(_cfg(root, checkpoint, tmp_path, targets=["Baxter"]))
    with pytest.raises(RtcnError, match=r"unknown robot 'UR5'"):
        run_eval(_cfg(root, checkpoint, tmp_path, holdout_robot="UR5"))
    with pytest.raises(RtcnError, match=r"episode 99 is out of range; the dataset has episodes 0\.\.5"):
        run_eval(_cfg(root, checkpoint, tmp_path, episodes=[99]))
    with pytest.raises(RtcnError, match=r"no episodes of source robot\(s\) Jaco among episodes \[0\]"):
        run_eval(_cfg(root, checkpoint, tmp_path, episodes=[0], sources=["Jaco"]))
    # The CLI prints the same as one line and exits 2.
    argv = ["eval", "--policy", str(checkpoint), "--root", str(root), "--out", str(tmp_path), "--targets", "R2D2"]
    assert rtcn_main(argv) == 2
    assert capsys.readouterr().err.strip() == (
        "rtcn eval: error: unknown robot 'R2D2'; valid: Panda, Sawyer, IIWA, Jaco, Kinova3, UR5e, Arx5, VX300S, Generated"
    )
    with pytest.raises(RtcnError, match=r"episodes \[0\] are not Jaco episodes"):
        gym.make(
            ENV_ID,
            root=root,
            repo_id=repo_id,
            source_robot="Jaco",
            target_robot="Panda",
            episodes=[0],
        )
