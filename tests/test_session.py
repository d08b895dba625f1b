"""Lifelong sessions (``blind benchmark --session``, :mod:`blind_cli.session`): evidence carries
from one problem to the next in the predicted way, resuming equals running on, and the report
holds the learning curve. Real roadmap, planner, oracle and learners (a small scenario)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from blind_cli.app import app
from blind_cli.contracts import edge_labels
from blind_cli.loop import EpisodeStreams, solve
from blind_cli.methods import build_critic, build_method
from blind_cli.roadmap import base_costs, connect, guidance_search
from blind_cli.scenario import load_scenario
from blind_cli.session import Carried, Memory
from test_benchmark import _invoke, _tiny, runner

METHODS = "p-blind,blind"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    data = _tiny()
    data["benchmark"] = {**data["benchmark"], "max_queries": 3}
    path = tmp_path_factory.mktemp("scenario") / "tiny_box.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def problem_with_rejection(tiny):
    """A test problem of the small scenario, its roadmap, and P-BLIND's episode on it in which the
    first query was rejected (the first such among the first test seeds)."""
    from blind_cli.roadmap_cache import cached_roadmap
    from blind_cli.world.problems import load_robot, sample_problem, test_seeds

    sc = load_scenario(tiny)
    robot = load_robot(sc)
    roadmap = cached_roadmap(sc, robot)
    for seed in test_seeds(sc, 8):
        problem = sample_problem(sc, robot, int(seed))
        m = build_method(sc, "p-blind")
        episode = solve(
            problem,
            m.planner,
            build_critic(sc),
            3,
            EpisodeStreams.of(seed, "p-blind"),
            roadmap=roadmap,
            learner=m.learner,
            roadmap_spec=sc.roadmap,
            method="p-blind",
        )
        if len(episode.queries) >= 2:
            return sc, roadmap, problem, episode
    pytest.skip("no test problem among the first 8 rejected its first query")


def _memory(queries) -> Memory:
    memory = Memory()
    for q in queries:
        memory.add(q.guidance, q.critique.labels(), edge_labels(q.guidance, q.critique.labels()))
    return memory


def test_penalties_carry_to_the_next_problem(problem_with_rejection):
    """The same problem met again in a session, after its first critique: P-BLIND's first
    guidance is the one its second query had (the penalty kept), not the fresh start's, and its
    costs are the base plus the penalty on exactly the edges labelled bad."""
    sc, roadmap, problem, episode = problem_with_rejection
    g = connect(roadmap, problem.planning, sc.roadmap)
    rejected = episode.queries[0]
    learner = Carried(build_method(sc, "p-blind").learner, _memory([rejected]))
    costs = learner.reset(g, np.random.default_rng(0))
    bad = np.zeros(g.n_edges, dtype=bool)
    bad[rejected.guidance.edges[~edge_labels(rejected.guidance, rejected.critique.labels())]] = True
    assert bad.any() and learner.recalled == 1
    np.testing.assert_allclose(costs, base_costs(g) + learner.options.penalty * bad)
    fresh = guidance_search(g, base_costs(g), problem.planning.waypoints)
    carried = guidance_search(g, costs, problem.planning.waypoints)
    assert list(fresh.vertices) == list(rejected.guidance.vertices)
    assert list(carried.vertices) == list(episode.queries[1].guidance.vertices) != list(fresh.vertices)


def test_birl_recalls_the_evidence(problem_with_rejection):
    """BLIND's learner started from the session's memory: every carried label is evidence, no edge
    labelled bad is still the best action at its state (``contradicted_cost`` raises what the
    reward cannot), so the first guidance leaves the rejected first route."""
    from blind_cli.learners.birl import Evidence, optimal_bad_actions, upstream_blame

    sc, roadmap, problem, episode = problem_with_rejection
    g = connect(roadmap, problem.planning, sc.roadmap)
    memory = _memory(episode.queries)
    inner = build_method(sc, "blind").learner
    learner = Carried(inner, memory)
    costs = learner.reset(g, np.random.default_rng(0))
    assert learner.recalled == len(episode.queries)
    edges = np.concatenate([q.guidance.edges for q in episode.queries])
    good = np.concatenate(
        [upstream_blame(g, q.guidance.edges, edge_labels(q.guidance, q.critique.labels())) for q in episode.queries]
    )
    evidence = Evidence.build(g, edges, good)
    assert inner.stats["labels"] == int(evidence.counts.sum()) > 0
    assert not optimal_bad_actions(g, costs[g.dp.perm][:, None], evidence).any()
    first = guidance_search(g, costs, problem.planning.waypoints)
    assert list(first.vertices) != list(episode.queries[0].guidance.vertices)
    fresh = Carried(build_method(sc, "blind").learner, Memory()).reset(g, np.random.default_rng(0))
    np.testing.assert_allclose(fresh, base_costs(g))


def test_memory_maps_routes_by_vertex(problem_with_rejection):
    """A route is laid onto another problem's G' by vertex ids: roadmap edges keep their ids, an
    edge from the start is kept only when the new start connects to the same vertex."""
    sc, roadmap, problem, episode = problem_with_rejection
    from blind_cli.world.problems import sample_problem

    g1 = connect(roadmap, problem.planning, sc.roadmap)
    other = sample_problem(sc, problem.planning.robot, problem.planning.seed + 1)
    g2 = connect(roadmap, other.planning, sc.roadmap)
    memory = _memory(episode.queries)
    for (edges, _, _), q in zip(memory.on(g1), episode.queries):
        np.testing.assert_array_equal(edges, q.guidance.edges)
    index = {tuple(e): i for i, e in enumerate(g2.edges.tolist())}
    for (edges, _, _), r in zip(memory.on(g2), memory.routes):
        pairs = [tuple(p) for p in np.column_stack([r.vertices[:-1], r.vertices[1:]]).tolist()]
        assert [int(e) for e in edges] == [index[p] for p in pairs if p in index]
        inner = [e for e in edges if e < roadmap.n_edges]
        assert all(tuple(g2.edges[e]) == tuple(g1.edges[e]) for e in inner)


def _journal(directory: Path, method: str) -> list[dict]:
    """The journal's rows, a line cut short left out (as the session runner does)."""
    rows = []
    for line in (directory / "session" / f"{method}.jsonl").read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except ValueError:
            continue
    return rows


