"""Record a plan's episodes with one progress bar (`record_jobs`): in this process, or one at a time in
worker processes that are replaced when they die; one retry per episode, SIGTERM handled like Ctrl-C."""

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from rtcn.collect.plan import EpisodeJob
from rtcn.collect.recorder import EpisodeNotFollowed, Recorder
from rtcn.configs.collect import CollectConfig
from rtcn.errors import RtcnError


def _reason(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}".splitlines()[0]


def _watch_parent(parent: int) -> None:
    """Exit when the collecting process is gone (SIGKILL of the parent): no orphan keeps writing."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(3)


def _worker(config: CollectConfig, parts: str, conn: Connection, parent: int, verbose: bool, write: bool) -> None:
    """Process entry: receive (job, attempt) pairs, record each, answer ("done", tracking), ("fail", reason) or
    ("stop", message) for an episode whose arm followed no draw of its path."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it sends SIGTERM to stop us

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    recorder = Recorder(config, Path(parts), verbose, write)
    try:
        while (msg := conn.recv()) is not None:
            job, attempt = msg
            try:
                conn.send(("done", recorder.record(job, attempt)))
            except EpisodeNotFollowed as err:
                conn.send(("stop", str(err)))
            except Exception as err:
                conn.send(("fail", _reason(err)))
    except (KeyboardInterrupt, EOFError):
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a stop that arrives while exiting needs no traceback
        recorder.close()


class _Retry:
    """One retry per episode: the first failure is logged, the second stops the run (resumable)."""

    def __init__(self, done: Callable[[], int], total: int):
        self.failures: dict[EpisodeJob, int] = {}
        self.done, self.total = done, total
        self.stream = sys.stderr  # as it is now: the writer thread hides sys.stderr while it writes

    def failed(self, job: EpisodeJob, reason: str) -> int:
        """Next attempt number for `job`, or raise when it has failed twice."""
        n = self.failures[job] = self.failures.get(job, 0) + 1
        if n >= 2:
            raise RtcnError(
                f"{job} failed twice ({reason}); the {self.done()} of {self.total} finished episodes are kept: "
                "fix the cause and run the same command with --resume"
            )
        tqdm.write(f"rtcn collect: {job} failed ({reason}); retrying it once", file=self.stream)
        return n


def _run_serial(config, jobs, parts, on_done, retry, verbose, write) -> None:
    """Record in this process, writing each episode on a thread while the next one renders: the video
    encoding and parquet writing run beside the simulator instead of after it."""
    recorder = Recorder(config, parts, verbose, write)
    pending = deque((job, 0) for job in jobs)
    saving: tuple[EpisodeJob, Future] | None = None

    def settle() -> None:
        """Wait for the episode being written; report it, or queue it again (rendered anew) if it failed."""
        nonlocal saving
        (job, future), saving = saving, None
        try:
            on_done(future.result())
        except Exception as err:
            pending.appendleft((job, retry.failed(job, _reason(err))))

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="rtcn-writer") as writer:
        try:
            while pending or saving:
                if not pending:
                    settle()
                    continue
                job, attempt = pending.popleft()
                try:
                    episode = recorder.render(job, attempt)
                except EpisodeNotFollowed:
                    raise
                except Exception as err:
                    pending.appendleft((job, retry.failed(job, _reason(err))))
                    continue
                if saving:
                    settle()
                saving = job, writer.submit(recorder.save, job, *episode)
        finally:
            if saving:  # interrupted while an episode was being written: let it finish, so it is kept
                with contextlib.suppress(Exception):
                    on_done(saving[1].result())
            recorder.close()


