"""Bad collection input: a one-line error naming the bad value and the valid ones, and nothing written."""

import pytest

from rtcn.cli.main import main


@pytest.mark.parametrize(
    "extra, expected",
    [
        (["--robots", "Panda", "UR5"], "unknown robot 'UR5'; valid: Panda, Sawyer, IIWA, Jaco"),
        (["--cameras", "front", "birdseye"], "unknown camera 'birdseye'; valid: front, side, diagonal"),
        (["--episodes", "0"], "--episodes must be positive, got 0"),
        (["--frames", "-3"], "--frames must be positive, got -3"),
        (["--image-size", "0"], "--image-size must be positive"),
        (["--workers", "0"], "--workers must be positive"),
        (
            ["--randomize", "sometimes"],
            "unknown randomize mode 'sometimes'; valid: every-frame, every:N (N >= 1), none",
        ),
        (["--randomize", "every:0"], "unknown randomize mode 'every:0'"),
    ],
)
def test_bad_flags(tmp_path, capsys, extra, expected):
    root = tmp_path / "ds"
    code = main(["collect", "--root", str(root), "--repo-id", "me/ds", *extra])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert expected in err and len(err.splitlines()) == 1
    assert not root.exists()


def test_refuses_non_empty_root(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    assert main(["collect", "--root", str(tmp_path), "--repo-id", "me/ds"]) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "mine"


def test_refuses_unwritable_root(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["collect", "--root", str(blocker / "ds"), "--repo-id", "me/ds"]) == 2
    assert "is not writable" in capsys.readouterr().err


def test_refuses_malformed_repo_id(tmp_path, capsys):
    assert main(["collect", "--root", str(tmp_path / "ds"), "--repo-id", "no-slash"]) == 2
    assert "repo id 'no-slash' must be USER/NAME" in capsys.readouterr().err
