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
