"""The person in the loop: one numbering in every view, what the person is told, what is recorded."""

import io
import json
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from rich.console import Console

from blind_cli.contracts import Critique, Guidance, LabelUnits, PlanResult, number_spans
from blind_cli.critics.terminal import TerminalCritic
from blind_cli.loop import Query
from blind_cli.record import query_record
from blind_cli.viz.critique import BAD, GOOD, critique_figure
from blind_cli.world.problems import sample_problem

TIMESTEPS = np.array([0, 2, 4, 6, 12, 14, 16, 18, 19, 20])  # 9 guidance edges of uneven length, T = 20


@pytest.fixture(scope="module")
def problem(scenario, robot):
    return sample_problem(scenario, robot, 0)


@pytest.fixture(scope="module")
def proposal(problem, robot):
    Q = np.linspace(problem.start, problem.goal, 21)
    guidance = Guidance(np.arange(10), np.arange(100, 109), TIMESTEPS, robot.fk_many(Q[TIMESTEPS]), Q[TIMESTEPS])
    return Q, guidance


def drawn_numbers(ax) -> list[int]:
    return sorted(int(t.get_text()) for t in ax.texts if t.get_text().strip().isdigit())


def test_one_numbering_in_table_prompts_pictures_html_and_record(scenario, problem, proposal, tmp_path):
    Q, guidance = proposal
    out = io.StringIO()
    critic = TerminalCritic(TerminalCritic.Options(html=True, png=False, assume_tty=True, output_dir=str(tmp_path)),
                            stdin=io.StringIO("n\nbad: 3-5,7-9\ny\ny\ny\n"), console=Console(file=out, width=160))
    critique = critic.review(problem, Q, guidance)
    text = out.getvalue()

    table = [(int(k), int(a), int(b)) for k, a, b in re.findall(r"^\s*(\d+)\s+(\d+)-(\d+)\s", text, re.M)]
    numbers = [k for k, _, _ in table]
    assert numbers == list(range(1, 10))  # one row per guidance edge
    assert [(a, b) for _, a, b in table] == list(zip(TIMESTEPS[:-1], TIMESTEPS[1:]))  # its waypoints
    asked = {int(k) for k in re.findall(r"Segment (\d+) good\?", text)}
    assert asked == {1, 2, 6}  # the range answer labelled the rest
    units = LabelUnits.of(20, guidance)
    good = units.labels(critique.segment_labels)
    assert [k + 1 for k in np.flatnonzero(~good)] == [3, 4, 5, 7, 8, 9]

    fig = critique_figure(problem, Q, guidance, critique)
    view3, top, strip = fig.axes[:3]
    for ax in (view3, top, strip):  # every number drawn is a table row, every row is drawn once
        assert drawn_numbers(ax) == numbers
    for ax in (view3, top):
        for t in ax.texts:
            assert t.get_color() == (GOOD if good[int(t.get_text()) - 1] else BAD)
    assert "rejected, bad segments 3-5, 7-9 of 9" in fig._suptitle.get_text()
    plt.close(fig)

    html = (tmp_path / "problem0-query1.html").read_text()
    data = json.loads(re.search(r"const D = (.*?);\n", html).group(1))
    assert sorted({u + 1 for u in data["units"]}) == numbers and data["unitKind"] == "guidance edge"
    assert data["units"] == units.of_segment.tolist()

    query = Query(1, guidance, PlanResult(Q, PlanResult.CONVERGED), critique)
    record = json.loads(json.dumps(query_record(query)))
    assert record["critique"]["numbers"] == numbers and record["critique"]["unit"] == "guidance edge"
    assert record["critique"]["good"] == good.tolist()
    assert record["critique"]["waypoints"] == [[a, b] for _, a, b in table]
    assert record["critique"]["roadmap_edges"] == list(range(100, 109))
    assert record["labels"] == units.segment_labels(good).tolist() == critique.segment_labels.tolist()


def test_without_guidance_the_units_are_the_trajectory_segments(problem):
    Q = np.linspace(problem.start, problem.goal, 6)
    critique = Critique(False, np.array([True, False, False, True, False]))
    fig = critique_figure(problem, Q, None, critique)
    assert drawn_numbers(fig.axes[0]) == [1, 2, 3, 4, 5]
    assert "bad segments 2-3, 5 of 5" in fig._suptitle.get_text()
    plt.close(fig)


def test_number_spans():
    assert number_spans([3, 4, 5, 9]) == "3-5, 9"
    assert number_spans([1]) == "1" and number_spans([]) == "none"
