"""Replacing a command's output folder only once the command has succeeded.

`rtcn demo` and `rtcn export-policy` replace their `--out` folder. They write into the fresh folder while the
old one waits beside it (renamed, so nothing in it is rewritten); when the command fails, Ctrl-C included,
its partial output is deleted and the old folder is renamed back, so a failing run leaves an existing `--out`
as it was.

`sync_tree` and `sync_dir` make a folder survive a power cut: a rename is atomic for running processes, but
after a crash the kernel may have kept the rename and lost the renamed files' data unless both were flushed
(fsync of every file and folder, then of the folder that holds the new name).
"""

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def replacing(out: Path) -> Iterator[Path]:
    """Yield `out`, created empty; on success its old content is deleted, on failure it is put back."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # A hidden sibling on the same file system: the renames are atomic and copy nothing.
    holder = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.previous-")) if out.exists() else None
    previous = None if holder is None else out.rename(holder / out.name)
    out.mkdir()
    try:
        yield out
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        if previous is not None:
            previous.rename(out)
            holder.rmdir()
        raise
    if holder is not None:
        shutil.rmtree(holder)


def sync_dir(path: Path) -> None:
    """fsync a folder, so the names created, renamed or removed in it are on disk."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sync_tree(root: Path) -> None:
    """fsync `root` and, for a folder, every file and folder under it: the content is on disk, not only in
    the page cache."""
    if not Path(root).is_dir():
        fd = os.open(root, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        return
    for folder, _, files in os.walk(root):
        for name in files:
            sync_tree(Path(folder, name))
        sync_dir(Path(folder))
