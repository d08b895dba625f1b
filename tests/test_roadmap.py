"""The task model G: construction, DAG structure, DP, guidance search, features, files, picture."""

from __future__ import annotations

import json
from itertools import product

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from blind_cli.collision import Boxes
from blind_cli.errors import BlindError
from blind_cli.features import FEATURES, get_feature_set, known_fraction
from blind_cli.roadmap import (
    FORMAT,
    Roadmap,
    RoadmapError,
    base_costs,
    connect,
    connect_poses,
    cost_to_go,
    guidance_search,
    guidance_timesteps,
    heights,
    resample_path,
)
from blind_cli.world.sensor import FREE, UNKNOWN, SensedMap


def grid_map(res, lo, hi, unknown_lo=None, unknown_hi=None) -> SensedMap:
    """A SensedMap whose cells in [lo, hi) are observed free, except those centred in [unknown_lo, unknown_hi)."""
    origin = np.floor(np.asarray(lo) / res).astype(np.int64)
    shape = np.ceil(np.asarray(hi) / res).astype(np.int64) - origin
    grid = np.full(tuple(shape), FREE, np.uint8)
    if unknown_lo is not None:
        axes = [(np.arange(n) + o + 0.5) * res for n, o in zip(shape, origin)]
        centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        grid[np.all((centres >= unknown_lo) & (centres < unknown_hi), axis=-1)] = UNKNOWN
    return SensedMap(res, np.zeros((0, 3)), Boxes.empty(), np.eye(4), origin, grid, np.zeros((0, 3)))


def pose(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def random_demos(rng, n_demos, n_keys, d=3, spread=0.2):
    poses, configs = [], []
    for _ in range(n_demos):
        a = np.array([0.0, 0.5, 1.0]) + rng.uniform(-0.1, 0.1, 3)
        b = np.array([0.8, 0.0, 0.7]) + rng.uniform(-0.1, 0.1, 3)
        s = np.linspace(0, 1, n_keys)[:, None]
        p = a + (b - a) * s + rng.normal(0, spread, 3) * np.sin(np.pi * s)
        rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        rot *= np.sign(np.linalg.det(rot))
        P = np.tile(np.eye(4), (n_keys, 1, 1))
        P[:, :3, :3], P[:, :3, 3] = rot, p
        poses.append(P)
        configs.append(rng.normal(size=(n_keys, d)))
    return poses, configs


SENSED = grid_map(0.05, [-1, -1, 0], [2, 2, 2], [0.3, -1, 0], [0.6, 1, 2])


def connected(rm, rng, connect_k=4):
    return connect_poses(
        rm, pose([0, 0.5, 1]), pose([0.8, 0, 0.7]), rng.normal(size=3), rng.normal(size=3), SENSED, connect_k=connect_k
    )


# ------------------------------------------------------------------------- structure


def test_edges_go_forward_in_t_and_form_a_dag():
    rng = np.random.default_rng(1)
    rm = Roadmap.from_poses(*random_demos(rng, 6, 8), k=3, radius=0.3)
    src, dst = rm.edges.T
    assert np.all(rm.t[dst] > rm.t[src])
    heights(rm.n_vertices, rm.edges)  # raises on a cycle
    rank = np.empty(rm.n_vertices, int)
    rank[rm.order] = np.arange(rm.n_vertices)
    assert np.all(rank[src] < rank[dst])
    same = rm.demo[src] == rm.demo[dst]
    assert np.all(rm.index[dst[same]] == rm.index[src[same]] + 1)  # demo edges: consecutive keyposes
    assert same.sum() == 6 * 7


@pytest.mark.parametrize("k,radius", [(1, 0.15), (3, 0.3), (5, 1.0)])
def test_cross_edges_are_the_k_nearest_later_vertices_of_other_demos(k, radius):
    rng = np.random.default_rng(k)
    rm = Roadmap.from_poses(*random_demos(rng, 5, 7), k=k, radius=radius)
    cross = rm.edges[rm.demo[rm.edges[:, 0]] != rm.demo[rm.edges[:, 1]]]
    assert len(cross) > 0
    for v in range(rm.n_vertices):  # brute force over every vertex
        cand = np.flatnonzero((rm.demo != rm.demo[v]) & (rm.t > rm.t[v]))
        d = np.linalg.norm(rm.positions[cand] - rm.positions[v], axis=1)
        cand, d = cand[d <= radius], d[d <= radius]
        expected = set(cand[np.lexsort((cand, d))[:k]])
        assert set(cross[cross[:, 0] == v, 1]) == expected


def test_a_cycle_is_refused():
    with pytest.raises(RoadmapError, match="cycle"):
        heights(3, np.array([[0, 1], [1, 2], [2, 0]]))


def test_resample_path_is_even_in_joint_path_length():
    q = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]])  # length 4
    out = resample_path(q, 5)
    assert np.allclose(out, [[0, 0], [1, 0], [1, 1], [1, 2], [1, 3]])
    assert np.allclose(resample_path(np.zeros((1, 2)), 3), 0.0)


