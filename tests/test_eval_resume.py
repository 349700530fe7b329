"""`rtcn eval` keeps what it measured: a source episode whose video does not decode stops the eval with one
line, the finished pairs kept in OUT/partial; `--skip-bad-episodes` leaves it out and lists it; once the file
is fixed, `--resume` measures only what is missing and writes the metrics.json of an uninterrupted run."""

import json
import shutil
from pathlib import Path

from lerobot.datasets.video_utils import _default_decoder_cache

from rtcn.cli.main import main as rtcn_main
from rtcn.eval.cross_robot import METRICS_FILE
from rtcn.eval.partial import PARTIAL_DIR
from rtcn.pretrained import DEFAULT_POLICY

FRONT_VIDEO = "videos/observation.images.front/chunk-000/file-000.mp4"
# Cut to half its bytes, the video still decodes the tiny dataset's episodes 0 and 1, not 2 (Sawyer, IIWA).
EPISODES, BAD = ["1", "2"], 2


def _eval(root: Path, out: Path, capsys, *flags: str) -> tuple[int, str]:
    """`rtcn eval` in this process; (exit status, last stderr line)."""
    # LeRobot keeps a decoder per video path for the life of the process, made from the file as it was then:
    # a new process, as each `rtcn eval` is, sees the file as this test left it.
    _default_decoder_cache.clear()
    argv = ["eval", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--out", str(out)]
    capsys.readouterr()
    code = rtcn_main([*argv, "--episodes", *EPISODES, "--targets", "Sawyer", "--workers", "1", *flags])
    return code, capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]  # after the progress bar


def test_a_bad_video_stops_the_eval_resumably_and_resume_gives_the_uninterrupted_metrics(
    tiny_dataset, tmp_path, capsys
):
    root, out = tmp_path / "dataset", tmp_path / "eval"
    shutil.copytree(tiny_dataset[1], root)
    video = root / FRONT_VIDEO
    intact = video.read_bytes()
    assert _eval(root, out, capsys)[0] == 0
    uninterrupted = json.loads((out / METRICS_FILE).read_text())
    assert not (out / PARTIAL_DIR).exists()  # a finished eval keeps nothing beside its metrics
    shutil.rmtree(out)

    video.write_bytes(intact[: len(intact) // 2])
    code, line = _eval(root, out, capsys)
    assert code == 2 and "Traceback" not in line
    assert line.startswith(f"rtcn eval: error: {video} does not decode") and f"episode {BAD} cannot be read" in line
    assert f"the 1 finished pair(s) are kept in {out / PARTIAL_DIR}" in line and "--resume" in line
    assert [p.name for p in (out / PARTIAL_DIR).glob("pair_*")] == ["pair_000001_Sawyer.npz"]
    code, line = _eval(root, out, capsys)  # again without --resume: refused, the finished pair kept
    assert code == 2 and "add --resume to continue it" in line
    assert (out / PARTIAL_DIR / "pair_000001_Sawyer.npz").is_file()

    assert _eval(root, out, capsys, "--resume", "--skip-bad-episodes")[0] == 0
    skipping = json.loads((out / METRICS_FILE).read_text())
    assert skipping["evaluated_episodes"] == [1] and [p["episode"] for p in skipping["pairs"]] == [1]
    (skipped,) = skipping["skipped_episodes"]
    assert (skipped["episode"], skipped["robot"], skipped["file"]) == (BAD, "IIWA", str(video))
    assert f"episode {BAD} (IIWA): {video} does not decode" in (out / "report.md").read_text()

    video.write_bytes(intact)  # fixed: the resume measures the skipped episode only
    assert _eval(root, out, capsys, "--resume")[0] == 0
    assert json.loads((out / METRICS_FILE).read_text()) == uninterrupted
    assert not (out / PARTIAL_DIR).exists()
