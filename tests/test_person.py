"""The person in the loop: one numbering in every view, what the person is told, what is recorded."""

import io
import json
import re
from typing import TYPE_CHECKING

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

if TYPE_CHECKING:
    from blind_cli.world.sensor import SensedMap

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
    critic = TerminalCritic(
        TerminalCritic.Options(html=True, png=False, assume_tty=True, output_dir=str(tmp_path)),
        stdin=io.StringIO("n\nbad: 3-5,7-9\ny\ny\ny\n"),
        console=Console(file=out, width=160),
    )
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
    data = json.loads(re.search(r"window.BLIND_DATA = (.*?); window.BLIND_API", html).group(1))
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


# --- what the person is told -------------------------------------------------------------------


def straight_map() -> "SensedMap":
    """A sensed map that saw free space everywhere around the little roadmap below."""
    from blind_cli.collision import Boxes
    from blind_cli.world.sensor import FREE, SensedMap

    res, origin = 0.1, np.array([-10, -10, 0])
    return SensedMap(
        res, np.zeros((0, 3)), Boxes.empty(), np.eye(4), origin, np.full((30, 30, 20), FREE, np.uint8), np.zeros((0, 3))
    )


@pytest.fixture(scope="module")
def two_routes():
    """Two demos from x=0 to x=1: A straight (short), B bowed out to y=0.3 (long)."""
    from blind_cli.roadmap import Roadmap, connect_poses

    def pose(p):
        P = np.eye(4)
        P[:3, 3] = p
        return P

    x = np.linspace(0, 1, 6)
    demos = [np.stack([x, np.zeros(6), np.ones(6)], 1), np.stack([x, 0.3 * np.sin(np.pi * x), np.ones(6)], 1)]
    rm = Roadmap.from_poses(
        [np.array([pose(p) for p in d]) for d in demos], [np.zeros((6, 2)), np.ones((6, 2))], k=3, radius=0.35
    )  # cross edges both ways between the two demos
    return connect_poses(
        rm, pose([-0.05, 0, 1]), pose([1.05, 0, 1]), np.zeros(2), np.ones(2), straight_map(), connect_k=2
    )


def test_what_changed_says_which_costs_moved_and_where_the_guidance_goes(two_routes):
    from blind_cli.critics.explain import repeated_bad_edges, what_changed, why_kept
    from blind_cli.learners.penalty import Penalty
    from blind_cli.loop import Learned
    from blind_cli.roadmap import base_costs, guidance_search

    g = two_routes
    learner = Penalty()
    before = learner.reset(g, np.random.default_rng(0))
    assert np.array_equal(before, base_costs(g))
    first = guidance_search(g, before, 21)
    units = LabelUnits.of(20, first)
    assert set(g.demo[first.vertices[1:-1]]) == {0}  # the straight route, demo A
    bad = np.ones(len(units), dtype=bool)
    bad[1] = False
    critique = Critique(False, units.segment_labels(bad))
    query = Query(1, first, PlanResult(np.zeros((21, 2)), PlanResult.CONVERGED), critique)

    after = learner.update(g, first, critique.labels())
    text = what_changed(Learned(query, g, before, after, "Penalty"), units, 21)
    assert text.startswith("What changed: Penalty changed 1 of") and "raised segment 2 " in text
    assert "(you called 2 bad)" in text and "the next guidance moves away from segment" in text
    nxt = guidance_search(g, after, 21)
    left = [k + 1 for k, e in enumerate(first.edges) if e not in set(nxt.edges)]
    assert number_spans(left) in text and 2 in left

    same = what_changed(Learned(query, g, before, before.copy(), "Penalty"), units, 21)
    assert "left every edge cost as it was; the next guidance is the same route" in same
    plain = what_changed(Learned(Query(1, None, query.plan, critique), None, None, None), units, 21)
    assert "nothing is learned without a task model" in plain

    # the same route proposed again: the person is told it repeats what they called bad, and why
    repeats = repeated_bad_edges(first, units, [(first, units, critique)])
    assert repeats == {1: ["proposal 1 (segment 2 there)"]}
    why = why_kept(g, before, int(first.edges[1]))
    m = re.search(r"it costs ([\d.]+) through this edge and ([\d.]+) by the best of the (\d+) other", why)
    assert m and float(m.group(1)) <= float(m.group(2)), why
    assert f"its learned cost is {before[first.edges[1]]:.3f}" in why


class ScriptedPerson:
    """A person critic whose answers are a script (the interface part of PersonCritic replaced)."""

    @staticmethod
    def make(answers, **options):
        from blind_cli.critics.person import Answer, Clock, PersonCritic

        class Scripted(PersonCritic):
            interface = "script"

            def __init__(self):
                super().__init__(PersonCritic.Options(html=False, png=False, **options))
                self.told, self.shown = [], []

            def ask(self, proposal):
                self.shown.append(proposal)
                clock = Clock()
                accepted, labels = answers.pop(0)
                clock.note("verdict", "y" if accepted else "n", decision=True)
                if not accepted:
                    clock.note("labels", str(labels))
                return Answer(
                    accepted, np.asarray(labels, dtype=bool), clock.response(self.interface, "s1", proposal.truth_good)
                )

            def tell(self, text):
                self.told.append(text)

        return Scripted()