@pytest.fixture(scope="module")
def fetch():
    from blind_cli.robot import load_fetch

    return load_fetch()


def test_from_demos_and_connect_with_the_real_robot(fetch):
    from blind_cli.contracts import PlanningProblem
    from blind_cli.scenario import RoadmapSpec

    rng = np.random.default_rng(0)
    demos = [np.linspace(fetch.random_configuration(rng), fetch.random_configuration(rng), 30) for _ in range(3)]
    # hand-built demos carry no sensed footprints to register (register_demos is the default since the presets)
    spec = RoadmapSpec(keyposes=6, k=2, radius=0.3, connect_k=2, register_demos=False)
    rm = Roadmap.from_demos(demos, fetch, spec, metadata={"note": "test"})
    assert rm.n_vertices == 18 and rm.joint_names == list(fetch.joint_names)
    assert rm.metadata["note"] == "test" and rm.metadata["keyposes"] == 6
    assert np.allclose(rm.poses(), fetch.fk_many(rm.configurations), atol=1e-9)
    assert np.allclose(rm.configurations[::6], [d[0] for d in demos]) and np.allclose(
        rm.configurations[5::6], [d[-1] for d in demos]
    )
    problem = PlanningProblem(fetch, demos[0][0], demos[1][-1], SENSED, waypoints=21, safe_distance=0.02)
    g = connect(rm, problem, spec)
    assert np.allclose(g.poses([g.start, g.goal]), [fetch.fk(demos[0][0]), fetch.fk(demos[1][-1])])
    assert np.array_equal(g.configurations[g.goal], demos[1][-1])
    gd = guidance_search(g, base_costs(g), 21)
    assert gd.vertices[0] == g.start and gd.vertices[-1] == g.goal
    with pytest.raises(RoadmapError, match="joints"):
        connect(
            Roadmap.from_poses([rm.poses()[:6]], [rm.configurations[:6]], joint_names=list("abcdefgh")), problem, spec
        )


# ------------------------------------------------------------------------- connecting, DP, search


def test_connect_adds_start_and_goal_to_early_and_late_vertices():
    rng = np.random.default_rng(2)
    rm = Roadmap.from_poses(*random_demos(rng, 6, 11), k=3, radius=0.3)
    g = connected(rm, rng, connect_k=3)
    assert (g.start, g.goal) == (rm.n_vertices, rm.n_vertices + 1)
    assert np.array_equal(g.edges[: rm.n_edges], rm.edges)
    out_start = g.edges[g.edges[:, 0] == g.start, 1]
    into_goal = g.edges[g.edges[:, 1] == g.goal, 0]
    assert len(out_start) == 3 and len(into_goal) == 3
    assert len(set(rm.demo[out_start])) == 3 and len(set(rm.demo[into_goal])) == 3
    assert np.all(rm.t[out_start] <= 0.3) and np.all(rm.t[into_goal] >= 0.7)
    rank = np.empty(g.n_vertices, int)
    rank[g.order] = np.arange(g.n_vertices)
    assert np.all(rank[g.edges[:, 0]] < rank[g.edges[:, 1]])
    assert g.features.shape == (g.n_edges, 5)
    # alive == the goal is reachable, by an independent reachability sweep
    reach = np.zeros(g.n_vertices, bool)
    reach[g.goal] = True
    for _ in range(g.n_vertices):
        reach[g.edges[reach[g.edges[:, 1]], 0]] = True
    assert np.array_equal(reach, g.alive)
    assert np.all(np.isinf(cost_to_go(g, base_costs(g))[~g.alive]))


