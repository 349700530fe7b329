"""Bring your own arm: an arm rtcn does not list, given as a spec file (`rtcn collect --arm-spec FILE`; the
example is docs/arm_specs/iiwa_body.json, robosuite's own IIWA body as an MJCF file). It collects, trains and
evals with two workers, every command after the collection knowing it from the dataset alone; a bad spec is
one line before anything is written."""

import json
import os
import re
from pathlib import Path

import pytest

from rtcn import robots
from rtcn.arm_spec import ARM_SPECS_ENV
from rtcn.cli.main import main
from rtcn.data.episodes import EpisodeReader
from rtcn.pretrained import DEFAULT_POLICY

REPO = Path(__file__).resolve().parent.parent
EXAMPLE = REPO / "docs" / "arm_specs" / "iiwa_body.json"
TABLES = (robots.ROBOTS, robots.ARM_JOINTS, robots.OWN_GRIPPERS, robots.BASE_OFFSETS, robots.HOME_QPOS)


def forget_spec_arms() -> None:
    """This process as a new one that was never given a spec: rtcn.robots' tables as shipped, no env export."""
    for name in list(robots.SPEC_ARMS):
        robots.ROBOTS.remove(name)
        for table in TABLES[1:]:
            table.pop(name, None)
    robots.SPEC_ARMS.clear()
    os.environ.pop(ARM_SPECS_ENV, None)


@pytest.fixture
def fresh_registry():
    forget_spec_arms()
    yield
    forget_spec_arms()  # the other tests of this worker see the arms rtcn ships, as they expect


def test_an_arm_from_a_spec_collects_trains_and_evals_with_two_workers(fresh_registry, tmp_path, capsys):
    root = tmp_path / "dataset"
    plan = ["--robots", "MyArm", "Panda", "--episodes", "2", "--frames", "10", "--image-size", "64"]
    plan += ["--cameras", "front", "side", "--workers", "2"]
    argv = ["collect", "--arm-spec", str(EXAMPLE), "--root", str(root), "--repo-id", "local/my_arm", *plan]
    assert main(argv) == 0
    record = json.loads((root / "meta" / "rtcn_collection.json").read_text())
    (spec,) = record["arm_specs"]
    assert spec["name"] == "MyArm" and spec["joints"] == 7 and spec["mjcf"] == "robosuite:robots/iiwa/robot.xml"
    assert record["arm_joints"]["MyArm"] == 7 and record["tracking_error_cm"]["MyArm"]["p95"] < 2.0

    card = tmp_path / "card.md"
    assert main(["card", "--root", str(root), "--out", str(card)]) == 0
    assert "| Arms from specs | MyArm: 7 joints, Robotiq140Gripper, from the MJCF file robot.xml" in card.read_text()

    forget_spec_arms()  # adapt as a new process would run it: the dataset names the arm, no --arm-spec
    reader = EpisodeReader.open(root)
    assert reader.index.robots == ("MyArm", "MyArm", "Panda", "Panda")
    ep = reader.read(0)
    assert ep.robot == "MyArm" and ep.state.shape == (10, 8) and ep.state[:, :7].any(axis=0).all()
    out = tmp_path / "adapted"
    argv = ["adapt", "--policy", str(DEFAULT_POLICY), "--root", str(root), "--episodes", "0", "--out", str(out)]
    assert main([*argv, "--steps", "2", "--batch-size", "4", "--frames", "4", "--num-workers", "0"]) == 0
    assert "on MyArm episodes 0" in capsys.readouterr().out

    forget_spec_arms()
    evaluated = tmp_path / "eval"
    argv = ["eval", "--policy", str(out), "--root", str(root), "--episodes", "1", "3", "--targets", "MyArm", "Sawyer"]
    assert main([*argv, "--out", str(evaluated), "--workers", "2"]) == 0  # MyArm's lead: its spec's lead_frames
    metrics = json.loads((evaluated / "metrics.json").read_text())
    assert {(p["source"], p["target"]) for p in metrics["pairs"]} == {
        (a, b) for a in ("MyArm", "Panda") for b in ("MyArm", "Sawyer")
    }
    assert metrics["lead_frames"]["MyArm"] == 0.59
    floors = [p["floor_cm"]["mean"] for p in metrics["pairs"] if p["source"] == p["target"] == "MyArm"]
    assert floors and max(floors) < 2.0  # MyArm replays its own recorded path


def write_spec(tmp_path: Path, **fields) -> Path:
    spec = json.loads(EXAMPLE.read_text()) | fields
    path = tmp_path / "spec.json"
    path.write_text(json.dumps({k: v for k, v in spec.items() if v is not None}))
    return path


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"joints": None}, r"lacks joints; an arm spec has name, joints, gripper"),
        ({"links": 3}, r"has unknown keys links"),
        ({"mjcf": "no_such_arm.xml"}, r"mjcf '.*no_such_arm.xml' is not a file"),
        ({"robot": "MyArm"}, r"give exactly one of robot .* and mjcf"),
        ({"joints": 9}, r"joints must be an integer in 1\.\.7, got 9"),
        ({"home_qpos": [0.0, 1.0]}, r"home_qpos must be a list of 7 finite numbers"),
        ({"gripper": "Hook"}, r"unknown gripper of arm spec 'MyArm' 'Hook'; valid: .*PandaGripper"),
        ({"name": "Panda"}, r"arm spec 'Panda' names an arm rtcn has"),
        ({"name": "my arm"}, r"name must be a Python identifier"),
        ({"joints": 6, "home_qpos": [0.0] * 6}, r"does not build in robosuite: .*shape \(7,\)"),
        (
            {"mjcf": "robosuite:grippers/panda_gripper.xml"},
            r"arm spec 'MyArm' \(MJCF .*panda_gripper.xml\) does not build",
        ),
    ],
)
def test_a_bad_spec_is_one_line_before_anything_is_written(fresh_registry, tmp_path, capsys, fields, message):
    spec = write_spec(tmp_path, **fields)
    root = tmp_path / "dataset"
    robots_flag = ["--robots", fields.get("name", "MyArm")] if fields.get("name") != "my arm" else []
    argv = ["collect", "--arm-spec", str(spec), "--root", str(root), "--repo-id", "local/x", *robots_flag]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not root.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--arm-spec", "/no/such/spec.json", "--robots", "MyArm"], r"--arm-spec /no/such/spec.json: no such file"),
        (["--arm-spec", str(EXAMPLE), "--robots", "Panda"], r"arm spec 'MyArm' is given but not collected"),
        (["--robots", "MyArm"], r"unknown robot 'MyArm'; valid: Panda, "),
    ],
)
def test_a_missing_or_unused_spec_is_one_line(fresh_registry, tmp_path, capsys, argv, message):
    root = tmp_path / "dataset"
    assert main(["collect", "--root", str(root), "--repo-id", "local/x", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not root.exists()


def test_a_spec_file_that_is_not_json_is_one_line(fresh_registry, tmp_path, capsys):
    spec = tmp_path / "spec.json"
    spec.write_text("name: MyArm\n")
    assert main(["collect", "--arm-spec", str(spec), "--root", str(tmp_path / "d"), "--repo-id", "local/x"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "is not valid JSON" in err, err
