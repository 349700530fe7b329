"""`rtcn.output_dir.replacing`, on the real file system: the old folder survives a failure, Ctrl-C included,
and is gone after a success; nothing is left beside it either way."""

from pathlib import Path

import pytest

from rtcn.output_dir import replacing


def _old_folder(out: Path) -> dict[str, tuple[str, int]]:
    (out / "sub").mkdir(parents=True)
    (out / "report.md").write_text("old report")
    (out / "sub" / "data.bin").write_bytes(b"\x00\x01")
    return _files(out)


def _files(out: Path) -> dict[str, tuple[str, int]]:
    """Every file under `out`: (content, mtime), which a restored folder must keep."""
    return {
        str(f.relative_to(out)): (f.read_bytes().hex(), f.stat().st_mtime_ns) for f in out.rglob("*") if f.is_file()
    }


@pytest.mark.parametrize("failure", [RuntimeError("disk full"), KeyboardInterrupt()])
def test_a_failure_puts_the_old_folder_back(tmp_path, failure):
    out = tmp_path / "out"
    before = _old_folder(out)
    with pytest.raises(type(failure)), replacing(out):
        assert list(out.iterdir()) == []  # the command writes into an empty folder
        (out / "report.md").write_text("half-written")
        raise failure
    assert _files(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_success_replaces_the_old_folder(tmp_path):
    out = tmp_path / "out"
    _old_folder(out)
    with replacing(out):
        (out / "report.md").write_text("new report")
    assert {name: bytes.fromhex(content) for name, (content, _) in _files(out).items()} == {"report.md": b"new report"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failure_with_no_old_folder_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), replacing(tmp_path / "new"):
        raise RuntimeError("stopped")
    assert list(tmp_path.iterdir()) == []
