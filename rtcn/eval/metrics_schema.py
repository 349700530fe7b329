"""The declared structure of `rtcn eval`'s metrics.json, so readers use attributes instead of string keys.

The JSON layout is the one metrics.json always had (plus `schema_version`): most records map field for
field; the pooled tables keep their flat keys (`<baseline>_prediction_cm`, `<baseline>_imitation_mean_cm`,
a camera per key next to `mean`), which their `to_json`/`from_json` translate. Bump `SCHEMA_VERSION` when
a key changes meaning or disappears: `EvalMetrics.load` refuses files of any other version.
"""

import json
import types
import typing
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Self

from rtcn.data.index import DatasetIndex
from rtcn.errors import RtcnError

# 2: every replay on robot B is commanded at a lead (rtcn.sim.lead), so `floor_cm` and the imitation errors
# are compensated ones; `lead_frames` says which lead, `floor_uncompensated_cm` is the floor at lead 0.
# `skipped_episodes` came later without a bump: a new key, empty by default, and no key changed meaning. So did
# `rendered_pairs` (`rtcn eval --render`): a pair not rendered has a null `embedding`, and the alignments averaged
# in `aggregate` are over the rendered pairs, as they always were (a file without the key rendered every pair).
SCHEMA_VERSION = 2
PREDICTION = "prediction_cm"
IMITATION = "imitation_cm"
FLOOR = "floor_cm"
FLOOR_UNCOMPENSATED = "floor_uncompensated_cm"
MEAN = "mean"  # the key of the camera-averaged alignment among the per-camera ones
# The baselines' names, in every `baselines` mapping and flat `<baseline>_...` key.
MEAN_POSITION = "mean_position"  # the policy's training mean end-effector position, whatever is evaluated
UNSMOOTHED = "unsmoothed"  # the policy's frame-by-frame path, before smoothing (when smoothing is on)
SUPERVISED = "supervised"  # the --baseline-policy checkpoint's path
# The frame-by-frame path through the live env's causal filter (rtcn.sim.live_filter): its prediction is the
# filtered position, its imitation robot B commanded the filter's look-ahead, as lerobot-eval commands it.
CAUSAL = "causal"
SMOOTHED_BASELINES = (SUPERVISED,)  # low-passed like the policy's path when the eval smooths


