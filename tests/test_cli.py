"""The command line as a user meets it: help, listings, one-line errors with exit code 2."""

import subprocess
import sys

from typer.testing import CliRunner

from blind_cli import registry
from blind_cli.app import app
from blind_cli.registry import PluginError

runner = CliRunner()


def blind(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blind_cli.cli", *args], capture_output=True, text=True, timeout=120)


def test_help_lists_every_command():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in (
        "validate",
        "scenarios",
        "plugins",
        "inspect",
        "build-roadmap",
        "plan",
        "solve",
        "benchmark",
        "report",
    ):
        assert command in result.output


def test_scenarios_lists_bundled():
    result = runner.invoke(app, ["scenarios"])
    assert result.exit_code == 0 and "fetch_box" in result.output and "panda_box" in result.output


def test_plugins_table_shows_builtins_with_their_distribution():
    result = runner.invoke(app, ["plugins"], terminal_width=200)
    assert result.exit_code == 0
    for name in ("trajopt", "ompl", "oracle", "terminal", "birl", "penalty", "random", "fetch", "panda"):
        assert name in result.output
    assert "blind_cli.planners.trajopt:TrajOpt" in result.output


def test_unknown_plugin_names_the_available_ones():
    try:
        registry.get("learners", "nope")
    except PluginError as exc:
        assert "birl" in str(exc) and "penalty" in str(exc)
    else:
        raise AssertionError("expected PluginError")


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nscene: {objects: []}\n")
    for args in (["validate", str(bad)], ["inspect", str(bad)], ["solve", str(tmp_path / "missing.yaml")]):
        proc = blind(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr
        assert proc.stderr.strip().count("\n") <= 2, proc.stderr
