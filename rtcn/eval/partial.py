"""Where `rtcn eval` keeps what it measured while it runs, so a failed, interrupted or killed eval resumes.

Each finished step, a source episode's predictions or one (episode, target) pair, is one file in
OUT/partial/, written as it finishes by whichever process computed it, atomically (a temporary file,
fsynced, then renamed, as `rtcn collect` writes its parts): after a crash a step's file is whole or absent.
A file holds the step's JSON record and its arrays, bit for bit (an `.npz` without pickles), so the metrics
computed from stored steps are those of an uninterrupted run. `plan.json` holds the settings the steps were
measured under, written with the first step (an eval that fails before it finished one leaves nothing);
`--resume` refuses other settings. The folder is deleted once metrics.json is written, unless episodes
were skipped: then it stays, so that once their files are fixed `--resume` measures only them.
"""

import io
import json
import os
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rtcn.errors import DamagedFileError, RtcnError, read_json
from rtcn.output_dir import sync_dir

PARTIAL_DIR = "partial"
PLAN_FILE = "plan.json"
_META = "meta"  # the npz entry holding the step's JSON, as UTF-8 bytes


def _atomic_write(path: Path, data: bytes) -> None:
    """`data` at `path`, or nothing there: written under a temporary name, fsynced, renamed, the folder fsynced."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as file:
        file.write(data)
        file.flush()
        os.fsync(file.fileno())
    os.replace(tmp, path)
    sync_dir(path.parent)


@dataclass(frozen=True)
class PartialResults:
    """The steps of one eval kept in `folder` (OUT/partial); picklable, so every worker process writes its own."""

    folder: Path

    # What the steps are measured under: plan.json, written with the first step (empty: only to count or remove).
    settings: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def open(
        cls, out: Path, settings: dict[str, Any], resume: bool, implied: dict[str, Any] | None = None
    ) -> "PartialResults":
        """The store for an eval into `out` under `settings` (JSON values). Without `resume`, the steps an
        interrupted eval kept there are refused (they are not thrown away unasked); with it, its settings
        must be these, `implied` standing in for those its plan.json lacks (settings that came later, at the
        value the code before them ran with). `resume` with nothing kept starts afresh."""
        store = cls(Path(out) / PARTIAL_DIR, settings)
        if not store.finished_pairs():
            # At most a plan and some episodes' predictions (seconds to redo): nothing to keep.
            shutil.rmtree(store.folder, ignore_errors=True)
            return store
        if not resume:
            raise RtcnError(
                f"--out {out} holds {store.finished_pairs()} finished pair(s) of an unfinished eval (stopped, or "
                f"with skipped episodes) in {store.folder}: add --resume to continue it, or delete that folder to "
                "start again"
            )
        recorded = (implied or {}) | read_json(
            store.folder / PLAN_FILE, f"delete {store.folder} to start the eval again"
        )
        changed = [k for k in sorted(set(recorded) | set(settings)) if recorded.get(k) != settings.get(k)]
        if changed:
            key = changed[0]
            raise RtcnError(
                f"--resume with different settings: {key} was {recorded.get(key)!r}, now {settings.get(key)!r}; "
                f"repeat the original arguments (or delete {store.folder} to start again)"
            )
        return store

    def _path(self, name: str) -> Path:
        return self.folder / f"{name}.npz"

    def finished_pairs(self) -> int:
        return sum(1 for _ in self.folder.glob("pair_*.npz"))

    def save(self, name: str, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        """Keep step `name`: its JSON `meta` and its `arrays`."""
        plan = self.folder / PLAN_FILE
        if not plan.is_file():  # before the first step: a step is only kept beside the settings it was measured under
            self.folder.mkdir(parents=True, exist_ok=True)
            _atomic_write(plan, json.dumps(self.settings, indent=2).encode())
        buffer = io.BytesIO()
        np.savez(buffer, **{_META: np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}, **arrays)
        _atomic_write(self._path(name), buffer.getvalue())

    def load(self, name: str) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
        """Step `name`'s (meta, arrays), or None when it has not finished."""
        path = self._path(name)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as stored:
                arrays = {key: stored[key] for key in stored.files}
            return json.loads(arrays.pop(_META).tobytes().decode()), arrays
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:  # what zipfile, numpy, json raise
            fix = "delete it: --resume measures that step again"
            raise DamagedFileError(path, f"cannot be read (truncated or corrupt: {err})", fix) from err

    def has(self, name: str) -> bool:
        return self._path(name).is_file()

    def remove(self) -> None:
        """Delete the folder: the eval wrote its metrics.json."""
        shutil.rmtree(self.folder, ignore_errors=True)