def _run_parallel(config, jobs, parts, on_done, retry, verbose, write) -> None:
    """Workers take one episode at a time over a pipe; a worker that dies is replaced and its episode retried."""
    ctx = mp.get_context("spawn")  # EGL contexts do not survive fork
    pending = deque((job, 0) for job in jobs)
    running: dict[Any, tuple[Any, Connection, tuple[EpisodeJob, int] | None]] = {}  # sentinel -> worker

    def start() -> None:
        ours, theirs = ctx.Pipe()
        # Plain (non-daemon) processes: LeRobot's video encoder may start processes of its own.
        proc = ctx.Process(target=_worker, args=(config, str(parts), theirs, os.getpid(), verbose, write))
        proc.start()
        theirs.close()
        running[proc.sentinel] = (proc, ours, None)
        give(proc.sentinel)

    def give(key) -> None:
        proc, conn, _ = running[key]
        task = pending.popleft() if pending else None
        conn.send(task)
        running[key] = (proc, conn, task)

    clean = False
    try:
        for _ in range(min(config.workers, len(jobs))):
            start()
        while any(task is not None for _, _, task in running.values()):
            conns = {conn: key for key, (_, conn, task) in running.items() if task is not None}
            for ready in wait([*conns, *running]):
                key = conns.get(ready, ready)
                if key not in running:
                    continue  # handled in this round already
                proc, conn, task = running[key]
                try:
                    kind, payload = conn.recv() if ready is conn else ("exit", None)
                except (EOFError, ConnectionResetError):  # the worker died mid-message
                    kind = "exit"
                if kind == "exit":
                    del running[key]
                    proc.join()
                    conn.close()
                    if task is not None:  # died inside an episode (a crash in the simulator or renderer)
                        job, _ = task
                        pending.appendleft((job, retry.failed(job, f"worker process exited with {proc.exitcode}")))
                        start()
                    continue
                job, _ = task
                if kind == "done":
                    on_done(payload)
                elif kind == "stop":
                    raise EpisodeNotFollowed(payload)
                else:
                    pending.appendleft((job, retry.failed(job, payload)))
                give(key)
        clean = True
    finally:
        for proc, conn, _ in running.values():
            if proc.is_alive():
                with contextlib.suppress(OSError):
                    conn.send(None)
                if not clean:
                    proc.terminate()  # SIGTERM: the worker drops the episode it is recording
        for proc, conn, _ in running.values():
            proc.join(timeout=30)
            if proc.is_alive():
                proc.kill()
                proc.join()
            conn.close()


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM (a scheduler's stop) ends the run like Ctrl-C: finished episodes stay, the rest is dropped."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(*_):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def record_jobs(
    config: CollectConfig,
    jobs: list[EpisodeJob],
    parts: Path,
    finished: dict[EpisodeJob, dict[str, Any]],
    show_progress: bool,
    verbose: bool,
    write: bool = True,
) -> dict[EpisodeJob, dict[str, Any]]:
    """Record the jobs not in `finished` (serially or in `config.workers` processes) with one progress bar;
    return `finished` with their tracking records added."""
    todo = [job for job in jobs if job not in finished]
    bar = tqdm(
        total=len(jobs) * config.frames,
        initial=len(finished) * config.frames,
        desc="collect",
        unit="frame",
        disable=not show_progress,
        dynamic_ncols=True,
    )

    def show_counts() -> None:
        redrawn = sum(record.get("draws", 1) - 1 for record in finished.values())
        bar.set_postfix_str(
            f"{len(finished)}/{len(jobs)} episodes{f', {redrawn} redrawn' if redrawn else ''}", refresh=False
        )

    def on_done(tracking: dict[str, Any]) -> None:
        finished[EpisodeJob(tracking["robot"], tracking["episode"])] = tracking
        show_counts()
        bar.update(config.frames)

    show_counts()

    retry = _Retry(lambda: len(finished), len(jobs))
    run = _run_serial if config.workers == 1 or len(todo) == 1 else _run_parallel
    try:
        with _sigterm_interrupts():
            if todo:
                run(config, todo, parts, on_done, retry, verbose, write)
    except KeyboardInterrupt:
        bar.close()
        if write:
            print(
                f"rtcn collect: stopped; {len(finished)} of {len(jobs)} episodes are kept in {parts}: "
                "run the same command with --resume to finish",
                file=sys.stderr,
            )
        raise
    finally:
        bar.close()
    return finished