def test_a_repeated_bad_edge_is_pointed_out_and_times_and_truth_are_recorded(scenario, robot, proposal):
    from blind_cli.loop import Learned

    Q, guidance = proposal
    problem = sample_problem(scenario, robot, 2)  # its straight line passes through the sensed front wall
    bad3 = [True, True, False] + [True] * 6
    critic = ScriptedPerson.make([(False, bad3), (True, [True] * 9)])
    Q = np.linspace(problem.start, problem.goal, 21)
    critique = critic.review(problem, Q, guidance)
    assert critique.segment_labels.tolist() == LabelUnits.of(20, guidance).segment_labels(bad3).tolist()
    shown = critic.shown[0]
    assert shown.penetrating == [k for k, f in enumerate(shown.facts) if f.sensed_clearance < 0] != []
    assert any("through what the camera saw" in n and "asks you to confirm" in n for n in shown.notes)
    for k in shown.penetrating:
        assert "into the sensed map" in shown.facts[k].remarks[0]
    assert all(0 <= f.seen <= 1 for f in shown.facts)
    assert len(critique.response.truth_good) == 9 and critique.response.participant == "s1"
    assert critique.response.decide_s <= critique.response.total_s

    critic.learned(Learned(Query(1, guidance, PlanResult(Q, PlanResult.CONVERGED), critique), None, None, None))
    assert critic.told == [
        "What changed: nothing is learned without a task model; the next proposal is planned afresh."
    ]
    critic.review(problem, Q, guidance)  # the same guidance again
    again = critic.shown[1]
    assert again.query == 2 and "you called it bad in proposal 1 (segment 3 there)" in again.facts[2].remarks
    assert any(n.startswith("Segment 3 is an edge you called bad in proposal 1 (segment 3 there)") for n in again.notes)


def test_the_terminal_asks_again_before_accepting_a_trajectory_through_the_sensed_map(scenario, robot):
    problem = sample_problem(scenario, robot, 2)
    Q = np.linspace(problem.start, problem.goal, 6)
    out = io.StringIO()
    critic = TerminalCritic(
        TerminalCritic.Options(html=False, png=False, assume_tty=True),
        stdin=io.StringIO("y\nn\nbad: 3-5\ny\ny\n"),
        console=Console(file=out, width=200),
    )
    critique = critic.review(problem, Q, None)
    text = out.getvalue()
    assert "Accept anyway? [y/n]" in text and not critique.accepted
    assert critique.segment_labels.tolist() == [True, True, False, False, False]
    answers = [a for _, _, a in critique.response.answers]
    assert answers == ["y", "n", "bad: 3-5", "y", "y"] and critique.response.decide_s == critique.response.answers[0][0]
    assert "What the robot knew" in text and "clearance" in text

    critic = TerminalCritic(
        TerminalCritic.Options(html=False, png=False, assume_tty=True),
        stdin=io.StringIO("y\ny\n"),
        console=Console(file=io.StringIO(), width=200),
    )
    assert critic.review(problem, Q, None).accepted  # confirmed


def test_demonstrations_are_vetted_by_the_oracle_when_the_scenario_critic_is_a_person(scenario, tmp_path):
    from blind_cli.methods import automatic_critic_section, needs_person
    from blind_cli.roadmap_cache import roadmap_key

    person = scenario.model_copy(update={"critic": scenario.critic.model_copy(update={"name": "terminal"})})
    assert needs_person("terminal") and not needs_person("oracle")
    assert automatic_critic_section(person).name == "oracle"
    assert roadmap_key(person) == roadmap_key(scenario)  # the same cached roadmap


def test_a_benchmark_refuses_a_person_critic(tmp_path):
    from blind_cli.benchmark.runner import plan_benchmark
    from blind_cli.errors import BlindError
    from blind_cli.scenario import resolve_scenario

    with pytest.raises(BlindError, match="asks a person"):
        plan_benchmark(resolve_scenario("fetch_box"), "blind", 1, 0, 1, "terminal", None, tmp_path)


# --- the arm, the scene, the legend ------------------------------------------------------------


