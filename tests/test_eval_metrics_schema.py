"""metrics.json's declared structure: the JSON keys readers rely on, the round trip through the dataclasses,
and the refusal of files of another (or no) schema version."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from rtcn.errors import RtcnError
from rtcn.eval.cross_robot import MEAN_POSITION, UNSMOOTHED, PathErrors, _aggregate
from rtcn.eval.metrics_schema import (
    SCHEMA_VERSION,
    Alignment,
    BaselineErrors,
    BaselineImitation,
    BaselinePrediction,
    DatasetRecord,
    EpisodeRecord,
    EvalMetrics,
    ImitationAlignment,
    PairEmbedding,
    PairRecord,
    PolicyRecord,
    RenderedPair,
)
from rtcn.hub.policy_card import ErrorRow, evaluation_summary

REPO = Path(__file__).resolve().parent.parent


def _metrics() -> EvalMetrics:
    """One Panda episode of 3 frames imitated by Sawyer, one camera, the mean-position baseline."""
    true = np.array([[0.3, 0.0, 1.0], [0.31, 0.0, 1.0], [0.32, 0.01, 1.0]])
    errors, align = PathErrors(), {}
    predicted, floor, imitation = true + 0.01, true + 0.002, true + 0.02
    mean_path = np.broadcast_to(true.mean(axis=0), true.shape)
    cam = Alignment(alignment_error=0.1, kendall_tau=0.8)
    align[("imitation", "Panda", "Sawyer")] = [cam]
    episode = EpisodeRecord(
        episode=0,
        robot="Panda",
        frames=3,
        seen_in_training=False,
        prediction_cm=errors.add("prediction", "Panda", None, predicted, true),
        baselines={
            MEAN_POSITION: BaselinePrediction(errors.add(f"{MEAN_POSITION}/prediction", "Panda", None, mean_path, true))
        },
    )
    pair = PairRecord(
        episode=0,
        source="Panda",
        target="Sawyer",
        imitation_cm=errors.add("imitation", "Panda", "Sawyer", imitation, true),
        floor_cm=errors.add("floor", "Panda", "Sawyer", floor, true),
        floor_uncompensated_cm=errors.add("floor_uncompensated", "Panda", "Sawyer", imitation, true),
        baselines={
            MEAN_POSITION: BaselineImitation(
                errors.add(f"{MEAN_POSITION}/imitation", "Panda", "Sawyer", mean_path, true)
            )
        },
        embedding=PairEmbedding(ImitationAlignment(cameras={"front": cam}, mean=cam)),
    )
    return EvalMetrics(
        config={"policy": "runs/tcn", "targets": ["Sawyer"], "smoothing_hz": 2.0},
        dataset=DatasetRecord(
            root="data/x", repo_id="local/x", fps=20, cameras=["front"], episodes=1, episode_robots=["Panda"]
        ),
        policy=PolicyRecord(
            path="runs/tcn/checkpoints/000002/pretrained_model",
            step=2,
            selected_by="checkpoints/last",
            cameras=["front"],
            held_gripper=-1.0,
            train_log=None,
            log_freq=None,
        ),
        baseline_policy=None,
        evaluated_episodes=[0],
        episodes_seen_in_training=[],
        mean_position_m=true.mean(axis=0).tolist(),
        lead_frames={"Sawyer": 0.71},
        episodes=[episode],
        pairs=[pair],
        rendered_pairs=[RenderedPair(episode=0, source="Panda", target="Sawyer")],
        aggregate=_aggregate(errors, align, ["Panda"], ["Sawyer"], [MEAN_POSITION]),
        outputs={"report_md": "report.md"},
    )


def test_json_keeps_the_keys_readers_use_and_round_trips(tmp_path: Path):
    metrics = _metrics()
    path = metrics.save(tmp_path / "metrics.json")
    raw = json.loads(path.read_text())
    assert list(raw) == [
        "schema_version",
        "config",
        "dataset",
        "policy",
        "baseline_policy",
        "evaluated_episodes",
        "skipped_episodes",
        "episodes_seen_in_training",
        "mean_position_m",
        "lead_frames",
        "mean_position_source",
        "episodes",
        "pairs",
        "rendered_pairs",
        "aggregate",
        "outputs",
    ]  # no `holdout` key without --holdout-robot, as before the schema
    # The version written is the one docs/eval.md tells readers to expect ("now **N**").
    documented = re.search(r"now \*\*(\d+)\*\*", (REPO / "docs" / "eval.md").read_text())
    assert raw["schema_version"] == SCHEMA_VERSION == int(documented[1])
    assert "embedding" not in raw["episodes"][0]  # one camera: no cross-view alignment
    assert raw["pairs"][0]["baselines"][MEAN_POSITION]["imitation_cm"]["mean"] == pytest.approx(
        metrics.pairs[0].baselines[MEAN_POSITION].imitation_cm.mean
    )
    assert list(raw["pairs"][0]["embedding"]["source_vs_imitation"]) == ["front", "mean"]
    overall = raw["aggregate"]["overall"]
    assert list(overall) == [
        "prediction_cm",
        "imitation_cm",
        "floor_cm",
        "floor_uncompensated_cm",
        "mean_position_prediction_cm",
        "mean_position_imitation_cm",
        "imitation_over_floor",
    ]
    # 2 cm imitation over a 0.2 cm floor (every frame off by the same vector).
    assert overall["imitation_over_floor"] == pytest.approx(10.0)
    assert list(raw["aggregate"]["by_pair"]["Panda->Sawyer"]) == [
        "imitation_cm",
        "floor_cm",
        "floor_uncompensated_cm",
        "mean_position_imitation_cm",
        "embedding",
    ]
    assert list(raw["aggregate"]["matrix"]) == [
        "sources",
        "targets",
        "imitation_mean_cm",
        "floor_mean_cm",
        "mean_position_imitation_mean_cm",
    ]
    loaded = EvalMetrics.load(path)
    assert loaded == metrics
    assert loaded.aggregate.pair("Panda", "Sawyer").floor_cm.mean == pytest.approx(0.2 * np.sqrt(3))
    assert loaded.save(tmp_path / "again.json").read_text() == path.read_text()


def test_a_file_from_before_render_reads_every_pair_as_rendered(tmp_path: Path):
    """metrics.json gained `rendered_pairs` without a version bump: an older file rendered every pair, and
    reads so; an unrendered pair's null `embedding` reads back as None."""
    raw = _metrics().to_json()
    del raw["rendered_pairs"]
    path = tmp_path / "metrics.json"
    path.write_text(json.dumps(raw))
    assert EvalMetrics.load(path).rendered_pairs == [RenderedPair(episode=0, source="Panda", target="Sawyer")]
    raw["pairs"][0]["embedding"], raw["rendered_pairs"] = None, []
    path.write_text(json.dumps(raw))
    loaded = EvalMetrics.load(path)
    assert loaded.pairs[0].embedding is None and loaded.rendered_pairs == []


