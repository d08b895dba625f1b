"""``blind build-roadmap`` end to end, and the reproducibility of the demonstrations."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import blind_cli.commands.roadmap  # noqa: F401  (attaches build-roadmap to the app)
from blind_cli.app import app
from blind_cli.roadmap import Roadmap

N_DEMOS = 2
SUMMARY_KEYS = {
    "n_demos",
    "n_vertices",
    "n_edges",
    "demos_colliding_with_truth",
    "seconds",
    "demos",
    "median_solve_seconds",
    "collision_check_share",
}


def with_roadmap(scenario, **changes):
    return scenario.model_copy(update={"roadmap": scenario.roadmap.model_copy(update=changes)})


@pytest.fixture(scope="module")
def paper_scenario_file(tmp_path_factory):
    """fetch_box with the paper's roadmap: every planned demo kept, no critic asked."""
    import yaml

    from blind_cli.scenario import resolve_scenario

    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data.setdefault("roadmap", {})["vet"] = False
    path = tmp_path_factory.mktemp("scenario") / "fetch_box.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory, paper_scenario_file):
    """One CLI run, 2 demos, one worker: the files and the roadmap it wrote."""
    out = tmp_path_factory.mktemp("roadmap") / "box.roadmap.npz"
    result = CliRunner().invoke(
        app, ["build-roadmap", str(paper_scenario_file), "-o", str(out), "--demos", str(N_DEMOS), "--jobs", "1"]
    )
    assert result.exit_code == 0, result.output + repr(result.exception)
    return out, result.output


def same_roadmap(a: Roadmap, b: Roadmap) -> bool:
    arrays = ("positions", "quaternions", "t", "demo", "index", "configurations", "edges")
    return all(np.array_equal(getattr(a, n), getattr(b, n)) for n in arrays)


def test_cli_writes_roadmap_summary_and_picture(built, scenario):
    out, output = built
    summary_path = out.with_name("box.roadmap.summary.json")
    png = out.with_name("box.roadmap.png")
    assert out.exists() and summary_path.exists() and png.exists()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    summary = json.loads(summary_path.read_text())
    assert SUMMARY_KEYS <= set(summary)
    roadmap = Roadmap.load(out)
    assert summary["n_demos"] == N_DEMOS == roadmap.n_demos
    assert summary["n_vertices"] == roadmap.n_vertices == N_DEMOS * scenario.roadmap.keyposes
    assert summary["n_edges"] == roadmap.n_edges >= N_DEMOS * (scenario.roadmap.keyposes - 1)
    assert len(summary["demos"]) == N_DEMOS and all(d["status"] == "exact" for d in summary["demos"])
    assert 0 < summary["collision_check_share"] <= 1 and summary["median_solve_seconds"] > 0
    # the truth check is bookkeeping written into the roadmap, not a filter
    meta = roadmap.metadata
    assert meta["demos_colliding_with_truth"] == summary["demos_colliding_with_truth"]
    assert meta["demos_colliding_with_truth"] == sum(meta["demo_collides_with_truth"])
    assert len(meta["demo_collides_with_truth"]) == N_DEMOS
    # each demo's sensed footprint (cx, cy, heading), for roadmap.register_demos; the camera saw the front wall
    assert len(meta["demo_frames"]) == N_DEMOS and all(len(f) == 3 for f in meta["demo_frames"])
    assert "vertices" in output and "true scene" in output


def test_same_seed_same_roadmap_and_jobs_do_not_matter(built, scenario):
    from blind_cli.demos import build_roadmap
    from blind_cli.world.problems import load_robot

    robot = load_robot(scenario)
    first = Roadmap.load(built[0])
    parallel, summary = build_roadmap(with_roadmap(scenario, vet=False), robot, N_DEMOS, scenario.seeds.train, jobs=2)
    assert summary["jobs"] == 2
    assert same_roadmap(first, parallel)
    assert [d["seed"] for d in summary["demos"]] == first.metadata["demo_seeds"]


def test_the_same_roadmap_file_at_any_jobs_and_load(built, paper_scenario_file, tmp_path):
    """Demo solves are bounded by validity checks, not seconds: a build with two workers while two
    busy processes hold both cores writes the same bytes as the one-worker build on a quiet machine."""
    import subprocess
    import sys

    hog = "import time\nend = time.time() + 600\nwhile time.time() < end: pass"
    hogs = [subprocess.Popen([sys.executable, "-c", hog]) for _ in range(2)]
    try:
        out = tmp_path / "loaded.roadmap.npz"
        result = CliRunner().invoke(
            app, ["build-roadmap", str(paper_scenario_file), "-o", str(out), "--demos", str(N_DEMOS), "--jobs", "2"]
        )
        assert result.exit_code == 0, result.output + repr(result.exception)
    finally:
        for p in hogs:
            p.kill()
            p.wait()
    assert out.read_bytes() == built[0].read_bytes()


