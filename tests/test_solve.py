"""``blind solve`` end to end: Algorithm 1 with the oracle, the episode record, the pictures."""

import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.collision import Boxes, path_is_free
from blind_cli.loop import EpisodeStreams, solve
from blind_cli.methods import build_critic, build_method
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import sample_problem

runner = CliRunner()


def run_solve(tmp_path, *args):
    out = tmp_path / "solve"
    result = runner.invoke(app, ["solve", *args, "-o", str(out)])
    assert result.exit_code in (0, 1), result.output
    record = json.loads((out / "episode.json").read_text())
    assert result.exit_code == (0 if record["success"] else 1)  # 1: no trajectory was accepted (--help says so)
    return out, record


def check_record(record, max_queries):
    assert 1 <= record["n_queries"] == len(record["queries"]) <= max_queries
    for key in (
        "scenario",
        "method",
        "seed",
        "success",
        "joint_names",
        "true_scene",
        "start",
        "goal",
        "final_trajectory",
    ):
        assert key in record
    assert {"type", "size", "position", "quaternion_xyzw"} <= set(record["true_scene"][0])
    for i, q in enumerate(record["queries"]):
        assert {"guidance", "waypoints", "labels", "plan_status", "timings"} <= set(q)
        assert len(q["labels"]) == len(q["waypoints"]) - 1
        # the oracle accepts exactly the trajectories it labels all good; only the last may be accepted
        assert q["accepted"] == all(q["labels"])
        assert q["accepted"] == (record["success"] and i == len(record["queries"]) - 1)


def test_solve_blind_with_the_oracle_writes_the_episode_and_repeats_itself(tmp_path):
    out, record = run_solve(tmp_path, "fetch_box", "--seed", "3", "--max-queries", "3")
    check_record(record, 3)
    assert record["method"] == "blind" and record["queries"][0]["guidance"] is not None
    assert len(list(out.glob("query_*.png"))) == record["n_queries"]
    _, again = run_solve(tmp_path / "again", "fetch_box", "--seed", "3", "--max-queries", "3")
    for a, b in zip(record["queries"], again["queries"], strict=True):
        assert a["labels"] == b["labels"] and a["guidance"] == b["guidance"]
        assert np.allclose(a["waypoints"], b["waypoints"])


def test_solve_with_a_third_party_critic(tmp_path):
    _, record = run_solve(
        tmp_path, "fetch_box", "--critic", "noisy-oracle", "--method", "p-trajopt", "--seed", "1", "--max-queries", "2"
    )
    assert 1 <= record["n_queries"] <= 2 and record["queries"][0]["guidance"] is None


@pytest.fixture(scope="module")
def open_scene(tmp_path_factory):
    """fetch_box's regions with the box taken away but one wall piece, where an accepted plan is likely."""
    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["scene"]["objects"] = [o for o in data["scene"]["objects"] if o["name"] == "right_wall"]
    path = tmp_path_factory.mktemp("open") / "open_scene.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def test_accepted_trajectory_is_free_of_the_true_scene(open_scene, robot):
    method = build_method(open_scene, "p-trajopt")
    critic = build_critic(open_scene, "oracle")
    accepted = 0
    for seed in (0, 1, 2):
        problem = sample_problem(open_scene, robot, seed)
        episode = solve(
            problem, method.planner, critic, 3, EpisodeStreams.split(np.random.default_rng(seed)), method="p-trajopt"
        )
        if episode.success:
            accepted += 1
            # checked again with the numpy sphere model: independent of the oracle's coal code
            ok, clearance = path_is_free(
                robot, episode.final_trajectory, Boxes.from_obstacles(problem.scene.obstacles), 0.0, 0.01, 0.005
            )
            assert ok, clearance.min()
    assert accepted >= 1


def test_plan_is_query_1_of_solve(tmp_path, robot):
    """``blind plan`` seeds like ``blind solve``: the same guidance and waypoints as its first query."""
    from blind_cli.roadmap import Roadmap
    from blind_cli.scenario import RoadmapSpec

    sc = load_scenario(resolve_scenario("fetch_box"))
    problem = sample_problem(sc, robot, 3)
    demo = np.linspace(problem.start, problem.goal, 12)
    # made up in no scene: fetch_box registers demos, these have no frame and stay put
    rm = Roadmap.from_demos(
        [demo, demo + 0.01], robot, RoadmapSpec(keyposes=5, k=1), metadata={"demo_frames": [None, None]}
    ).save(tmp_path / "rm.npz")
    for method, extra in (("blind", ["--roadmap", str(rm)]), ("r-blind", ["--roadmap", str(rm)]), ("p-trajopt", [])):
        _, episode = run_solve(
            tmp_path / method, "fetch_box", "--seed", "3", "--max-queries", "1", "-m", method, *extra
        )
        out = tmp_path / method / "plan"
        result = runner.invoke(app, ["plan", "fetch_box", "--seed", "3", "-m", method, "-o", str(out), *extra])
        assert result.exit_code == 0, result.output
        plan = json.loads((out / "plan.json").read_text())
        first = episode["queries"][0]
        assert plan["waypoints"] == first["waypoints"], method  # bit for bit
        assert plan["guidance"] == first["guidance"] and (plan["guidance"] is None) == (method == "p-trajopt")