def test_load_refuses_other_schema_versions(tmp_path: Path):
    raw = _metrics().to_json()
    path = tmp_path / "metrics.json"
    del raw["schema_version"]
    path.write_text(json.dumps(raw))
    with pytest.raises(RtcnError, match=rf"schema_version none; this rtcn reads version {SCHEMA_VERSION}"):
        EvalMetrics.load(path)
    # The policy card reads metrics.json through the same loader.
    with pytest.raises(RtcnError, match="schema_version none"):
        evaluation_summary(path)
    path.write_text(json.dumps({**raw, "schema_version": 99}))
    with pytest.raises(RtcnError, match=rf"schema_version 99; this rtcn reads version {SCHEMA_VERSION}"):
        EvalMetrics.load(path)


def test_load_names_what_does_not_fit(tmp_path: Path):
    raw = _metrics().to_json()
    path = tmp_path / "metrics.json"
    del raw["aggregate"]["overall"]["floor_cm"]
    path.write_text(json.dumps(raw))
    with pytest.raises(
        RtcnError, match=r"not an `rtcn eval` metrics.json .*metrics.aggregate.overall.floor_cm: is missing"
    ):
        EvalMetrics.load(path)
    raw = _metrics().to_json()
    raw["pairs"][0]["imitation_cm"]["mean"] = "far"
    path.write_text(json.dumps(raw))
    with pytest.raises(RtcnError, match=r"metrics.pairs\[0\].imitation_cm.mean: expected a number, got str"):
        EvalMetrics.load(path)
    path.write_text("{not json")
    with pytest.raises(RtcnError, match="cannot read .* as an `rtcn eval` metrics.json"):
        EvalMetrics.load(path)


def test_policy_card_errors_are_the_overall_table_smoothed_rows_beside_raw(tmp_path: Path):
    """The card's rows: prediction and imitation marked smoothed with the `unsmoothed` baseline's numbers as
    their raw columns (not a row of their own); floor and mean position are never smoothed."""
    metrics = _metrics()
    overall = metrics.aggregate.overall
    frame_by_frame = BaselineErrors(overall.floor_cm, overall.imitation_cm)  # any two distinct tables
    overall.baselines[UNSMOOTHED] = frame_by_frame
    summary = evaluation_summary(metrics.save(tmp_path / "metrics.json"))
    assert summary["episodes"] == 1 and summary["held_out"] == 1 and summary["smoothing_hz"] == 2.0
    mean_position = overall.baselines[MEAN_POSITION]
    assert summary["rows"] == [
        ErrorRow("prediction", overall.prediction_cm, True, frame_by_frame.prediction_cm),
        ErrorRow("imitation", overall.imitation_cm, True, frame_by_frame.imitation_cm),
        ErrorRow("floor", overall.floor_cm, False),
        ErrorRow("floor_uncompensated", overall.floor_uncompensated_cm, False),
        ErrorRow("mean_position_prediction", mean_position.prediction_cm, False),
        ErrorRow("mean_position_imitation", mean_position.imitation_cm, False),
    ]
    metrics.config["smoothing_hz"] = 0.0
    del overall.baselines[UNSMOOTHED]
    rows = evaluation_summary(metrics.save(tmp_path / "raw.json"))["rows"]
    assert [(row.smoothed, row.raw) for row in rows] == [(False, None)] * 6