class SchemaError(ValueError):
    """A JSON value that does not fit the declared structure; `where` is its key path."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(f"{where}: {problem}")


def _decode(hint: Any, value: Any, where: str) -> Any:
    """`value` (parsed JSON) as type `hint`: dataclasses, lists, str-keyed dicts, optionals and scalars."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            if type(None) not in args:
                raise SchemaError(where, "is null")
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _decode(inner, value, where)
    if value is None and hint is not Any:
        raise SchemaError(where, "is null")
    if origin is list:
        if not isinstance(value, list):
            raise SchemaError(where, f"expected a list, got {type(value).__name__}")
        return [_decode(args[0], v, f"{where}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise SchemaError(where, f"expected an object, got {type(value).__name__}")
        return {k: _decode(args[1], v, f"{where}.{k}") for k, v in value.items()}
    if is_dataclass(hint):
        return hint.from_json(value, where)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SchemaError(where, f"expected a number, got {type(value).__name__}")
        return float(value)
    if hint in (int, str, bool) and type(value) is not hint:
        raise SchemaError(where, f"expected {hint.__name__}, got {type(value).__name__}")
    return value


def _encode(value: Any) -> Any:
    if is_dataclass(value):
        return value.to_json()
    if isinstance(value, list | tuple):
        return [_encode(v) for v in value]
    if isinstance(value, dict):
        return {k: _encode(v) for k, v in value.items()}
    return value


def _object(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise SchemaError(where, f"expected an object, got {type(value).__name__}")
    return value


def _field(data: dict[str, Any], key: str, where: str) -> Any:
    if key not in data:
        raise SchemaError(f"{where}.{key}", "is missing")
    return data[key]


class Record:
    """Field-for-field JSON (de)serialization from the dataclass's type hints."""

    def to_json(self) -> dict[str, Any]:
        return {f.name: _encode(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_json(cls, data: Any, where: str = "metrics") -> Self:
        data, hints = _object(data, where), typing.get_type_hints(cls)
        for f in fields(cls):
            if f.name not in data and f.default is MISSING and f.default_factory is MISSING:
                raise SchemaError(f"{where}.{f.name}", "is missing")
        return cls(
            **{f.name: _decode(hints[f.name], data[f.name], f"{where}.{f.name}") for f in fields(cls) if f.name in data}
        )


@dataclass(frozen=True)
class ErrorStats(Record):
    """Per-frame end-effector distance in cm, as `rtcn.metrics.error_stats_cm` computes it."""

    mean: float
    median: float
    p95: float
    max: float


@dataclass(frozen=True)
class Alignment(Record):
    """Nearest-neighbour alignment of two embedded videos (`rtcn.eval.embedding_metrics.alignment_stats`)."""

    alignment_error: float
    kendall_tau: float


@dataclass(frozen=True)
class BaselinePrediction(Record):
    prediction_cm: ErrorStats


@dataclass(frozen=True)
class BaselineImitation(Record):
    imitation_cm: ErrorStats


@dataclass
class EpisodeRecord(Record):
    """One source episode: how well its path was predicted (the target robot plays no part here)."""

    episode: int
    robot: str
    frames: int
    seen_in_training: bool
    prediction_cm: ErrorStats
    baselines: dict[str, BaselinePrediction]
    # "<cam0>_vs_<cam1>" -> alignment of two cameras' embeddings of this episode; empty with one camera.
    embedding: dict[str, Alignment] = field(default_factory=dict)
    # Keypoint reader only: camera -> its read pixel's distance to the recorded eef pixel (pixels of the recorded
    # image, the frames where that pixel is in view; ErrorStats' fields, in px).
    pixel_px: dict[str, ErrorStats] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        data = super().to_json()
        for key in ("embedding", "pixel_px"):
            if not getattr(self, key):
                del data[key]  # as metrics.json always had it: no key with one camera, none for the regressor
        return data


@dataclass
class ImitationAlignment:
    """Source video vs the target's imitation video, per camera and their mean. JSON: {cam: ..., "mean": ...}."""

    cameras: dict[str, Alignment]
    mean: Alignment

    def to_json(self) -> dict[str, Any]:
        return {**{cam: a.to_json() for cam, a in self.cameras.items()}, MEAN: self.mean.to_json()}

    @classmethod
    def from_json(cls, data: Any, where: str) -> "ImitationAlignment":
        data = _object(data, where)
        cameras = {k: Alignment.from_json(v, f"{where}.{k}") for k, v in data.items() if k != MEAN}
        return cls(cameras=cameras, mean=Alignment.from_json(_field(data, MEAN, where), f"{where}.{MEAN}"))


@dataclass
class PairEmbedding(Record):
    source_vs_imitation: ImitationAlignment


@dataclass
class PairRecord(Record):
    """One (source episode, target robot) pair: the target imitating the prediction, and replaying the truth
    (at its lead, and at lead 0). `embedding` is None for a pair whose imitation was not rendered."""

    episode: int
    source: str
    target: str
    imitation_cm: ErrorStats
    floor_cm: ErrorStats
    floor_uncompensated_cm: ErrorStats
    baselines: dict[str, BaselineImitation]
    embedding: PairEmbedding | None


@dataclass(frozen=True)
class RenderedPair(Record):
    """A (source episode, target robot) pair whose imitation robot B rendered: its video was aligned with the
    source's, and the report may show it."""

    episode: int
    source: str
    target: str


@dataclass
class BaselineErrors:
    """A baseline's pooled errors; prediction is None in a per-pair table (it does not depend on the target)."""

    prediction_cm: ErrorStats | None = None
    imitation_cm: ErrorStats | None = None


def _baseline_keys(data: dict[str, Any], suffix: str) -> list[str]:
    """Baseline names of the flat `<name>_<suffix>` keys (`prediction_cm` itself is the policy's)."""
    return [k.removesuffix(f"_{suffix}") for k in data if k.endswith(f"_{suffix}")]


def _stats(data: dict[str, Any], key: str, where: str) -> ErrorStats | None:
    return _decode(ErrorStats | None, _field(data, key, where), f"{where}.{key}")


@dataclass
class ErrorTable:
    """Errors pooled over the frames of one slice (every frame, or one source robot's), policy and baselines.

    JSON: flat `prediction_cm`, `imitation_cm`, `floor_cm`, `floor_uncompensated_cm`, then
    `<baseline>_prediction_cm` and `<baseline>_imitation_cm` for each baseline; null where the slice has no
    frames of that kind."""

    prediction_cm: ErrorStats | None
    imitation_cm: ErrorStats | None
    floor_cm: ErrorStats | None
    floor_uncompensated_cm: ErrorStats | None
    baselines: dict[str, BaselineErrors] = field(default_factory=dict)

    def flat(self) -> dict[str, ErrorStats | None]:
        """The JSON keys -> stats, in metrics.json's order."""
        out = {PREDICTION: self.prediction_cm, IMITATION: self.imitation_cm, FLOOR: self.floor_cm}
        out[FLOOR_UNCOMPENSATED] = self.floor_uncompensated_cm
        for name, b in self.baselines.items():
            out |= {f"{name}_{PREDICTION}": b.prediction_cm, f"{name}_{IMITATION}": b.imitation_cm}
        return out

    def to_json(self) -> dict[str, Any]:
        return {k: _encode(v) for k, v in self.flat().items()}

    @classmethod
    def _fields_from(cls, data: dict[str, Any], where: str) -> dict[str, Any]:
        baselines = {
            name: BaselineErrors(
                _stats(data, f"{name}_{PREDICTION}", where), _stats(data, f"{name}_{IMITATION}", where)
            )
            for name in _baseline_keys(data, PREDICTION)
        }
        return {
            "prediction_cm": _stats(data, PREDICTION, where),
            "imitation_cm": _stats(data, IMITATION, where),
            "floor_cm": _stats(data, FLOOR, where),
            "floor_uncompensated_cm": _stats(data, FLOOR_UNCOMPENSATED, where),
            "baselines": baselines,
        }

    @classmethod
    def from_json(cls, data: Any, where: str) -> Self:
        return cls(**cls._fields_from(_object(data, where), where))


@dataclass
class OverallErrors(ErrorTable):
    """Every frame's errors, and the headline ratio of the means: imitation error / floor."""

    imitation_over_floor: float = float("nan")

    def to_json(self) -> dict[str, Any]:
        return {**super().to_json(), "imitation_over_floor": self.imitation_over_floor}

    @classmethod
    def from_json(cls, data: Any, where: str) -> "OverallErrors":
        data = _object(data, where)
        ratio = _decode(float, _field(data, "imitation_over_floor", where), f"{where}.imitation_over_floor")
        return cls(**cls._fields_from(data, where), imitation_over_floor=ratio)


@dataclass
class PairErrors:
    """One (source, target) robot pair pooled over its episodes. JSON: `imitation_cm`, `floor_cm`,
    `floor_uncompensated_cm`, `<baseline>_imitation_cm`..., `embedding` (no prediction: it does not depend on
    the target)."""

    imitation_cm: ErrorStats | None
    floor_cm: ErrorStats | None
    floor_uncompensated_cm: ErrorStats | None
    baselines: dict[str, ErrorStats | None]  # baseline -> its imitation error
    # Source video vs imitation video, mean over the pair's rendered episodes and the cameras; None: none rendered.
    embedding: Alignment | None

    def to_json(self) -> dict[str, Any]:
        flat = {IMITATION: self.imitation_cm, FLOOR: self.floor_cm, FLOOR_UNCOMPENSATED: self.floor_uncompensated_cm}
        flat |= {f"{name}_{IMITATION}": stats for name, stats in self.baselines.items()}
        return {**_encode(flat), "embedding": _encode(self.embedding)}

    @classmethod
    def from_json(cls, data: Any, where: str) -> "PairErrors":
        data = _object(data, where)
        return cls(
            imitation_cm=_stats(data, IMITATION, where),
            floor_cm=_stats(data, FLOOR, where),
            floor_uncompensated_cm=_stats(data, FLOOR_UNCOMPENSATED, where),
            baselines={name: _stats(data, f"{name}_{IMITATION}", where) for name in _baseline_keys(data, IMITATION)},
            embedding=_decode(Alignment | None, _field(data, "embedding", where), f"{where}.embedding"),
        )


Matrix = list[list[float | None]]  # rows: sources, columns: targets; None where a pair has no frames


@dataclass
class ErrorMatrix:
    """Mean errors, source robot (rows) x target robot (columns). JSON: `sources`, `targets`,
    `imitation_mean_cm`, `floor_mean_cm`, then `<baseline>_imitation_mean_cm` for each baseline."""

    sources: list[str]
    targets: list[str]
    imitation_mean_cm: Matrix
    floor_mean_cm: Matrix
    baselines: dict[str, Matrix] = field(default_factory=dict)  # baseline -> its imitation means

    def to_json(self) -> dict[str, Any]:
        data = {"sources": self.sources, "targets": self.targets}
        data |= {"imitation_mean_cm": self.imitation_mean_cm, "floor_mean_cm": self.floor_mean_cm}
        return data | {f"{name}_imitation_mean_cm": m for name, m in self.baselines.items()}

    @classmethod
    def from_json(cls, data: Any, where: str) -> "ErrorMatrix":
        data = _object(data, where)

        def get(key: str, hint: Any) -> Any:
            return _decode(hint, _field(data, key, where), f"{where}.{key}")

        return cls(
            sources=get("sources", list[str]),
            targets=get("targets", list[str]),
            imitation_mean_cm=get("imitation_mean_cm", Matrix),
            floor_mean_cm=get("floor_mean_cm", Matrix),
            baselines={
                name: get(f"{name}_imitation_mean_cm", Matrix) for name in _baseline_keys(data, "imitation_mean_cm")
            },
        )


@dataclass
class EmbeddingSummary(Record):
    """Alignments averaged over the run, source vs imitation over the rendered pairs only; None where there was
    nothing to align (one camera: no cross view)."""

    source_vs_imitation: Alignment | None
    cross_view: Alignment | None


@dataclass
class Aggregate(Record):
    """Frames pooled over episodes (not means of means): overall, per source, per pair, and as matrices."""

    overall: OverallErrors
    by_source: dict[str, ErrorTable]
    by_pair: dict[str, PairErrors]  # keyed "<source>-><target>"; see `pair`
    matrix: ErrorMatrix
    embedding: EmbeddingSummary

    def pair(self, source: str, target: str) -> PairErrors:
        return self.by_pair[pair_key(source, target)]


def pair_key(source: str, target: str) -> str:
    return f"{source}->{target}"


def without_imitation_alignment(data: dict[str, Any]) -> dict[str, Any]:
    """A copy of metrics.json's JSON less what depends on which pairs were rendered: the config (it names
    `render`), `rendered_pairs` and every source-vs-imitation alignment. What is left, every cm number and the
    cross-view alignment, is the same for any `rtcn eval --render` (tests/test_eval_render.py)."""
    data = json.loads(json.dumps(data))
    for key in ("config", "rendered_pairs"):
        data.pop(key, None)
    for pair in [*data["pairs"], *data["aggregate"]["by_pair"].values()]:
        pair.pop("embedding", None)
    data["aggregate"]["embedding"].pop("source_vs_imitation", None)
    return data


@dataclass
class SkippedEpisode(Record):
    """A source episode `--skip-bad-episodes` left out: its video file did not decode."""

    episode: int
    robot: str
    file: str  # the damaged file
    error: str  # the one-line message that names it and says what to run


@dataclass
class DatasetRecord(Record):
    root: str
    repo_id: str
    fps: int
    cameras: list[str]
    episodes: int  # how many the dataset has
    episode_robots: list[str]  # robot of each episode, by episode index

    @classmethod
    def of(cls, index: DatasetIndex) -> "DatasetRecord":
        return cls(
            root=str(index.root),
            repo_id=index.repo_id,
            fps=index.fps,
            cameras=list(index.cameras),
            episodes=len(index.robots),
            episode_robots=list(index.robots),
        )


@dataclass
class PolicyRecord(Record):
    path: str  # the pretrained_model folder evaluated
    step: int | None  # its training step (None: unknown, e.g. a Hub copy)
    selected_by: str  # "best_checkpoint.json", "checkpoints/last" or "given"
    cameras: list[str]  # those the policy read, of the dataset's
    held_gripper: float  # gripper command the target robots held
    train_log: str | None
    log_freq: int | None


@dataclass
class Holdout(Record):
    robot: str  # leave-one-robot-out: the only source robot
    robot_seen_in_training: bool


@dataclass(kw_only=True)
class EvalMetrics(Record):
    """Everything one `rtcn eval` measured: what OUT/metrics.json holds."""

    schema_version: int = SCHEMA_VERSION
    config: dict[str, Any]  # the CrossRobotEvalConfig as run (paths as strings)
    dataset: DatasetRecord
    policy: PolicyRecord
    baseline_policy: str | None  # the --baseline-policy checkpoint folder
    evaluated_episodes: list[int]
    # With --skip-bad-episodes, the chosen episodes left out (not in evaluated_episodes); without, always empty.
    skipped_episodes: list[SkippedEpisode] = field(default_factory=list)
    episodes_seen_in_training: list[int]
    mean_position_m: list[float]  # the mean-position baseline's one prediction
    lead_frames: dict[str, float]  # target robot -> frames ahead its replays were commanded (0: uncompensated)
    # Where that prediction came from (None: a metrics.json written before rtcn recorded it).
    mean_position_source: str | None = None
    episodes: list[EpisodeRecord]
    pairs: list[PairRecord]
    # The pairs whose imitation was rendered (`config.render`), in `pairs`' order; the others have no alignment.
    rendered_pairs: list[RenderedPair] = field(default_factory=list)
    aggregate: Aggregate
    holdout: Holdout | None = None  # with --holdout-robot
    outputs: dict[str, str] = field(default_factory=dict)  # figure, video and report files, relative to OUT

    def episodes_per_source(self) -> dict[str, int]:
        """Source arm -> how many of its episodes the eval watched, in `aggregate.by_source`'s order."""
        return {robot: sum(ep.robot == robot for ep in self.episodes) for robot in self.aggregate.by_source}

    @classmethod
    def from_json(cls, data: Any, where: str = "metrics") -> "EvalMetrics":
        metrics = super().from_json(data, where)
        if "rendered_pairs" not in data:  # written before `--render`: every pair was rendered
            metrics.rendered_pairs = [RenderedPair(p.episode, p.source, p.target) for p in metrics.pairs]
        return metrics

    def save(self, path: Path) -> Path:
        data = self.to_json()
        if self.holdout is None:
            del data["holdout"]  # as metrics.json always had it: the key only with --holdout-robot
        Path(path).write_text(json.dumps(data, indent=2))
        return Path(path)

    @classmethod
    def load(cls, path: Path) -> "EvalMetrics":
        """Read a metrics.json; an RtcnError for a file of another schema version or not of this structure."""
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise RtcnError(f"cannot read {path} as an `rtcn eval` metrics.json: {err}") from err
        found = data.get("schema_version") if isinstance(data, dict) else None
        if found != SCHEMA_VERSION:
            found = "none" if found is None else repr(found)
            raise RtcnError(
                f"{path} has metrics schema_version {found}; this rtcn reads version {SCHEMA_VERSION} "
                "(rerun `rtcn eval` to rewrite it)"
            )
        try:
            return cls.from_json(data)
        except SchemaError as err:
            raise RtcnError(f"{path} is not an `rtcn eval` metrics.json of schema {SCHEMA_VERSION}: {err}") from err
