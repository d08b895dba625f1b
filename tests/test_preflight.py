"""Writing a new scenario (issue 16): ``blind validate --deep`` finds regions no IK reaches and a camera
that senses nothing before a run; a roadmap build with an impossible region fails at once, saying
why; a vetted roadmap that runs out of slots warns, and its metadata counts what was accepted."""

import copy

import pytest
import yaml
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.errors import BlindError
from blind_cli.scenario import load_scenario, resolve_scenario

runner = CliRunner()
BASE = yaml.safe_load(resolve_scenario("fetch_box").read_text())


def scenario_file(tmp_path, name="case", **sections):
    doc = copy.deepcopy(BASE)
    doc["problems"]["ik_attempts"] = 20  # an impossible region fails in a fraction of a second
    doc["problems"]["scene_draws"] = 2  # (every scene drawn again is as hopeless)
    for section, values in sections.items():
        doc[section] = {**doc.get(section, {}), **values} if isinstance(values, dict) else values
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_validate_deep_finds_a_region_no_ik_reaches(tmp_path):
    far = scenario_file(
        tmp_path,
        problems={
            **BASE["problems"],
            "ik_attempts": 20,
            "goal": {**BASE["problems"]["goal"], "center": [5.0, 0.0, 1.0]},
        },
    )
    assert runner.invoke(app, ["validate", str(far)]).exit_code == 0  # the schema cannot know
    result = runner.invoke(app, ["validate", "--deep", str(far)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 2 and all(
        line.startswith(f"{far}: problems.goal: no collision-free IK solution") for line in lines
    )
    assert "every one of test problems 0, 1, 2" in lines[0] and "training problems" in lines[1]


def test_validate_deep_finds_a_camera_that_senses_nothing(tmp_path):
    beyond = scenario_file(tmp_path, sensor={"min_range": 3.0, "max_range": 4.5})  # the box is ~0.5 m away
    result = runner.invoke(app, ["validate", "--deep", str(beyond)])
    assert result.exit_code == 2
    assert f"{beyond}: sensor: the camera senses nothing from the start of test problems 0, 1, 2" in result.output


def test_validate_deep_passes_the_bundled_scenario():
    result = runner.invoke(app, ["validate", "--deep", "fetch_box"])
    assert result.exit_code == 0 and "fetch_box: ok (sampled 3 test and 3 training problems)" in result.output


def test_a_roadmap_build_with_an_impossible_region_fails_at_once_saying_why(tmp_path, robot):
    from blind_cli.demos import build_roadmap

    sc = load_scenario(
        scenario_file(
            tmp_path,
            problems={
                **BASE["problems"],
                "ik_attempts": 20,
                "start": {**BASE["problems"]["start"], "center": [0.4, 5.0, 1.4]},
            },
        )
    )
    with pytest.raises(
        BlindError,
        match=r"problems\.start: no collision-free IK solution .* \(every one of training "
        r"problems 1000000, 1000001, 1000002\)",
    ):
        build_roadmap(sc, robot, sc.roadmap.demos, sc.seeds.train, jobs=1)  # used to run 800 slots × 6 attempts


def test_a_vetted_roadmap_short_of_demos_warns_and_counts_accepted_and_rejected(tmp_path):
    doc = copy.deepcopy(BASE)
    doc.setdefault("roadmap", {}).update(
        demos=4, vet_slots=8, keyposes=5
    )  # fetch_box's critic accepts about 1 demo in 3 here
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "short.roadmap.npz"
    result = runner.invoke(
        app, ["build-roadmap", str(path), "-o", str(out), "--no-plot", "--jobs", "2"], terminal_width=400
    )
    assert result.exit_code == 0, result.output
    from blind_cli.roadmap import Roadmap

    meta = Roadmap.load(out).metadata
    assert meta["demos_requested"] == 4 and meta["vet_slots"] == 8 and meta["demos_planned"] == 8
    assert meta["demos_accepted"] + meta["demos_rejected"] == 8 and meta["demos"] == meta["demos_accepted"] < 4
    text = " ".join(result.output.split())
    assert (
        f"warning: the task model holds {meta['demos']} demonstrations, not the 4 asked for (roadmap.demos): "
        f"the critic accepted {meta['demos_accepted']} of the 8 planned ({meta['demos_rejected']} rejected) in "
        f"roadmap.vet_slots = 8 slots; raise roadmap.vet_slots"
    ) in text


def test_validate_deep_on_recorded_octomap_data_says_ok_without_a_camera(tmp_path):
    """An OctoMap file has no readings (hits): the check for a camera that senses nothing is the
    simulated camera's; on recorded data it used to read camera settings the sensor has not
    (AttributeError: 'OctomapSensor' object has no attribute 'min_range', a traceback)."""
    import numpy as np
    import octomap

    tree = octomap.OcTree(0.04)
    wall = np.stack(np.meshgrid([0.9], np.linspace(-0.4, 0.4, 21), np.linspace(0.5, 1.3, 21), indexing="ij"), -1)
    tree.insertPointCloud(np.ascontiguousarray(wall.reshape(-1, 3)), np.array([0.2, 0.0, 1.2]), maxrange=-1.0)
    assert tree.writeBinary(str(tmp_path / "map.bt").encode())
    recorded = scenario_file(tmp_path)
    doc = yaml.safe_load(recorded.read_text())
    doc["sensor"] = {"type": "octomap", "file": "map.bt"}  # the whole section: no camera settings
    recorded.write_text(yaml.safe_dump(doc))
    result = runner.invoke(app, ["validate", "--deep", str(recorded)])
    assert result.exit_code == 0, result.output
    assert f"{recorded}: ok (sampled 3 test and 3 training problems)" in result.output