def test_switch_cost_is_paid_on_every_edge_between_two_demonstrations_only():
    rng = np.random.default_rng(5)
    rm = Roadmap.from_poses(*random_demos(rng, 6, 11), k=3, radius=0.3)
    free = connected(rm, np.random.default_rng(1))
    keep = connect_poses(
        rm,
        pose([0, 0.5, 1]),
        pose([0.8, 0, 0.7]),
        free.configurations[free.start],
        free.configurations[free.goal],
        SENSED,
        switch_cost=10.0,
    )
    a, b = keep.demo[keep.edges[:, 0]], keep.demo[keep.edges[:, 1]]
    switch = (a != b) & (a >= 0) & (b >= 0)
    assert switch.any() and (~switch).any()
    assert np.allclose(base_costs(keep) - base_costs(free), 10.0 * switch)
    # with switching that dear the first guidance follows one demonstration from start to goal
    inner = guidance_search(keep, base_costs(keep), 21).vertices[1:-1]
    assert len(set(keep.demo[inner])) == 1
    assert len(set(free.demo[guidance_search(free, base_costs(free), 21).vertices[1:-1]])) > 1


def _all_paths(g):
    paths, stack = [], [(g.start, [])]
    while stack:
        v, edges = stack.pop()
        if v == g.goal:
            paths.append(edges)
            continue
        for e in g.out_of(v):
            stack.append((int(g.edges[e, 1]), edges + [int(e)]))
    return paths


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    n_demos=st.integers(1, 4),
    n_keys=st.integers(2, 5),
    k=st.integers(0, 3),
    shift=st.floats(-1.5, 0.5),
)
def test_guidance_is_the_true_optimum_also_with_negative_costs(seed, n_demos, n_keys, k, shift):
    rng = np.random.default_rng(seed)
    rm = Roadmap.from_poses(*random_demos(rng, n_demos, n_keys, spread=0.3), k=k, radius=0.5)
    try:
        g = connect_poses(
            rm, pose([0, 0.5, 1]), pose([0.8, 0, 0.7]), np.zeros(3), np.zeros(3), SENSED, connect_k=2, window=0.5
        )
    except RoadmapError:
        return  # start and goal not joined by this random roadmap
    costs = rng.normal(size=g.n_edges) + shift  # many negative
    paths = _all_paths(g)
    totals = np.array([costs[p].sum() for p in paths])
    best = totals.min()
    ctg = cost_to_go(g, costs)
    assert np.isclose(ctg[g.start], best)
    gd = guidance_search(g, costs, n_waypoints=max(len(p) for p in paths) + 1)
    assert np.isclose(costs[gd.edges].sum(), best)
    assert gd.vertices[0] == g.start and gd.vertices[-1] == g.goal
    assert np.array_equal(g.edges[gd.edges, 0], gd.vertices[:-1])
    assert np.array_equal(g.edges[gd.edges, 1], gd.vertices[1:])
    # a column-stacked cost matrix gives the same as the columns one by one
    many = np.column_stack([costs, costs[::-1].copy(), np.abs(costs)])
    assert np.allclose(cost_to_go(g, many)[:, 1], cost_to_go(g, many[:, 1]), equal_nan=True)
    # hop-limited search: the best path with at most h edges
    for h in range(min(map(len, paths)), max(map(len, paths)) + 1):
        fits = [total for total, p in zip(totals, paths) if len(p) <= h]
        limited = guidance_search(g, costs, n_waypoints=h + 1)
        assert len(limited.edges) <= h and np.isclose(costs[limited.edges].sum(), min(fits))
        assert np.all(np.diff(limited.timesteps) > 0) and limited.timesteps[-1] == h


