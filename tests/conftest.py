"""Shared fixtures: tiny datasets collected for real (robosuite + EGL rendering + LeRobotDataset v3), and a
local stand-in for the Hugging Face Hub (the `hub` fixture).

The Hub is unreachable from these machines, so `HubStandIn` replaces the HTTP client at its boundary:
`huggingface_hub.HfApi` where LeRobot instantiates it (the class LeRobot's own tests patch), plus the few
module-level functions that reach the Hub without going through such an instance (`upload_file` behind
`DatasetCard.push_to_hub`, the card's YAML validation request, `snapshot_download` and `hf_hub_download`).
It records every call and writes uploaded files into `<folder>/<repo_type>s/<repo_id>/` (other branches in
`<repo_id>@<branch>/`), laid out as the repository is on the Hub. Everything above that boundary, LeRobot's
push and load code and rtcn's, runs for real. tests/test_hub_standin.py checks it behaves like the Hub.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
# Under pytest-xdist (`make test` runs `pytest -n 2 --dist loadfile`, and the two-process accelerate test after
# it, alone) each worker, and every process it starts (lerobot-train, collection and eval workers), computes
# on one thread. With torch's default of one thread
# per core in both, two lerobot-train runs side by side took four times as long as one after the other.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["OMP_NUM_THREADS"] = os.environ["MKL_NUM_THREADS"] = "1"

import fcntl  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import httpx  # noqa: E402
import pytest  # noqa: E402
from huggingface_hub import CommitInfo, DatasetCard, RepoUrl  # noqa: E402
from huggingface_hub.errors import EntryNotFoundError, RepositoryNotFoundError, RevisionNotFoundError  # noqa: E402
from huggingface_hub.hf_api import GitRefInfo, GitRefs  # noqa: E402
from huggingface_hub.utils import filter_repo_objects  # noqa: E402
from huggingface_hub.utils._paths import DEFAULT_IGNORE_PATTERNS  # noqa: E402

from rtcn.collect.run import collect_dataset  # noqa: E402
from rtcn.configs.collect import CollectConfig  # noqa: E402
from rtcn.robots import DEFAULT_ROBOTS, FIXED_ROBOTS  # noqa: E402

TINY_REPO_ID = "local/rtcn_tiny"
TINY_FRAMES = 20


def built_once(tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], Any]) -> Path:
    """`build(path)` run once per pytest run, for every pytest-xdist worker: the first worker to ask builds
    under the run's shared temporary folder while holding a lock, the others wait on it and read what it built
    (before, each worker collected and trained the session's data itself). A build that failed is redone."""
    base = tmp_path_factory.getbasetemp()
    base = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # the folder the workers share
    path, done = base / name, base / f"{name}.done"
    with open(base / f"{name}.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)  # released when the file closes, or its worker dies
        if not done.exists():
            shutil.rmtree(path, ignore_errors=True)
            build(path)
            done.touch()
    return path


def collect_tiny(root: Path, repo_id: str = TINY_REPO_ID, **overrides) -> tuple[str, Path]:
    """A few real frames per arm at 64 px, two cameras, in one process (the suite already keeps both cores busy:
    the unset `workers`, one per core, would only add worker start-ups); overrides go to CollectConfig."""
    params = dict(episodes=1, frames=TINY_FRAMES, image_size=64, cameras=["front", "side"], seed=0, workers=1)
    params |= overrides
    collect_dataset(CollectConfig(root=root, repo_id=repo_id, **params), show_progress=False)
    return repo_id, root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> tuple[str, Path]:
    """robosuite's six arms (rtcn.robots.DEFAULT_ROBOTS, the collector's default) x 1 episode x 20 frames, 64 px,
    cameras front + side, randomized every frame."""
    return TINY_REPO_ID, built_once(tmp_path_factory, "tiny_dataset", collect_tiny)


@pytest.fixture(scope="session")
def new_arms_dataset(tmp_path_factory) -> tuple[str, Path]:
    """The arms after robosuite's six (robosuite-models' Arx5 and VX300S) x 1 episode x 10 frames, 48 px, cameras
    front + side."""
    robots = list(FIXED_ROBOTS[len(DEFAULT_ROBOTS) :])
    repo_id = "local/rtcn_new_arms"
    build = partial(collect_tiny, repo_id=repo_id, robots=robots, frames=10, image_size=48)
    return repo_id, built_once(tmp_path_factory, "new_arms_dataset", build)


@pytest.fixture(scope="session")
def two_episode_dataset(tmp_path_factory) -> tuple[str, Path]:
    """Panda x 2 episodes x 20 frames: enough for lerobot-train's per-task eval split to hold one out, and for
    an env to tell its source episodes apart."""
    build = partial(collect_tiny, repo_id="local/rtcn_two", robots=["Panda"], episodes=2)
    return "local/rtcn_two", built_once(tmp_path_factory, "two_episode_dataset", build)


@pytest.fixture(scope="session")
def tiny_run(tiny_dataset, tmp_path_factory) -> Path:
    """One real 2-step lerobot-train run on the tiny dataset, logging every step (for the loss curves) and keeping
    both steps' checkpoints (two different policies for one training's cost). Shared: tests only read it."""
    from rtcn.runs.train import run_training

    repo_id, root = tiny_dataset
    overrides = ["--log_freq=1", "--save_freq=1", "--num_workers=0"]
    build = partial(run_training, root, repo_id, steps=2, batch_size=4, overrides=overrides, quiet=True)
    return built_once(tmp_path_factory, "tiny_run", build)


def run_lerobot_eval(
    policy: Path | str, root: Path, repo_id: str, out: Path, source: str, target: str, *flags: str
) -> dict:
    """`lerobot-eval --env.type=rtcn_imitation` as a user runs it (a subprocess, seed 0) with extra `flags`
    (--eval.n_episodes=..., ...); the run must succeed; returns its eval_info.json."""
    cmd = [
        sys.executable,
        "-m",
        "lerobot.scripts.lerobot_eval",
        f"--policy.path={policy}",
        "--policy.device=cpu",
        "--env.discover_packages_path=rtcn",
        "--env.type=rtcn_imitation",
        f"--env.source_robot={source}",
        f"--env.target_robot={target}",
        f"--env.root={root}",
        f"--env.repo_id={repo_id}",
        "--seed=0",
        f"--output_dir={out}",
        *flags,
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "MUJOCO_GL": "egl"})
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return json.loads((Path(out) / "eval_info.json").read_text())


HUB_URL = "https://huggingface.co"


def not_found(error: type[Exception], message: str) -> Exception:
    """A Hub 404 as huggingface_hub raises it."""
    return error(message, response=httpx.Response(404, request=httpx.Request("GET", HUB_URL)))


@dataclass
class HubStandIn:
    """Records every Hub call and keeps the uploaded repositories as folders under `folder`."""

    folder: Path
    calls: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    tags: dict[tuple[str, str], dict[str, str]] = field(default_factory=dict)  # repo -> {tag: branch}
    fail: dict[str, Exception] = field(default_factory=dict)  # method name -> error it raises (once)

    def __call__(self, *args: Any, **kwargs: Any) -> "HubStandIn":
        """Stands in for `HfApi(...)`: every client instance is this one recorder."""
        return self

    def _record(self, name: str, **kwargs: Any) -> None:
        self.calls.append((name, kwargs))
        if name in self.fail:
            raise self.fail.pop(name)

    def called(self, name: str) -> list[dict[str, Any]]:
        return [kwargs for call, kwargs in self.calls if call == name]

    def repo_dir(self, repo_id: str, repo_type: str | None = None, revision: str | None = None) -> Path:
        repo_type = repo_type or "model"
        revision = self.tags.get((repo_type, repo_id), {}).get(revision, revision)
        name = repo_id if revision in (None, "main") else f"{repo_id}@{revision}"
        return self.folder / f"{repo_type}s" / name

    def _existing(self, repo_id: str, repo_type: str | None, revision: str | None = None) -> Path:
        path = self.repo_dir(repo_id, repo_type, revision)
        if not self.repo_dir(repo_id, repo_type).is_dir():
            raise not_found(RepositoryNotFoundError, f"{repo_type or 'model'} {repo_id} not found")
        if not path.is_dir():
            raise not_found(RevisionNotFoundError, f"{repo_id} has no revision {revision}")
        return path

    # Write side.
    def create_repo(self, repo_id: str, *, repo_type: str | None = None, **kwargs: Any) -> RepoUrl:
        self._record("create_repo", repo_id=repo_id, repo_type=repo_type, **kwargs)
        self.repo_dir(repo_id, repo_type).mkdir(parents=True, exist_ok=True)
        prefix = "datasets/" if repo_type == "dataset" else ""
        return RepoUrl(f"{HUB_URL}/{prefix}{repo_id}")

    def create_branch(
        self, repo_id: str, *, branch: str, revision: str | None = None, repo_type: str | None = None, **kwargs: Any
    ) -> None:
        """Branches from `revision` (a branch or tag), which must exist, as on the Hub."""
        self._record("create_branch", repo_id=repo_id, branch=branch, revision=revision, repo_type=repo_type, **kwargs)
        source = self._existing(repo_id, repo_type, revision)
        target = self.repo_dir(repo_id, repo_type, branch)
        if not target.exists():
            shutil.copytree(source, target)

    def upload_folder(
        self,
        *,
        repo_id: str,
        folder_path: str | Path,
        repo_type: str | None = None,
        revision: str | None = None,
        allow_patterns: list[str] | str | None = None,
        ignore_patterns: list[str] | str | None = None,
        **kwargs: Any,
    ) -> CommitInfo:
        self._record(
            "upload_folder",
            repo_id=repo_id,
            folder_path=folder_path,
            repo_type=repo_type,
            revision=revision,
            allow_patterns=allow_patterns,
            ignore_patterns=ignore_patterns,
            **kwargs,
        )
        folder_path = Path(folder_path)
        ignore = [ignore_patterns] if isinstance(ignore_patterns, str) else list(ignore_patterns or [])
        files = [p.relative_to(folder_path).as_posix() for p in sorted(folder_path.rglob("*")) if p.is_file()]
        target = self._existing(repo_id, repo_type, revision)
        for name in filter_repo_objects(
            files, allow_patterns=allow_patterns, ignore_patterns=ignore + DEFAULT_IGNORE_PATTERNS
        ):
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(folder_path / name, target / name)
        return self._commit(repo_id, repo_type)

    def upload_file(
        self,
        *,
        path_or_fileobj: str | Path,
        path_in_repo: str,
        repo_id: str,
        repo_type: str | None = None,
        revision: str | None = None,
        **kwargs: Any,
    ) -> CommitInfo:
        self._record(
            "upload_file",
            path_or_fileobj=path_or_fileobj,
            path_in_repo=path_in_repo,
            repo_id=repo_id,
            repo_type=repo_type,
            revision=revision,
            **kwargs,
        )
        target = self._existing(repo_id, repo_type, revision) / path_in_repo
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path_or_fileobj, target)
        return self._commit(repo_id, repo_type)

    def _commit(self, repo_id: str, repo_type: str | None) -> CommitInfo:
        prefix = "datasets/" if repo_type == "dataset" else ""
        oid = f"{len(self.calls):040d}"
        return CommitInfo(
            commit_url=f"{HUB_URL}/{prefix}{repo_id}/commit/{oid}",
            commit_message="",
            commit_description="",
            oid=oid,
        )

    def create_tag(
        self,
        repo_id: str,
        *,
        tag: str,
        revision: str | None = None,
        repo_type: str | None = None,
        **kwargs: Any,
    ) -> None:
        self._record("create_tag", repo_id=repo_id, tag=tag, revision=revision, repo_type=repo_type, **kwargs)
        self._existing(repo_id, repo_type, revision)
        self.tags.setdefault((repo_type or "model", repo_id), {})[tag] = revision or "main"

    def delete_tag(self, repo_id: str, *, tag: str, repo_type: str | None = None, **kwargs: Any) -> None:
        self._record("delete_tag", repo_id=repo_id, tag=tag, repo_type=repo_type, **kwargs)
        if self.tags.get((repo_type or "model", repo_id), {}).pop(tag, None) is None:
            raise not_found(RevisionNotFoundError, f"{repo_id} has no tag {tag}")

    def validate_card(self, card: DatasetCard, repo_type: str | None = None) -> None:
        """`RepoCard.validate` posts the card to the Hub; here the YAML must parse, as the Hub requires."""
        self._record("validate_card", repo_type=repo_type, content=str(card))
        type(card)(str(card))

    # Read side.
    def list_repo_refs(self, repo_id: str, *, repo_type: str | None = None, **kwargs: Any) -> GitRefs:
        self._record("list_repo_refs", repo_id=repo_id, repo_type=repo_type, **kwargs)
        self._existing(repo_id, repo_type)
        tags = self.tags.get((repo_type or "model", repo_id), {})
        sha = "0" * 40
        return GitRefs(
            branches=[GitRefInfo(name="main", ref="refs/heads/main", target_commit=sha)],
            converts=[],
            tags=[GitRefInfo(name=tag, ref=f"refs/tags/{tag}", target_commit=sha) for tag in tags],
        )

    def snapshot_download(
        self,
        repo_id: str,
        *,
        repo_type: str | None = None,
        revision: str | None = None,
        cache_dir: str | Path | None = None,
        local_dir: str | Path | None = None,
        allow_patterns: list[str] | str | None = None,
        ignore_patterns: list[str] | str | None = None,
        **kwargs: Any,
    ) -> str:
        self._record(
            "snapshot_download",
            repo_id=repo_id,
            repo_type=repo_type,
            revision=revision,
            cache_dir=cache_dir,
            local_dir=local_dir,
            allow_patterns=allow_patterns,
            ignore_patterns=ignore_patterns,
            **kwargs,
        )
        source = self._existing(repo_id, repo_type, revision)
        folder = f"{repo_type or 'model'}s--{repo_id.replace('/', '--')}"
        cache = Path(cache_dir) if cache_dir else self.folder / "download_cache"
        target = Path(local_dir) if local_dir else cache / folder / "snapshots" / (revision or "main")
        files = [p.relative_to(source).as_posix() for p in sorted(source.rglob("*")) if p.is_file()]
        for name in filter_repo_objects(files, allow_patterns=allow_patterns, ignore_patterns=ignore_patterns):
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source / name, target / name)
        return str(target)

    def hf_hub_download(
        self,
        repo_id: str,
        filename: str,
        *,
        repo_type: str | None = None,
        revision: str | None = None,
        **kwargs: Any,
    ) -> str:
        self._record("hf_hub_download", repo_id=repo_id, filename=filename, repo_type=repo_type, revision=revision)
        path = self._existing(repo_id, repo_type, revision) / filename
        if not path.is_file():
            raise not_found(EntryNotFoundError, f"{repo_id} has no file {filename}")
        return str(path)


