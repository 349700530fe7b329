"""rtcn built as a wheel and installed into a fresh venv: the card templates ship inside the package.

The fresh venv gets rtcn only from the wheel; its dependencies (lerobot, torch, ...) come from this venv's
site-packages through a path entry, whose own .pth files (the editable rtcn install) are not processed.
"""

import shutil
import site
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel_python(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("wheel")
    source = work / "src"
    shutil.copytree(REPO / "rtcn", source / "rtcn", ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, source / name)
    dist = work / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w", dist, source],
        check=True,
    )
    (wheel,) = dist.glob("rtcn-*.whl")
    assert {"rtcn/hub/templates/rtcn_dataset.md", "rtcn/hub/templates/rtcn_policy.md"} <= set(
        zipfile.ZipFile(wheel).namelist()
    )
    env = work / "venv"
    venv.create(env, with_pip=False)
    python = env / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    (Path(purelib) / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", purelib, wheel], check=True
    )
    return python


def test_card_renders_from_an_installed_wheel(wheel_python: Path, tiny_dataset, tmp_path: Path) -> None:
    """`rtcn card` reads its template from the installed package, not from the repository."""
    found = subprocess.run(
        [wheel_python, "-c", "import rtcn; print(rtcn.__file__)"],
        cwd=tmp_path,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    assert str(wheel_python.parent.parent) in found  # rtcn comes from the wheel, not the checkout
    out = tmp_path / "README.md"
    run = subprocess.run(
        [wheel_python, "-m", "rtcn.cli.main", "card", "--root", tiny_dataset[1], "--out", out, "--repo-id", "alice/x"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    text = out.read_text()
    assert 'LeRobotDataset("alice/x")' in text and "Time-Contrastive Networks" in text