@given(t=st.lists(st.floats(0, 1), min_size=0, max_size=25), T=st.integers(2, 40))
def test_timesteps_strictly_increasing_from_0_to_T(t, T):
    t = np.concatenate([[0.0], np.sort(t), [1.0]])
    if len(t) > T + 1:
        with pytest.raises(ValueError):
            guidance_timesteps(t, T)
        return
    tau = guidance_timesteps(t, T)
    assert tau[0] == 0 and tau[-1] == T and np.all(np.diff(tau) > 0)
    if len(t) <= 3 and T >= 10:  # room to spare: interior keeps its rounded t
        assert np.all(np.abs(tau[1:-1] - t[1:-1] * T) <= 1)


def test_guidance_carries_poses_configurations_and_timesteps():
    rng = np.random.default_rng(3)
    rm = Roadmap.from_poses(*random_demos(rng, 4, 6), k=2, radius=0.3)
    g = connected(rm, rng)
    gd = guidance_search(g, base_costs(g), 21)
    assert gd.poses.shape == (len(gd), 4, 4)
    assert np.allclose(gd.poses, g.poses(gd.vertices))
    inner = gd.vertices[1:-1]
    assert np.allclose(gd.poses[1:-1], rm.poses(inner), atol=1e-12)
    assert np.array_equal(gd.configurations[1:-1], rm.configurations[inner])
    assert np.array_equal(gd.configurations[0], g.configurations[g.start])
    assert gd.timesteps[0] == 0 and gd.timesteps[-1] == 20 and np.all(np.diff(gd.timesteps) > 0)
    with pytest.raises(BlindError, match="more than 3 edges"):
        guidance_search(g, base_costs(g), 4)


# ------------------------------------------------------------------------- features


def test_paper_features_and_known_region():
    a = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.7, 0.1, 1.0]])
    b = np.array([[0.2, 0.1, 1.0], [0.5, 0.0, 1.0], [0.9, -0.3, 1.2]])
    phi = FEATURES["paper"](a, b, SENSED)  # unknown slab 0.3 <= x < 0.6
    assert np.allclose(phi[:, :3], np.abs(a + b))
    assert np.array_equal(phi[:, 3], [1, 0, 1]) and np.array_equal(phi[:, 4], [0, 1, 0])
    assert np.allclose(known_fraction(a, b, SENSED), [1, 0.6, 1])  # samples at x = 0, .125, .25, .375, .5
    plus = FEATURES["paper+"](a, b, SENSED)
    assert plus.shape == (3, 8) and np.allclose(plus[:, :5], phi)
    assert np.allclose(plus[:, 5], np.linalg.norm(b - a, axis=1))
    assert np.allclose(plus[:, 6], [1, 1, 1]) and np.allclose(plus[:, 7], [0, 0.4, 0])
    assert len(FEATURES["paper+"].names) == 8


def test_unknown_feature_set_lists_the_available_ones():
    with pytest.raises(BlindError, match="available: paper, paper\\+"):
        get_feature_set("fancy")


# ------------------------------------------------------------------------- files


def _roadmap(seed=4):
    rng = np.random.default_rng(seed)
    return Roadmap.from_poses(
        *random_demos(rng, 3, 5),
        k=2,
        radius=0.3,
        joint_names=["j1", "j2", "j3"],
        metadata={"robot": "test", "seed": seed, "nested": {"x": [1.5, 2]}},
    )