def test_the_critique_picture_shows_the_arm_panels_not_triple_lines_and_a_legend_for_every_mark(problem, proposal):
    from blind_cli.viz.scene import THIN

    Q, guidance = proposal
    units = LabelUnits.of(20, guidance)
    critique = Critique(False, units.segment_labels(np.arange(9) % 3 > 0))
    fig = critique_figure(problem, Q, guidance, critique)
    view3, top = fig.axes[:2]
    poses = sum(len({a, (a + b + 1) // 2} - {b + 1}) for a, b in (units.segments(k) for k in range(9))) + 1
    for ax in (view3, top):
        arms = [line for line in ax.lines if line.get_gid() == "arm"]
        assert len(arms) == poses  # a few arm poses per segment, each through every joint and the hand
        assert all(
            len(line.get_xydata() if ax is top else line.get_data_3d()[0]) == problem.robot.dof + 1 for line in arms
        )
        for ob in problem.scene.obstacles:
            drawn = [line for line in ax.lines if line.get_gid() == f"scene:{ob.name}"]
            thin = min(ob.size) <= THIN * max(ob.size)
            assert len(drawn) == (1 if thin else 12), ob.name  # a wall is one outline, not two faces' edges
    legend = {t.get_text() for t in fig.legends[0].get_texts()}
    for mark in (
        "true scene, sensed",
        "true scene, unseen",
        "sensed voxels",
        "good segment",
        "bad segment",
        "arm (joints) at a segment's start and middle",
        "waypoint",
        "guidance pose",
        "start",
        "goal",
    ):
        assert mark in legend
    plt.close(fig)


def test_the_html_view_draws_the_arm_and_names_every_mark(problem, proposal, tmp_path):
    from blind_cli.viz.html import page, view_data
    from blind_cli.viz.scene import arm_spheres

    Q, guidance = proposal
    data = view_data(problem, Q, guidance)
    assert data["arm"] == arm_spheres(problem.robot).tolist() and 0 < sum(data["arm"]) < len(data["radii"])
    assert len(data["anchors"]) == 9 == len(set(data["units"]))
    walls = [o for o, ob in zip(data["obstacles"], problem.scene.obstacles) if ob.name.endswith("wall")]
    assert walls and all(len(o["faces"]) == 1 and len(o["lines"]) == 1 for o in walls)
    html = page(data)
    for mark in (
        "true scene, seen by the camera",
        "true scene, not seen",
        "sensed voxels",
        "robot at the slider",
        "its arm, in the colour of the segment",
        "where that segment starts and ends",
        "good segment",
        "waypoint",
        "guidance pose",
        "start",
        "goal",
        "hand at the slider",
    ):
        assert mark in html


def test_the_view_draws_the_robots_own_meshes_when_a_package_has_them(problem, proposal):
    import importlib.util

    from blind_cli.viz.html import view_data
    from blind_cli.viz.meshes import _mesh_sources, read_stl, robot_meshes, thin

    if importlib.util.find_spec("rtbdata") is None:
        pytest.skip("rtb-data (the meshes extra, Fetch's meshes) is not installed")
    robot = problem.robot
    meshes = robot_meshes(robot)
    assert [link for link, _, _ in meshes] == list(dict.fromkeys(robot.sphere_links))  # every link with spheres
    q = np.zeros(robot.dof)
    centres = robot.sphere_centers(q[None])[0]
    for link, vertices, faces in meshes:
        assert 0 < len(faces) <= 300 and faces.max() < len(vertices)
        T = robot.fk(q, link)
        world = vertices @ T[:3, :3].T + T[:3, 3]
        mine = [i for i, name in enumerate(robot.sphere_links) if name == link]
        near = np.linalg.norm(world[:, None] - centres[mine][None], axis=-1) <= robot.sphere_radii[mine] + 0.02
        assert near.any(axis=1).mean() > 0.95, link  # the mesh sits where the link's spheres are
    Q, guidance = proposal
    data = view_data(problem, Q, guidance)
    assert np.array(data["linkPoses"]).shape == (len(data["ee"]), len(meshes), 12)
    assert "meshes" not in view_data(problem, Q, guidance, meshes=False)
    v, f = read_stl(_mesh_sources("fetch")["wrist_roll_link"][0])
    v2, f2 = thin(v, f, 100)
    assert len(f2) <= 100 < len(f) and np.ptp(v2, axis=0).max() <= np.ptp(v, axis=0).max() + 1e-9


def test_a_session_stopped_midway_keeps_every_answer_given(tmp_path):
    """The person stops after one critique (here: their input ends): episode.json holds it, unfinished."""
    import yaml
    from typer.testing import CliRunner

    from blind_cli.app import app
    from blind_cli.scenario import resolve_scenario

    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["critic"] = {"name": "terminal", "options": {"assume_tty": True, "png": False, "html": False}}
    scenario = tmp_path / "person.yaml"
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app,
        ["solve", str(scenario), "-m", "p-trajopt", "--seed", "1", "-q", "3", "--participant", "p9", "-o", str(out)],
        input="n\nbad: 1-3\ngood: 4-20\n",
    )
    assert result.exit_code != 0 and "input ended" in str(result.exception)
    record = json.loads((out / "episode.json").read_text())
    assert record["finished"] is False and record["n_queries"] == 1
    q = record["queries"][0]
    assert q["critique"]["unit"] == "trajectory segment" and q["critique"]["good"][:4] == [False, False, False, True]
    assert q["person"]["participant"] == "p9" and [a["answer"] for a in q["person"]["answers"]][:2] == ["n", "bad: 1-3"]