def _outcomes(directory: Path, methods: str = METHODS) -> dict:
    out = {}
    for m in methods.split(","):
        for row in _journal(directory, m):
            out[(m, row["seed"])] = (
                row["success"],
                row["queries"],
                row["error"],
                [(q["accepted"], q["labels"], q["critique"]["roadmap_vertices"]) for q in row["query_rows"]],
            )
    return out


@pytest.fixture(scope="module")
def uninterrupted(tiny, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("session")
    result = _invoke(str(tiny), "--session", "--methods", METHODS, "--jobs", "2", "-o", str(out))
    assert result.exit_code == 0, result.output
    return out


def test_session_report_has_the_learning_curve(uninterrupted):
    summary = json.loads((uninterrupted / "summary.json").read_text())
    curve = summary["session"]
    assert curve["problems"] == 3 and curve["block"] == 10
    for m in METHODS.split(","):
        rows = _journal(uninterrupted, m)
        assert [r["session_index"] for r in rows] == [0, 1, 2]
        v = curve["methods"][m]
        assert v["overall"]["n"] == 3 and len(v["blocks"]) == 1
        assert v["overall"]["success_rate"] == summary["methods"][m]["success_rate"]
        first = np.mean([r["success"] and r["queries"] == 1 for r in rows])
        assert v["overall"]["first_query_acceptance"] == pytest.approx(first)
    assert (uninterrupted / "learning_curve.png").stat().st_size > 0
    (uninterrupted / "learning_curve.png").unlink()
    report = runner.invoke(app, ["report", str(uninterrupted)], terminal_width=200)
    assert report.exit_code == 0, report.output
    assert "learning curve" in report.output and (uninterrupted / "learning_curve.png").exists()
    assert json.loads((uninterrupted / "summary.json").read_text())["session"] == curve


def test_resumed_session_equals_uninterrupted(tiny, uninterrupted, tmp_path):
    """Two problems, then the command for three (the memory rebuilt from the journal); and a
    journal cut mid-line by a killed worker: both give the uninterrupted episodes."""
    first = _invoke(str(tiny), "--session", "--methods", METHODS, "--jobs", "2", "-o", str(tmp_path), "-n", "2")
    assert first.exit_code == 0, first.output
    journal = tmp_path / "session" / "blind.jsonl"
    lines = journal.read_text().splitlines()
    assert len(lines) == 2
    journal.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed while writing problem 2
    again = _invoke(str(tiny), "--session", "--methods", METHODS, "--jobs", "2", "-o", str(tmp_path), "-n", "3")
    assert again.exit_code == 0, again.output
    said = " ".join(again.output.split())  # the console wraps long lines
    assert "blind from problem 2" in said and "p-blind from problem 3" in said
    assert _outcomes(tmp_path) == _outcomes(uninterrupted)
    done = _invoke(str(tiny), "--session", "--methods", METHODS, "-o", str(tmp_path), "-n", "3")
    assert "to run: none" in " ".join(done.output.split())


def test_a_resumed_phantom_session_equals_an_uninterrupted_one(tiny, tmp_path):
    """--carry phantom: the learned cells rebuilt from the journal (and each finished problem's
    box frame from its sensed map again) give the episodes of an uninterrupted session."""
    carry = ["--carry", "prior=0.5,phantom=0.1", "--methods", "blind"]
    whole = _invoke(str(tiny), "--session", *carry, "-o", str(tmp_path / "whole"), "-n", "3")
    assert whole.exit_code == 0, whole.output
    part = _invoke(str(tiny), "--session", *carry, "-o", str(tmp_path / "part"), "-n", "2")
    assert part.exit_code == 0, part.output
    rest = _invoke(str(tiny), "--session", *carry, "-o", str(tmp_path / "part"), "-n", "3")
    assert rest.exit_code == 0, rest.output
    assert "blind from problem 3" in " ".join(rest.output.split())
    assert _outcomes(tmp_path / "part", "blind") == _outcomes(tmp_path / "whole", "blind")


def test_edge_prior_prefers_edges_labelled_good(problem_with_rejection):
    """The session's edge prior: an edge never labelled costs weight · log 2, one labelled good
    less, one labelled bad more; every learner's base cost carries it."""
    from blind_cli.session import Carry, edge_prior

    sc, roadmap, problem, episode = problem_with_rejection
    g = connect(roadmap, problem.planning, sc.roadmap)
    memory = _memory(episode.queries[:1])
    ((edges, good, _),) = memory.on(g)
    prior = edge_prior(g, memory.on(g), 0.5)
    assert np.allclose(np.delete(prior, edges), 0.5 * np.log(2.0))
    np.testing.assert_allclose(prior[edges], np.where(good, -0.5 * np.log(2 / 3), -0.5 * np.log(1 / 3)))
    learner = Carried(build_method(sc, "r-blind").learner, memory, Carry.parse("prior=0.5"))
    learner.reset(g, np.random.default_rng(0))
    np.testing.assert_allclose(base_costs(g), g.edge_lengths + prior)


def test_edge_risk_is_learned_per_kind_of_edge_and_moved_by_an_edges_own_labels(problem_with_rejection):
    """risk=W: each kind of edge has a hazard per metre from every label of its kind, so an edge
    never labelled costs W·λℓ; an edge's own labels move it from there (bad: more)."""
    from blind_cli.session import RISK_STRENGTH, Carry, edge_class, edge_risk

    sc, roadmap, problem, episode = problem_with_rejection
    g = connect(roadmap, problem.planning, sc.roadmap)
    memory = _memory(episode.queries[:1])
    ((edges, good, _),) = memory.on(g)
    assert not good.all()  # the fixture's first query was rejected
    risk, hazard = edge_risk(g, memory.on(g), 1.0)
    cls, length = edge_class(g), g.edge_lengths
    for c in range(3):
        mine = cls[edges] == c
        bad, metres = (~good[mine]).sum(), length[edges][mine].sum()
        assert np.isclose(hazard[c], bad / (1.0 + metres))
    never = np.setdiff1d(np.arange(g.n_edges), edges)
    np.testing.assert_allclose(risk[never], hazard[cls[never]] * length[never])
    p0 = np.exp(-hazard[cls[edges]] * length[edges])
    np.testing.assert_allclose(risk[edges], -np.log((RISK_STRENGTH * p0 + good) / (RISK_STRENGTH + 1.0)))
    unlabelled = hazard[cls[edges]] * length[edges]  # what the edge would cost without its own labels
    assert np.all(risk[edges][~good] > unlabelled[~good]) and np.all(risk[edges][good] < unlabelled[good] + 1e-12)
    learner = Carried(build_method(sc, "r-blind").learner, memory, Carry.parse("risk=1"))
    learner.reset(g, np.random.default_rng(0))
    np.testing.assert_allclose(base_costs(g), g.edge_lengths + risk)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("evidence", "evidence"),
        ("prior=0.5", "prior=0.5"),
        ("none", "none"),
        ("evidence, prior=1", "evidence,prior=1"),
        ("risk=1,prior=0.5", "prior=0.5,risk=1"),
        ("phantom=0.1, prior=0.5", "prior=0.5,phantom=0.1"),
    ],
)
def test_carry_options(text, expected):
    from blind_cli.session import Carry

    assert Carry.parse(text).text() == expected


@pytest.mark.parametrize("text", ["prior", "prior=-1", "prior=x", "penalties", "risk=0", "phantom=0"])
def test_a_bad_carry_is_one_line(text):
    from blind_cli.errors import BlindError
    from blind_cli.session import Carry

    with pytest.raises(BlindError, match="--carry"):
        Carry.parse(text)