def test_save_load_round_trip_is_exact(tmp_path):
    rm = _roadmap()
    path = rm.save(tmp_path / "g.npz")
    back = Roadmap.load(path)
    for name in ("positions", "quaternions", "t", "demo", "index", "configurations", "edges", "order"):
        a, b = getattr(rm, name), getattr(back, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert back.joint_names == rm.joint_names and back.metadata == rm.metadata
    assert not (tmp_path / "g.npz.part").exists()


def _rewrite(path, header_change=None, drop=None, replace=None):
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    header = json.loads(data["header"].tobytes())
    if header_change:
        header.update(header_change)
    data["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    for k in drop or ():
        del data[k]
    data.update(replace or {})
    with open(path, "wb") as f:
        np.savez(f, **data)


@pytest.mark.parametrize(
    "damage,message",
    [
        ("truncate", "corrupt or truncated"),
        ("garbage", "corrupt or truncated"),
        ("flip", "corrupt or truncated|array"),
        ("version", "version 99"),
        ("format", "not a roadmap"),
        ("other_npz", "no 'header'"),
        ("npy", "single .npy"),
        ("missing_array", "missing the 'edges'"),
        ("shape", "array 't'"),
        ("backward_edge", "forward in t"),
        ("absent", "file not found"),
    ],
)
def test_bad_files_raise_one_line_roadmap_errors(tmp_path, damage, message):
    path = _roadmap().save(tmp_path / "g.npz")
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        path.write_bytes(b"this is not a roadmap\n" * 20)
    elif damage == "flip":
        path.write_bytes(raw[:200] + bytes(b ^ 0xFF for b in raw[200:600]) + raw[600:])
    elif damage == "version":
        _rewrite(path, {"version": 99})
    elif damage == "format":
        _rewrite(path, {"format": "something-else"})
    elif damage == "other_npz":
        with open(path, "wb") as f:
            np.savez(f, a=np.zeros(3))
    elif damage == "npy":
        with open(path, "wb") as f:
            np.save(f, np.zeros(3))
    elif damage == "missing_array":
        _rewrite(path, drop=["edges"])
    elif damage == "shape":
        _rewrite(path, replace={"t": np.zeros(4)})
    elif damage == "backward_edge":
        rm = _roadmap()
        _rewrite(path, replace={"edges": rm.edges[:, ::-1].copy()})
    elif damage == "absent":
        path.unlink()
    with pytest.raises(RoadmapError, match=message) as info:
        Roadmap.load(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path))


def test_save_refuses_non_json_metadata(tmp_path):
    rm = _roadmap()
    rm.metadata["bad"] = object()
    with pytest.raises(RoadmapError, match="not JSON"):
        rm.save(tmp_path / "g.npz")
    assert FORMAT == "blind-roadmap"


# ------------------------------------------------------------------------- picture


def test_plot_roadmap_writes_png(tmp_path):
    from blind_cli.contracts import Critique, edge_labels
    from blind_cli.viz.roadmap import plot_roadmap
    from blind_cli.world.scene import Obstacle

    rng = np.random.default_rng(5)
    rm = Roadmap.from_poses(*random_demos(rng, 4, 6), k=2, radius=0.3)
    g = connected(rm, rng)
    gd = guidance_search(g, base_costs(g), 21)
    labels = edge_labels(gd, Critique(False, np.arange(20) % 3 > 0))
    wall = Obstacle("wall", "box", (0.04, 0.7, 0.6), pose([0.45, 0, 0.7]), sensed=True)
    for name, kwargs in (("plain", {}), ("full", {"guidance": gd, "edge_labels": labels, "obstacles": [wall]})):
        out = plot_roadmap(tmp_path / f"{name}.png", g if kwargs else rm, **kwargs)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    with pytest.raises(ValueError, match="edge_labels"):
        plot_roadmap(tmp_path / "x.png", g, guidance=gd, edge_labels=labels[:-1])


def test_grid_helper_is_consistent():
    # the test map itself: unknown exactly in its slab, known elsewhere inside, unknown outside
    pts = np.array(list(product([0.1, 0.45, 0.9], [0.0], [1.0])) + [[5.0, 5.0, 5.0]])
    assert np.array_equal(SENSED.is_known(pts), [True, False, True, False])