def test_a_threaded_planner_is_never_given_a_python_termination_condition():
    """PRM's roadmap thread calls the checks: a work bound from Python would deadlock it, so it keeps
    OMPL's wall clock (and plans)."""
    from blind_cli.planners.ompl import THREADED_PLANNERS, solve_joint_path, work_bounded

    assert THREADED_PLANNERS == {"PRM", "PRMstar"}
    assert not any(work_bounded(p, 10) for p in THREADED_PLANNERS) and work_bounded("RRTConnect", 10)
    assert not work_bounded("RRTConnect", None)

    plan = solve_joint_path(
        [-1] * 2, [1] * 2, [-0.9, 0], [0.9, 0], lambda q: True, planner="PRM", timeout=0.2, max_checks=5
    )
    assert plan.status == "exact"


def test_another_seed_gives_another_roadmap(built, scenario):
    from blind_cli.demos import build_roadmap
    from blind_cli.world.problems import load_robot

    other, _ = build_roadmap(
        with_roadmap(scenario, vet=False), load_robot(scenario), 1, scenario.seeds.train + 7, jobs=1
    )
    assert not np.allclose(other.configurations, Roadmap.load(built[0]).configurations[: len(other.t)])


def test_failed_demos_are_retried_with_new_problems_and_reported(scenario):
    from blind_cli.demos import run_demo
    from blind_cli.errors import BlindError

    hopeless = scenario.model_copy(update={"roadmap": scenario.roadmap.model_copy(update={"demo_checks": 1})})
    demo = run_demo(hopeless, 0, [scenario.seeds.train, scenario.seeds.train + 1])
    assert demo.path is None
    assert [a.seed for a in demo.attempts] == [scenario.seeds.train, scenario.seeds.train + 1]
    assert all(a.status == "timeout" for a in demo.attempts)
    assert demo.record()["status"] == "timeout"

    from blind_cli.demos import build_roadmap
    from blind_cli.world.problems import load_robot

    # not vetted: with roadmap.vet every one of the vet_slots slots would be tried (800 on fetch_box)
    one_try = hopeless.model_copy(
        update={"roadmap": hopeless.roadmap.model_copy(update={"demo_retries": 0, "vet": False})}
    )
    with pytest.raises(BlindError, match="no demonstration could be planned"):
        build_roadmap(one_try, load_robot(scenario), 1, scenario.seeds.train, jobs=1)


def test_inspect_draws_the_roadmap_and_a_guidance_over_the_problem(built, tmp_path):
    out, _ = built
    result = CliRunner().invoke(app, ["inspect", "fetch_box", "--roadmap", str(out), "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output
    png = tmp_path / "roadmap.png"
    assert png.exists() and png.stat().st_size > 10_000


def test_demos_are_checked_against_every_kind_of_true_obstacle(tmp_path, robot):
    import yaml

    from blind_cli.demos import build_roadmap
    from blind_cli.scenario import load_scenario, resolve_scenario

    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["scene"]["objects"] += [
        {
            "name": "post",
            "type": "cylinder",
            "size": [0.05, 0.6],
            "pose": {"position": [0.6, -0.6, 0.3]},
            "sensed": False,
        },
        {"name": "ball", "type": "sphere", "size": [0.08], "pose": {"position": [0.3, -0.6, 1.5]}, "sensed": False},
    ]
    path = tmp_path / "mixed.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)
    roadmap, summary = build_roadmap(sc, robot, 1, sc.seeds.train, jobs=1)
    assert summary["n_demos"] == 1 and summary["demos_colliding_with_truth"] in (0, 1)


def test_vetted_roadmap_keeps_the_first_demos_the_critic_accepted_whatever_the_jobs(scenario, robot, tmp_path):
    from blind_cli.demos import build_roadmap

    vetted = with_roadmap(scenario, vet=True, vet_slots=60)
    roadmap, summary = build_roadmap(vetted, robot, N_DEMOS, scenario.seeds.train, jobs=2)
    demos = summary["demos"]
    assert [d["index"] for d in demos] == list(range(len(demos)))  # a prefix of the slots, in order
    accepted = [d for d in demos if d["accepted"]]
    assert summary["n_demos"] == roadmap.n_demos == N_DEMOS and len(accepted) >= N_DEMOS
    assert roadmap.metadata["demo_seeds"] == [d["seed"] for d in accepted[:N_DEMOS]]
    assert summary["n_rejected"] == sum(d["accepted"] is False for d in demos) > 0  # most sensed-map demos collide
    # the oracle's verdict and the (finer) truth bookkeeping agree on what was kept
    assert roadmap.metadata["demos_colliding_with_truth"] == 0 and roadmap.metadata["vetted"] is True
    # only the batches it took were planned: no batch after the one that completed the count
    assert len(demos) < 60 and len(demos) % N_DEMOS == 0
    serial, _ = build_roadmap(vetted, robot, N_DEMOS, scenario.seeds.train, jobs=1)
    assert same_roadmap(roadmap, serial)


def test_vetting_that_finds_no_accepted_demo_says_so(scenario, robot):
    from blind_cli.demos import build_roadmap
    from blind_cli.errors import BlindError

    # slot 0's first training scene gives a sensed-map demo that hits the unseen box (see the summary above)
    with pytest.raises(BlindError, match="the critic accepted none of 1 demonstrations"):
        build_roadmap(with_roadmap(scenario, vet=True, vet_slots=1), robot, 1, scenario.seeds.train, jobs=1)
