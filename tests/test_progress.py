"""Long work is visible in every setting (issue 16): a rich bar with ETA in a terminal, plain lines
(start, every few seconds, end) in a log, a pipe or under nohup."""

import io
import time

from rich.console import Console

from blind_cli.progress import PlainProgress, duration, eta, progress


def test_plain_progress_prints_a_line_at_the_start_periodically_and_at_the_end():
    out = io.StringIO()
    bar = progress(Console(file=out, width=60), interval=0.05)
    assert isinstance(bar, PlainProgress)
    task = bar.add_task("demos", total=4, stats="")
    with bar:
        for i in range(4):
            time.sleep(0.06)
            bar.update(task, completed=i + 1, stats=f"[green]{i + 1} accepted[/]")
        time.sleep(0.12)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("demos 0/4 (0%) · 0 s elapsed")
    assert len(lines) >= 4  # more than the first and the last: the periodic ones
    assert any("ETA" in line for line in lines[1:-1])
    assert lines[-1].startswith("demos 4/4 (100%) 4 accepted · ") and lines[-1].endswith("elapsed (done)")
    assert all("[green]" not in line for line in lines)  # markup stripped: a log is plain text


def test_a_terminal_gets_a_rich_bar_with_an_eta():
    from rich.progress import Progress, TimeRemainingColumn

    bar = progress(Console(file=io.StringIO(), force_terminal=True))
    assert isinstance(bar, Progress) and any(isinstance(c, TimeRemainingColumn) for c in bar.columns)


def test_eta_and_durations():
    assert eta(10.0, 0, 5) is None and eta(10.0, 2, 4) == 10.0 and eta(10.0, 4, 4) == 0.0
    assert duration(8.2) == "8 s" and duration(75) == "1 min 15 s" and duration(3725) == "1 h 02 min"


def test_a_roadmap_build_through_a_pipe_prints_progress_lines(tmp_path):
    import yaml
    from typer.testing import CliRunner

    from blind_cli.app import app
    from blind_cli.scenario import resolve_scenario

    doc = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    doc.setdefault("roadmap", {}).update(demos=1, vet=False, keyposes=5)
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(doc))
    result = CliRunner().invoke(
        app, ["build-roadmap", str(path), "-o", str(tmp_path / "one.npz"), "--no-plot"], terminal_width=400
    )
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert any(line.startswith("demos 0/1 (0%) · ") for line in lines)
    assert any(line.startswith("demos 1/1 (100%)") and line.endswith("(done)") for line in lines)
