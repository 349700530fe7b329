"""The eval's output writers: figures, videos, the report renderings and the training-log parser."""

import imageio.v3 as iio
import numpy as np
import pytest

from rtcn import video
from rtcn.eval import plots
from rtcn.eval.report import Figure, Heading, Paragraph, Report, Table, to_html, to_markdown, write_report
from rtcn.runs.train_log import parse_train_log

_INFO = "INFO 2026-12-14 00:40:01 ot_train.py:641 "
_RATES = "grdn:3.1 lr:1.0e-04 updt_s:0.2 data_s:0.1"
LOG = "\n".join(
    [
        f"{_INFO}step:2 smpl:16 ep:2 epch:0.40 loss:1.500 {_RATES} tcn_loss:1.200 reg_loss:0.300",
        f"{_INFO}step 2: eval_loss=1.7000",
        f"{_INFO}step:4 smpl:32 ep:4 epch:0.80 loss:0.900 {_RATES} tcn_loss:0.800 reg_loss:0.100",
        f"{_INFO}step:1K smpl:8K ep:1K epch:200 loss:0.100 {_RATES} tcn_loss:0.050 reg_loss:0.050",
    ]
)


def test_train_log_parser_reads_every_loss_and_recovers_abbreviated_steps():
    curves = parse_train_log(LOG, log_freq=2)
    assert set(curves) == {"train/loss", "train/tcn_loss", "train/reg_loss", "eval/loss"}
    assert curves["train/loss"] == ([2, 4, 6], [1.5, 0.9, 0.1])
    assert curves["train/reg_loss"][1] == [0.3, 0.1, 0.05]
    assert curves["eval/loss"] == ([2], [1.7])
    assert parse_train_log("no training here", log_freq=1) == {}


def _is_png(path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and iio.imread(path).size > 0


def test_every_figure_is_a_nonempty_png(tmp_path):
    rng = np.random.default_rng(0)
    emb, xyz = rng.normal(size=(12, 16)), rng.normal(size=(12, 3))
    matrix = rng.uniform(0, 3, size=(2, 2))
    matrix[0, 1] = np.nan  # a pair that was not evaluated
    paths = [
        plots.plot_loss_curves(parse_train_log(LOG, 2), tmp_path / "loss.png"),
        plots.plot_error_heatmap(matrix, ["Panda", "Jaco"], ["Panda", "Jaco"], tmp_path / "heat.png", "t"),
        plots.plot_paths({"true": xyz, "predicted": xyz + 0.01}, 20, tmp_path / "paths.png", "t"),
        plots.plot_embedding_pca(emb, tmp_path / "pca.png", "t"),
        plots.plot_similarity_matrix(emb, tmp_path / "sim.png", "t"),
    ]
    assert all(_is_png(p) for p in paths)


def test_side_by_side_video_decodes_with_both_panels(tmp_path):
    left = np.zeros((6, 32, 32, 3), np.uint8)
    right = np.full((6, 32, 40, 3), 255, np.uint8)
    for t in range(6):  # a moving bar, so no two frames are identical (GIF writers merge those)
        right[t, :, 5 * t : 5 * t + 4] = 128
    frames = video.side_by_side({"Panda": left, "-> Sawyer": right})
    assert frames.shape == (6, 32 + video.LABEL_HEIGHT, 72, 3)
    mp4_path, gif_path = video.write_videos(frames, tmp_path / "v.mp4", tmp_path / "v.gif", fps=10)
    mp4 = iio.imread(mp4_path, plugin="pyav")
    assert mp4.shape[0] == 6
    assert mp4[:, -10:, 5:25].mean() < 40 and mp4[:, -10:, 70:72].mean() > 200  # panels stay put
    gif = iio.imread(gif_path)
    assert gif.shape[:3] == (6, 2 * frames.shape[1], 2 * frames.shape[2])
    with pytest.raises(ValueError, match="equal lengths"):
        video.side_by_side({"a": left, "b": right[:3]})


def test_report_renders_the_same_blocks_to_markdown_and_html(tmp_path):
    report = Report("Eval <smoke>")
    report.add(
        Heading("Imitation"),
        Paragraph("errors in cm, see `metrics.json` and [the video](side_by_side.mp4)"),
        Table(["pair", "mean"], [["Panda -> Sawyer", "1.23"]]),
        Figure("figures/heat.png", "imitation error"),
    )
    md, page = write_report(report, tmp_path)
    assert md.read_text() == to_markdown(report)
    assert "| Panda -> Sawyer | 1.23 |" in md.read_text()
    assert "![imitation error](figures/heat.png)" in md.read_text()
    text = page.read_text()
    assert text == to_html(report)
    assert "<title>Eval &lt;smoke&gt;</title>" in text
    assert '<img src="figures/heat.png"' in text and "<td>1.23</td>" in text
    assert '<code>metrics.json</code> and <a href="side_by_side.mp4">the video</a>' in text
