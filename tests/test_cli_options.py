"""Command-line options are range-checked in every command, outputs that cannot be written are one
line, and the conventions a user expects hold (issue 16): --version, shell completion,
``python -m blind_cli``, the exit status of ``blind solve``, the listings."""

import importlib.metadata
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from blind_cli import registry
from blind_cli.app import app
from blind_cli.cli import main
from blind_cli.scenario import with_demos

runner = CliRunner()


def blind(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    """``blind ARGS`` through the real entry point (``cli.main``): exit code, stdout, stderr."""
    monkeypatch.setattr(sys, "argv", ["blind", *args])
    previous = signal.getsignal(signal.SIGTERM)
    try:
        with pytest.raises(SystemExit) as exit_:
            main()
    finally:
        signal.signal(signal.SIGTERM, previous)
    out = capsys.readouterr()
    return exit_.value.code, out.out, out.err


@pytest.mark.parametrize(
    "args, option",
    [
        (["solve", "--seed", "-1"], "--seed"),  # was a traceback
        (["plan", "--seed", "-1"], "--seed"),  # was a traceback
        (["inspect", "--seed", "-1"], "--seed"),  # was a traceback
        (["build-roadmap", "--seed", "-1"], "--seed"),
        (["benchmark", "--seed", "-1"], "--seed"),
        (["solve", "--max-queries", "0"], "--max-queries"),  # silently ran 10 queries
        (["solve", "-q", "-1"], "--max-queries"),  # exited 0
        (["benchmark", "--max-queries", "0"], "--max-queries"),
        (["solve", "--demos", "0"], "--demos"),
        (["build-roadmap", "--demos", "100000"], "--demos"),
        (["benchmark", "--demos", "0"], "--demos"),
        (["benchmark", "--problems", "0"], "--problems"),
        (["build-roadmap", "--jobs", "0"], "--jobs"),
        (["benchmark", "--jobs", "100000"], "--jobs"),
        (["solve", "--no-such-option"], "--no-such-option"),
    ],
)
def test_an_option_out_of_range_is_one_line_and_exit_2(monkeypatch, capsys, args, option):
    code, _, err = blind(monkeypatch, capsys, *args)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: blind {args[0]}: ") and option in lines[0], err


@pytest.mark.parametrize("command", ["solve", "plan", "inspect"])
def test_an_output_directory_that_is_a_file_is_one_line(monkeypatch, capsys, tmp_path, command):
    taken = tmp_path / "taken"
    taken.write_text("mine")
    code, _, err = blind(monkeypatch, capsys, command, "fetch_box", "-o", str(taken))
    assert (
        code == 2
        and err.strip() == f"error: --out {taken}: is a file, expected a directory (or a path that does not exist yet)"
    )
    assert taken.read_text() == "mine"


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc, where no directory can be made")
@pytest.mark.parametrize("command", ["solve", "plan", "inspect", "build-roadmap", "benchmark"])
def test_an_output_directory_that_cannot_be_made_is_one_line_before_any_work(monkeypatch, capsys, command):
    """Even root cannot make a directory in /proc: inspect used to sense and draw, then fail writing
    its picture with a FileNotFoundError traceback."""
    out = "/proc/blind-cannot/out" + (".npz" if command == "build-roadmap" else "")
    option = "--output" if command == "benchmark" else "--out"
    code, stdout, err = blind(monkeypatch, capsys, command, "fetch_box", "-o", out)
    where = "/proc/blind-cannot" if command == "build-roadmap" else out
    assert (
        code == 2 and err.strip() == f"error: {option} {where}: cannot create the directory: No such file or directory"
    )
    assert "roadmap" not in stdout and "problem" not in stdout  # nothing was done first


def test_benchmark_and_build_roadmap_refuse_an_output_of_the_wrong_kind(monkeypatch, capsys, tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("mine")
    code, _, err = blind(monkeypatch, capsys, "benchmark", "fetch_box", "-o", str(taken))
    assert code == 2 and err.startswith(f"error: --output {taken}: is a file") and len(err.strip().splitlines()) == 1
    code, _, err = blind(monkeypatch, capsys, "build-roadmap", "fetch_box", "-o", str(tmp_path))
    assert (
        code == 2 and err.startswith(f"error: --out {tmp_path}: is a directory") and len(err.strip().splitlines()) == 1
    )


def test_demos_overrides_the_scenario_and_the_roadmap_cache_key(scenario):
    from blind_cli.roadmap_cache import roadmap_key

    fewer = with_demos(scenario, 7)
    assert fewer.roadmap.demos == 7 and with_demos(scenario, None) is scenario
    assert roadmap_key(fewer) != roadmap_key(scenario)


def test_solve_help_states_its_exit_status():
    result = runner.invoke(app, ["solve", "--help"], terminal_width=200)
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    assert (
        "Exit status: 0 if the critic accepted a trajectory, 1 if it accepted none in --max-queries, 2 on bad input"
        in text
    )


def test_version_and_python_m():
    expected = f"blind {importlib.metadata.version('blind')}"
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == expected
    proc = subprocess.run([sys.executable, "-m", "blind_cli", "--version"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == expected, proc.stderr


def test_shell_completion_completes_commands_and_options():
    script = Path(sys.executable).with_name("blind")
    if not script.exists():
        pytest.skip("no blind script next to this Python (not installed in this environment)")
    env = {**os.environ, "_BLIND_COMPLETE": "complete_bash", "COMP_WORDS": "blind sol", "COMP_CWORD": "1"}
    proc = subprocess.run([str(script)], capture_output=True, text=True, env=env, timeout=120)
    assert proc.stdout.split() == ["solve"], proc.stderr
    env.update(COMP_WORDS="blind solve --max", COMP_CWORD="2")
    proc = subprocess.run([str(script)], capture_output=True, text=True, env=env, timeout=120)
    assert proc.stdout.split() == ["--max-queries"], proc.stderr
    result = runner.invoke(app, ["--help"], terminal_width=200)
    assert "--install-completion" in result.output and "BLIND_CACHE" in result.output


def test_scenarios_prints_the_install_extra_verbatim():
    result = runner.invoke(app, ["scenarios"], terminal_width=400)
    assert result.exit_code == 0 and "pip install 'blind[panda]'" in result.output  # was 'blind' (rich markup)


def test_plugins_reports_a_missing_extra_instead_of_ok():
    from importlib.metadata import EntryPoint

    panda = registry.scan("robots")["panda"][0]
    assert panda.entry_point.extras == ["panda"]
    installed = not registry.missing_requirements(panda.distribution, ["panda"])
    assert (registry.status(panda) == "ok") == installed
    # an entry point whose extra (here: ray) is not installed is reported as such, with the command
    if registry.missing_requirements("blind", ["ray"]):
        fake = registry.Plugin(
            "robots",
            "panda-on-ray",
            "blind_cli.robot:load_panda",
            "blind",
            EntryPoint("panda-on-ray", "blind_cli.robot:load_panda [ray]", "blind.robots"),
        )
        assert registry.status(fake).startswith("needs ray") and "pip install 'blind[ray]'" in registry.status(fake)


def test_the_suite_uses_its_own_cache_never_the_users():
    import conftest
    from blind_cli.roadmap_cache import cache_dir

    assert str(cache_dir()) == conftest.TEST_CACHE
    if conftest.USER_CACHE:
        assert os.path.realpath(conftest.USER_CACHE) != os.path.realpath(conftest.TEST_CACHE)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("[0.1]", "--critic-options: expected a mapping"),
        ("{a: [", "--critic-options: not YAML"),
        ("{flip_probability: 2}", "critic.options.flip_probability"),
    ],
)
def test_critic_options_are_checked_in_one_line_before_any_work(monkeypatch, capsys, tmp_path, text, expected):
    pytest.importorskip("blind_noisy_critic", reason="pip install -e plugins/blind-noisy-critic")
    code, out, err = blind(
        monkeypatch,
        capsys,
        "benchmark",
        "--critic",
        "noisy-oracle",
        "--critic-options",
        text,
        "-o",
        str(tmp_path / "x"),
    )
    assert code == 2 and expected in err and len(err.strip().splitlines()) == 1, (out, err)
    assert not (tmp_path / "x").exists()
