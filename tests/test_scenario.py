"""Scenario files: every bundled one validates, and every kind of bad input is one clear line."""

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.scenario import (
    Scenario,
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    resolve_scenario,
    scenario_errors,
)

runner = CliRunner()
FETCH = resolve_scenario("fetch_box")


def write(tmp_path: Path, data, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def fetch_data() -> dict:
    return yaml.safe_load(FETCH.read_text())


def test_bundled_scenarios_validate():
    assert {"fetch_box", "panda_box"} <= set(bundled_scenarios())
    for path in bundled_scenarios().values():
        scenario, errors = scenario_errors(path)
        assert errors == [], errors
        assert isinstance(scenario, Scenario)


def test_fetch_box_is_the_papers_setting():
    s = load_scenario(FETCH)
    assert s.robot.name == "fetch"
    assert s.variation.x == (-0.1, 0.1) and s.variation.y == (-0.1, 0.1)
    assert s.variation.yaw_deg == (-15.0, 15.0)
    sensed = [o.name for o in s.scene.objects if o.sensed]
    assert sensed == ["front_wall"]
    assert s.benchmark.problems == 100 and s.benchmark.max_queries == 10
    assert set(s.methods) >= {"p-trajopt", "r-blind", "p-blind", "blind"}


@pytest.mark.parametrize(
    "mutate, field, expected",
    [
        (lambda d: d["scene"]["objects"][2].update(size=[0.7, 0.04]), "scene.objects[2]", "needs 3 size"),
        (lambda d: d["scene"]["objects"][0].update(colour="red"), "scene.objects[0].colour", "unknown key"),
        (lambda d: d["sensor"].update(width="wide"), "sensor.width", "integer"),
        (lambda d: d["variation"].update(x=[0.1, -0.1]), "variation.x", "low <= high"),
        (lambda d: d["problems"].pop("goal"), "problems.goal", "missing"),
        (lambda d: d.update(planner={"name": "trajopt", "waypoints": 1}), "planner.waypoints", "greater than or equal"),
    ],
)
def test_bad_field_names_file_path_and_expectation(tmp_path, mutate, field, expected):
    data = fetch_data()
    mutate(data)
    path = write(tmp_path, data)
    _, errors = scenario_errors(path)
    assert any(e.startswith(f"{path}: {field}") and expected in e for e in errors), errors
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 2
    assert "Traceback" not in result.output


def test_every_error_is_reported(tmp_path):
    data = fetch_data()
    data["sensor"]["width"] = -1
    data["scene"]["objects"][1]["type"] = "cone"
    _, errors = scenario_errors(write(tmp_path, data))
    assert len(errors) >= 2
    assert any("sensor.width" in e for e in errors) and any("scene.objects[1]" in e for e in errors)


def test_plugin_options_are_validated_against_the_plugin(tmp_path):
    data = fetch_data()
    data["learner"] = {"name": "birl", "options": {"no_such_setting": 1}}
    _, errors = scenario_errors(write(tmp_path, data))
    assert any("learner.options.no_such_setting" in e and "unknown key" in e for e in errors), errors


def test_unknown_plugin_lists_available(tmp_path):
    data = fetch_data()
    data["critic"] = {"name": "nobody"}
    _, errors = scenario_errors(write(tmp_path, data))
    assert any("critic.name" in e and "oracle" in e for e in errors), errors


@pytest.mark.parametrize(
    "content, expected",
    [("", "file is empty"), ("name: [unclosed", "YAML syntax error: line 1"), ("- a\n- b\n", "expected a mapping")],
)
def test_unreadable_files_are_one_line(tmp_path, content, expected):
    path = write(tmp_path, content)
    with pytest.raises(ScenarioError, match=expected):
        load_scenario(path)


def test_missing_file_exit_code_2(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(missing)
    result = runner.invoke(app, ["validate", str(missing)])
    assert result.exit_code == 2


def test_the_defaults_are_preset_blind_and_preset_paper_is_the_papers_protocol(tmp_path):
    from blind_cli.learners.birl import BIRL
    from blind_cli.methods import resolved_options
    from blind_cli.planners.trajopt import TrajOpt
    from blind_cli.scenario import RoadmapSpec

    blind = load_scenario(FETCH)  # fetch_box writes none of them: the defaults are what it was tuned to
    assert blind.preset == "blind" and blind.roadmap == RoadmapSpec()
    assert (blind.roadmap.demos, blind.roadmap.vet, blind.roadmap.register_demos, blind.roadmap.connect_k) == (
        80,
        True,
        True,
        12,
    )
    assert (BIRL.Options().bound, BIRL.Options().step, BIRL.Options().contradicted_cost) == (0.1, 0.02, 100.0)
    assert TrajOpt.Options().init_ik == "chain"

    paper = load_scenario(FETCH, preset="paper")
    assert (paper.roadmap.demos, paper.roadmap.vet, paper.roadmap.register_demos, paper.roadmap.connect_k) == (
        10,
        False,
        False,
        4,
    )
    birl = resolved_options(paper, "blind")["learners"]["options"]
    assert (birl["bound"], birl["step"], birl["contradicted_cost"]) == (1.0, 0.2, 0.0)
    assert resolved_options(paper, "blind+")["learners"]["options"]["bad_edge_cost"] == 100.0  # the method's own
    assert resolved_options(paper, "p-trajopt")["planners"]["options"]["init_ik"] == "line"
    assert resolved_options(blind, "blind")["learners"]["options"]["bound"] == 0.1

    # what the file writes wins over the preset; a dump read back is the same scenario
    data = {
        **fetch_data(),
        "preset": "paper",
        "roadmap": {"demos": 20},
        "learner": {"name": "birl", "options": {"bound": 0.5}},
    }
    own = load_scenario(write(tmp_path, data))
    assert own.roadmap.demos == 20 and own.roadmap.vet is False
    assert resolved_options(own, "blind")["learners"]["options"]["bound"] == 0.5
    again = load_scenario(write(tmp_path, own.model_dump(mode="json"), "dump.yaml"))
    assert again.roadmap == own.roadmap and resolved_options(again, "blind") == resolved_options(own, "blind")
    assert "preset" not in blind.model_dump()  # the default preset leaves existing dumps (cache keys) as they were


def test_an_unknown_preset_is_one_line(tmp_path):
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "blind_cli.cli", "solve", "fetch_box", "--preset", "fast"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2 and result.stderr == "error: --preset fast: not a preset (presets: blind, paper)\n"
    _, errors = scenario_errors(write(tmp_path, {**fetch_data(), "preset": "fast"}))
    assert len(errors) == 1 and errors[0].endswith("preset: Input should be 'blind' or 'paper' (got 'fast')")