def install_hub_standin(monkeypatch: pytest.MonkeyPatch, folder: Path) -> HubStandIn:
    """Route every Hub request LeRobot and huggingface_hub make on rtcn's paths to a new stand-in."""
    hub = HubStandIn(folder)
    for module in (
        "lerobot.datasets.lerobot_dataset",
        "lerobot.datasets.utils",
        "lerobot.utils.hub",
        "rtcn.hub.policy_push",
    ):
        monkeypatch.setattr(f"{module}.HfApi", hub)
    monkeypatch.setattr("huggingface_hub.repocard.upload_file", hub.upload_file)
    monkeypatch.setattr(
        "huggingface_hub.repocard.RepoCard.validate",
        lambda card, repo_type=None: hub.validate_card(card, repo_type),
    )
    for module in (
        "lerobot.datasets.lerobot_dataset",
        "lerobot.datasets.dataset_metadata",
        "rtcn.data.locate",
        "rtcn.runs.checkpoint",
    ):
        monkeypatch.setattr(f"{module}.snapshot_download", hub.snapshot_download)
    for module in ("lerobot.configs.policies", "lerobot.policies.pretrained", "lerobot.processor.pipeline"):
        monkeypatch.setattr(f"{module}.hf_hub_download", hub.hf_hub_download)
    monkeypatch.setenv("HF_TOKEN", "hf_standin_token")
    monkeypatch.delenv("HF_HUB_OFFLINE", raising=False)
    return hub


@pytest.fixture
def hub(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> HubStandIn:
    return install_hub_standin(monkeypatch, tmp_path / "hub")


@pytest.fixture
def lerobot_home(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """A fresh HF_LEROBOT_HOME, set where LeRobot and rtcn read it (they resolve it at import), so a dataset
    loaded by repo id is downloaded (from the `hub` stand-in) into an empty cache, never found in the user's."""
    home = tmp_path / "lerobot_home"
    monkeypatch.setattr("lerobot.datasets.dataset_metadata.HF_LEROBOT_HOME", home)
    for module in ("lerobot.datasets.dataset_metadata", "lerobot.datasets.lerobot_dataset", "rtcn.data.locate"):
        monkeypatch.setattr(f"{module}.HF_LEROBOT_HUB_CACHE", home / "hub")
    return home
