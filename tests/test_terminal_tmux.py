"""`blind solve` with a scenario whose critic is `terminal`, answered in tmux as a person would:
keys typed into a real terminal (send-keys), the screen read back (capture-pane)."""

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.scenario import resolve_scenario

TMUX = shutil.which("tmux")
pytestmark = pytest.mark.skipif(TMUX is None, reason="tmux is not installed (apt-get install tmux)")


class Pane:
    """One tmux session on a private server socket (never the user's tmux server)."""

    def __init__(self, command: str, socket: str):
        self.base = [TMUX, "-L", socket]
        subprocess.run(self.base + ["new-session", "-d", "-s", "person", "-x", "200", "-y", "80", command], check=True)

    def screen(self) -> str:
        out = subprocess.run(
            self.base + ["capture-pane", "-p", "-J", "-S", "-3000", "-t", "person"], capture_output=True, text=True
        )
        return out.stdout

    def wait_for(self, pattern: str, timeout: float, after: int = 0) -> re.Match:
        """The first match of ``pattern`` in the screen text after offset ``after``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = re.compile(pattern, re.M).search(self.screen(), after)
            if m:
                return m
            time.sleep(0.5)
        raise AssertionError(f"waited {timeout:.0f} s for {pattern!r}; the screen:\n{self.screen()[-4000:]}")

    def type(self, text: str) -> None:
        subprocess.run(self.base + ["send-keys", "-t", "person", "-l", text], check=True)
        subprocess.run(self.base + ["send-keys", "-t", "person", "Enter"], check=True)

    def close(self) -> None:
        subprocess.run(self.base + ["kill-server"], capture_output=True)


def test_a_person_answers_blind_solve_in_a_real_terminal(tmp_path):
    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["critic"] = {"name": "terminal"}
    scenario = tmp_path / "fetch_box_person.yaml"
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    blind = Path(sys.executable).parent / "blind"
    env = f"-u COLUMNS -u LINES BLIND_CACHE={shlex.quote(os.environ['BLIND_CACHE'])}"  # the pane's own size
    command = (
        f"env {env} {shlex.quote(str(blind))} solve {shlex.quote(str(scenario))} --seed 0 -q 2 --participant p01 "
        f"-o {shlex.quote(str(out))}; echo EXIT=$?; sleep 600"
    )
    pane = Pane(command, f"blind-test-{os.getpid()}")
    try:
        # the roadmap (vetted by the oracle, not by the person) may be built first: minutes
        first = pane.wait_for(r"Accept this trajectory\? \[y/n\] $", timeout=900)
        screen = pane.screen()
        assert "stdin is not a TTY" not in screen
        assert re.search(r"wrote file:///\S+problem0-query1\.html", screen)  # a clickable link, not a bare path
        rows = [int(k) for k in re.findall(r"^\s*(\d+)\s+\d+-\d+\s", screen[: first.start()], re.M)]
        n = len(rows)
        assert rows == list(range(1, n + 1)) and n >= 2
        pane.type("n")
        asked = pane.wait_for(r"Segment 1 good\? \[y/n\].*$", timeout=30, after=first.end())
        pane.type("?")  # help, then the question again
        again = pane.wait_for(r"Segment 1 good\? \[y/n\].*$", timeout=30, after=asked.end())
        pane.type("bad: 1")
        pane.wait_for(r"Segment 2 good\? \[y/n\].*$", timeout=30, after=again.end())
        pane.type(f"good: 2-{n}")
        changed = pane.wait_for(r"What changed: .*", timeout=120, after=again.end())
        second = pane.wait_for(r"Accept this trajectory\? \[y/n\] $", timeout=300, after=changed.end())
        pane.type("y")
        confirm = re.compile(r"Accept anyway\? \[y/n\] $", re.M)
        end = re.compile(r"^EXIT=(\d+)", re.M)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            screen = pane.screen()
            if confirm.search(screen, second.end()):  # it passes through the sensed map: asked again
                pane.type("y")
                second = confirm.search(screen, second.end())
            if end.search(screen):
                break
            time.sleep(0.5)
        assert end.search(pane.screen()).group(1) == "0", pane.screen()[-3000:]
    finally:
        pane.close()

    record = json.loads((out / "episode.json").read_text())
    first_q, second_q = record["queries"]
    assert first_q["critique"]["numbers"] == rows
    assert first_q["critique"]["good"] == [False] + [True] * (n - 1)
    person = first_q["person"]
    assert person["interface"] == "terminal" and person["participant"] == "p01"
    assert [a["answer"] for a in person["answers"]] == ["n", "bad: 1", f"good: 2-{n}"]
    times = [a["t_s"] for a in person["answers"]]
    assert times == sorted(times) and person["decide_s"] == times[0] <= person["total_s"] == times[-1]
    assert len(person["truth_good"]) == n
    assert second_q["accepted"] and second_q["person"]["answers"][0]["answer"] == "y" and record["finished"] is True

    result = CliRunner().invoke(app, ["report", str(out)], terminal_width=160)
    assert result.exit_code == 0, result.output
    median = sorted(q["person"]["total_s"] for q in record["queries"])
    assert f"median decision time: {sum(median) / 2:.1f} s per query" in result.output
    assert (out / "answers.csv").read_text().count("\n") == 3  # header + one row per query
