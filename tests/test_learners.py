"""The learners: BIRL (BLIND), penalty (P-BLIND), random (R-BLIND) on small real roadmaps."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from blind_cli import registry
from blind_cli.contracts import Critique, Guidance, edge_labelled, edge_labels
from blind_cli.learners.birl import (
    BIRL,
    Evidence,
    contradicted_labels,
    edge_costs,
    log_likelihood,
    outvoted,
    policy_walk,
    raise_contradicted,
)
from blind_cli.learners.penalty import Penalty
from blind_cli.learners.random import RandomCosts
from blind_cli.roadmap import Roadmap, base_costs, connect_poses, cost_to_go, guidance_search
from test_roadmap import grid_map, pose

T = 20  # trajectory segments (21 waypoints)


@pytest.fixture(scope="module")
def routes():
    """Two demos from x=0 to x=1: A straight along y=0 through an UNSEEN slab (0.3 <= x < 0.7,
    |y| < 0.05), B bowing out to y=0.2 through observed space; cross edges join them."""
    x = np.linspace(0, 1, 11)
    A = np.stack([x, np.zeros(11), np.ones(11)], 1)
    B = np.stack([x, 0.2 * np.sin(np.pi * x), np.ones(11)], 1)
    rm = Roadmap.from_poses(
        [np.array([pose(p) for p in A]), np.array([pose(p) for p in B])],
        [np.zeros((11, 2)), np.ones((11, 2))],
        k=3,
        radius=0.3,
    )
    sensed = grid_map(0.02, [-0.5, -0.5, 0.5], [1.5, 0.5, 1.5], [0.3, -0.05, 0.9], [0.7, 0.05, 1.1])
    return connect_poses(rm, pose([-0.05, 0, 1]), pose([1.05, 0, 1]), np.zeros(2), np.ones(2), sensed, connect_k=2)


def truthful_critique(g, guidance):
    """What an oracle would say if the unseen slab were an obstacle: segments of unknown edges are bad."""
    bad_edge = g.features[guidance.edges, 4] > 0
    return Critique(False, ~bad_edge[guidance.edge_of_segment(T)])


def route_b_guidance(g):
    demo_b = np.flatnonzero(g.demo == 1)
    vertices = np.concatenate([[g.start], demo_b, [g.goal]])
    edges = np.array(
        [np.flatnonzero((g.edges[:, 0] == a) & (g.edges[:, 1] == b))[0] for a, b in zip(vertices[:-1], vertices[1:])]
    )
    return Guidance(
        vertices,
        edges,
        np.round(np.linspace(0, T, len(vertices))).astype(int),
        g.poses(vertices),
        g.configurations[vertices],
    )


# ------------------------------------------------------------------------- BIRL

# the toy roadmap's features are O(1) against O(1) edge costs: the paper's grid fits it (the defaults'
# bound of 0.1 is for fetch_box's metres of |x_a + x_b| against 0.1 m edges), and nothing raised, so
# what is tested is the posterior alone
PAPER = {"bound": 1.0, "step": 0.2, "contradicted_cost": 0.0}


def test_first_guidance_takes_route_a_the_short_one(routes):
    g = routes
    costs = BIRL(BIRL.Options(seed=0)).reset(g, np.random.default_rng(0))
    assert np.array_equal(costs, base_costs(g))
    gd = guidance_search(g, costs, T + 1)
    assert set(g.demo[gd.vertices[1:-1]]) == {0}
    assert (g.features[gd.edges, 4] > 0).any()  # it runs through the unseen slab


@pytest.mark.parametrize("estimate", ["mean", "sample", "map", "consistent", "least-change"])
def test_birl_learns_to_avoid_the_unseen_route(routes, estimate):
    g = routes
    learner = BIRL(BIRL.Options(seed=1, estimate=estimate, **PAPER))
    costs = learner.reset(g, np.random.default_rng(0))
    gd_a = guidance_search(g, costs, T + 1)
    critique = truthful_critique(g, gd_a)
    costs = learner.update(g, gd_a, critique)
    w = learner.samples.mean(axis=0)
    assert w[3] - w[4] > 0.2  # posterior mean rewards "in M" over "not in M"
    gd = guidance_search(g, costs, T + 1)
    bad = gd_a.edges[~edge_labels(gd_a, critique)]
    assert not set(gd.edges) & set(bad)
    if estimate in ("consistent", "least-change"):
        assert learner.stats["contradiction"] == 0 and learner.stats["consistent_tried"] >= 1
    assert np.all(g.features[gd.edges, 4] == 0)  # the next guidance stays in the observed region
    # a good label on route B after a bad one on route A: still route B, more confidently
    gd_b = route_b_guidance(g)
    costs = learner.update(g, gd_b, Critique(True, np.ones(T, bool)))
    w2 = learner.samples.mean(axis=0)
    assert w2[3] - w2[4] > 0.2
    assert np.all(g.features[guidance_search(g, costs, T + 1).edges, 4] == 0)
    assert learner.stats["labels"] > 0 and 0 < learner.stats["acceptance"] < 1


def test_least_change_is_the_honouring_sample_that_moves_the_costs_least(routes):
    g = routes
    learner = BIRL(BIRL.Options(seed=2, estimate="least-change", **PAPER))
    gd_a = guidance_search(g, learner.reset(g, np.random.default_rng(0)), T + 1)
    learner.update(g, gd_a, truthful_critique(g, gd_a))
    evidence = Evidence.build(g, np.concatenate(learner._edges), np.concatenate(learner._good))
    base_s, phi_s = base_costs(g)[g.dp.perm], g.features[g.dp.perm]
    unique = np.unique(learner.samples, axis=0)
    honouring = unique[contradicted_labels(g, edge_costs(base_s, phi_s, unique.T), evidence, learner._edges) == 0]
    change = np.abs(phi_s @ honouring.T).mean(axis=0)
    assert len(honouring) > 1 and change.max() > change.min()  # a real choice was made
    assert np.abs(phi_s @ learner.weights).mean() == pytest.approx(change.min())


def test_raise_contradicted_lifts_only_the_bad_edges_the_costs_still_choose(routes):
    g = routes
    gd_a = guidance_search(g, base_costs(g), T + 1)
    good = edge_labels(gd_a, truthful_critique(g, gd_a))
    evidence = Evidence.build(g, gd_a.edges, good)
    # the base costs choose route A again: its bad edges are raised, and only edges labelled bad
    raised_costs, raised = raise_contradicted(g, base_costs(g), evidence, 100.0)
    lifted = np.flatnonzero(raised_costs != base_costs(g))
    assert raised == len(lifted) >= 1 and set(lifted) <= set(gd_a.edges[~good])
    assert not set(guidance_search(g, raised_costs, T + 1).edges) & set(lifted)
    # costs under which no bad edge is the best action any more are left as they are
    again, none = raise_contradicted(g, raised_costs, evidence, 100.0)
    assert none == 0 and np.array_equal(again, raised_costs)


def test_contradicted_labels_scores_what_a_reward_denies_of_the_critique(routes):
    g = routes
    gd_a = guidance_search(g, base_costs(g), T + 1)
    good = edge_labels(gd_a, truthful_critique(g, gd_a))
    evidence = Evidence.build(g, gd_a.edges, good)
    counted_bad = int((evidence.counts & ~evidence.good).sum())
    assert counted_bad >= 1
    base_s, phi_s = base_costs(g)[g.dp.perm], g.features[g.dp.perm]
    # w = 0: route A is the shortest: the rejected guidance is the least-cost route again and every
    # bad label's action is optimal; rewarding "in M" over "not in M" moves the route off it
    w = np.zeros((g.features.shape[1], 2))
    w[3, 1], w[4, 1] = 1.0, -1.0
    score = contradicted_labels(g, edge_costs(base_s, phi_s, w), evidence, [gd_a.edges])
    assert score[0] == (len(evidence.chosen) + 1) + counted_bad
    assert score[1] < counted_bad  # not the rejected route, fewer labels denied
    gd = guidance_search(g, edge_costs(base_costs(g), g.features, w[:, 1]), T + 1)
    assert not set(gd.edges) & set(gd_a.edges[~good])


def test_birl_is_seeded_and_reset_forgets(routes):
    g = routes
    gd = guidance_search(g, base_costs(g), T + 1)
    critique = truthful_critique(g, gd)
    runs = []
    for _ in range(2):
        learner = BIRL(BIRL.Options(chains=8, samples=10, burn_in=5))
        learner.reset(g, np.random.default_rng(7))
        runs.append(learner.update(g, gd, critique))
    assert np.array_equal(runs[0], runs[1])
    other = BIRL(BIRL.Options(chains=8, samples=10, burn_in=5))
    other.reset(g, np.random.default_rng(8))
    assert not np.array_equal(other.update(g, gd, critique), runs[0])
    assert np.array_equal(learner.reset(g, np.random.default_rng(7)), base_costs(g))
    assert learner._edges == []


def test_log_likelihood_matches_the_formula_term_by_term(routes):
    """The vectorised likelihood against a plain loop over labels and actions (paper Sec. III-B)."""
    g = routes
    rng = np.random.default_rng(3)
    gd = guidance_search(g, base_costs(g), T + 1)
    good = edge_labels(gd, truthful_critique(g, gd))
    evidence = Evidence.build(g, gd.edges, good)
    alpha = 2.5
    W = rng.normal(size=(g.features.shape[1], 4))
    costs = base_costs(g)[:, None] - g.features @ W  # (E,4)
    got = log_likelihood(g, costs[g.dp.perm], evidence, alpha)
    for c in range(4):
        ctg = cost_to_go(g, costs[:, c])
        total = 0.0
        for e, ok in zip(gd.edges, good):
            s = g.edges[e, 0]
            actions = [b for b in g.out_of(s) if np.isfinite(ctg[g.edges[b, 1]])]
            q = {b: -(costs[b, c] + ctg[g.edges[b, 1]]) for b in actions}
            p = np.exp(alpha * q[e]) / sum(np.exp(alpha * q[b]) for b in actions)
            if ok:
                total += np.log(p)
            elif len(actions) > 1:
                total += np.log(1 - p)
        assert np.isclose(got[c], total, rtol=1e-9, atol=1e-9)


def test_label_noise_likelihood_is_the_flip_model(routes):
    """ε = 0 is the paper's likelihood; each label's term is log(ε + (1 − 2ε) Pr(label | R)) (a
    flipped label costs at most log ε); ε → ½ says nothing about the reward."""
    g = routes
    rng = np.random.default_rng(5)
    gd = guidance_search(g, base_costs(g), T + 1)
    good = edge_labels(gd, truthful_critique(g, gd))
    W = rng.normal(scale=3.0, size=(g.features.shape[1], 6))
    costs = (base_costs(g)[:, None] - g.features @ W)[g.dp.perm]
    alpha = 4.0
    paper = log_likelihood(g, costs, Evidence.build(g, gd.edges, good), alpha)
    assert np.array_equal(log_likelihood(g, costs, Evidence.build(g, gd.edges, good), alpha, 0.0), paper)
    for eps in (0.05, 0.2):
        # term by term: one label at a time, the paper's probability mixed with its flip
        expected = np.zeros(W.shape[1])
        for e, ok in zip(gd.edges, good):
            one = Evidence.build(g, np.array([e]), np.array([ok]))
            if one.counts[0]:
                p_label = np.exp(log_likelihood(g, costs, one, alpha))
                expected += np.log(eps + (1 - 2 * eps) * p_label)
        noisy = log_likelihood(g, costs, Evidence.build(g, gd.edges, good), alpha, eps)
        assert np.allclose(noisy, expected, rtol=1e-10, atol=1e-12)
    # a flipped label: every edge called the opposite of the truth
    flipped = Evidence.build(g, gd.edges, ~good)
    n = int(flipped.counts.sum())
    wrong_paper = log_likelihood(g, costs, flipped, alpha)
    wrong_noisy = log_likelihood(g, costs, flipped, alpha, 0.1)
    assert np.all(wrong_noisy >= n * np.log(0.1) - 1e-12)  # each wrong label costs at most log ε
    worst = int(np.argmin(wrong_paper))
    assert wrong_noisy[worst] > wrong_paper[worst] + 1.0  # and far less than the paper's makes it cost
    flat = log_likelihood(g, costs, flipped, alpha, 0.5 - 1e-9)
    assert np.allclose(flat, n * np.log(0.5), atol=1e-6)  # ε → ½: every reward equally likely
    with pytest.raises(ValidationError):
        BIRL.Options(label_noise=0.5)


def test_outvoted_doubts_a_bad_label_the_person_has_called_good_as_often():
    edges = np.array([4, 4, 7, 7, 7, 9, 4])
    good = np.array([True, False, False, False, True, False, True])
    # edge 4: good twice, bad once (doubted); edge 7: bad twice, good once (believed); edge 9: bad once
    assert outvoted(edges, good).tolist() == [False, True, False, False, False, False, False]
    assert outvoted(np.array([3, 3]), np.array([False, True])).tolist() == [True, False]  # a tie: doubted


def test_a_rejection_the_person_outvotes_leaves_the_route_free_to_be_shown_again(routes):
    """With ε > 0, a D− label on an edge she has called good more often is no hard constraint: no
    edge raised, no sample rejected for keeping it optimal, the route not barred from repeating."""
    g = routes
    gd = guidance_search(g, base_costs(g), T + 1)
    k = len(gd.edges) // 2
    all_good = Critique(False, np.ones(T, dtype=bool))
    one_bad = edge_labels(gd, all_good).copy()
    one_bad[k] = False
    flip = Critique(False, one_bad[gd.edge_of_segment(T)])
    for eps in (0.0, 0.1):
        learner = BIRL(BIRL.Options(**{**PAPER, "contradicted_cost": 100.0}, seed=1, label_noise=eps))
        learner.reset(g)
        learner.update(g, gd, all_good)  # shown twice, every edge called good each time
        learner.update(g, gd, all_good)
        costs = learner.update(g, gd, flip)  # the third time edge k is called bad: outvoted 2 : 1
        if eps == 0.0:  # the paper's reading: every label true, edge k never again the best choice
            assert gd.edges[k] not in guidance_search(g, costs, T + 1).edges
        else:
            assert learner.stats["raised"] == 0 and learner.stats["contradiction"] == 0
            assert np.array_equal(costs, learner.costs(g, learner.weights))


def test_policy_walk_samples_the_target_distribution():
    target = np.array([1.0, 2.0, 4.0, 2.0, 1.0])  # on the grid z in -2..2
    log_target = lambda z: np.log(target[z[0] + 2])
    samples, _, _, acceptance, _ = policy_walk(log_target, np.zeros((1, 400), int), 2, 60, 20, np.random.default_rng(0))
    freq = np.bincount(samples[:, 0] + 2, minlength=5) / len(samples)
    assert np.allclose(freq, target / target.sum(), atol=0.03)
    assert 0.2 < acceptance < 1


def test_birl_options_are_strict():
    with pytest.raises(ValidationError):
        BIRL.Options(alpah=3)
    with pytest.raises(ValidationError):
        BIRL.Options(estimate="median")


# ------------------------------------------------------------------------- penalty and random


def test_penalty_raises_exactly_the_bad_edges_and_accumulates(routes):
    g = routes
    learner = Penalty(Penalty.Options(penalty=50.0))
    base = learner.reset(g, np.random.default_rng(0))
    gd = guidance_search(g, base, T + 1)
    critique = truthful_critique(g, gd)
    bad = gd.edges[~edge_labels(gd, critique)]
    costs = learner.update(g, gd, critique)
    assert len(bad) > 0
    assert np.allclose(costs - base, np.isin(np.arange(g.n_edges), bad) * 50.0)
    gd2 = guidance_search(g, costs, T + 1)
    assert not set(gd2.edges) & set(bad)
    first_edge_bad = Critique(False, np.arange(T) >= gd2.timesteps[1])  # every edge but the first
    more = gd2.edges[~edge_labels(gd2, first_edge_bad)]
    costs2 = learner.update(g, gd2, first_edge_bad)
    assert np.allclose(costs2 - base, np.isin(np.arange(g.n_edges), np.concatenate([bad, more])) * 50.0)
    assert np.array_equal(learner.reset(g, None), base)


def test_random_changes_every_query_ignores_critiques_and_is_seeded(routes):
    g = routes
    gd = guidance_search(g, base_costs(g), T + 1)
    all_bad, all_good = Critique(False, np.zeros(T, bool)), Critique(False, np.ones(T, bool))
    a, b = RandomCosts(), RandomCosts()
    ca = [a.reset(g, np.random.default_rng(5)), a.update(g, gd, all_bad), a.update(g, gd, all_bad)]
    cb = [b.reset(g, np.random.default_rng(5)), b.update(g, gd, all_good), b.update(g, gd, all_good)]
    for x, y in zip(ca, cb):
        assert np.array_equal(x, y)  # the critique makes no difference
    assert not np.array_equal(ca[0], ca[1]) and not np.array_equal(ca[1], ca[2])
    assert all(np.all(c >= base_costs(g)) and np.all(c < base_costs(g) + 1.0) for c in ca)
    fixed = RandomCosts(RandomCosts.Options(seed=3))
    assert np.array_equal(fixed.reset(g, np.random.default_rng(1)), fixed.reset(g, np.random.default_rng(2)))


def test_learners_are_registered_plugins():
    assert registry.get("learners", "birl") is BIRL
    assert registry.get("learners", "penalty") is Penalty
    assert registry.get("learners", "random") is RandomCosts
    for cls in (BIRL, Penalty, RandomCosts):
        assert cls.Options.model_config["extra"] == "forbid"
        assert all(f.description for f in cls.Options.model_fields.values())


def test_blame_moves_upstream_from_a_state_without_a_choice(routes):
    from blind_cli.learners.birl import upstream_blame

    g = routes
    gd = route_b_guidance(g)
    live = np.array([int(g.alive[g.edges[g.out_of(int(v)), 1]].sum()) for v in g.edges[gd.edges, 0]])
    good = np.ones(len(gd.edges), dtype=bool)
    good[-1] = False  # the edge into the goal
    blamed = upstream_blame(g, gd.edges, good)
    k = len(good) - 1
    while k > 0 and live[k] <= 1:
        k -= 1
    # every edge from the last state with a choice to the goal is bad; the rest stay good
    assert not blamed[k:].any() and blamed[:k].all()
    assert np.array_equal(upstream_blame(g, gd.edges, np.ones(len(good), bool)), np.ones(len(good), bool))


def test_path_features_are_the_paper_features_times_length(routes):
    from blind_cli.features import get_feature_set

    g = routes
    a, b = g.positions[g.edges[:, 0]], g.positions[g.edges[:, 1]]
    sensed = grid_map(0.02, [-0.5, -0.5, 0.5], [1.5, 0.5, 1.5], [0.3, -0.05, 0.9], [0.7, 0.05, 1.1])
    paper, path = get_feature_set("paper")(a, b, sensed), get_feature_set("paper-path")(a, b, sensed)
    assert np.allclose(path, paper * np.linalg.norm(b - a, axis=1)[:, None])


def test_birl_with_a_bad_edge_cost_never_repeats_a_bad_edge(routes):
    g = routes
    plain, plus = BIRL(BIRL.Options(seed=0, **PAPER)), BIRL(BIRL.Options(seed=0, bad_edge_cost=100.0, **PAPER))
    plain.reset(g, np.random.default_rng(0))
    costs0 = plus.reset(g, np.random.default_rng(0))
    assert np.array_equal(costs0, base_costs(g))  # nothing said yet: the paper's costs
    gd = guidance_search(g, costs0, T + 1)
    critique = truthful_critique(g, gd)
    bad = gd.edges[~edge_labels(gd, critique)]
    learned, penalised = plain.update(g, gd, critique), plus.update(g, gd, critique)
    assert np.allclose(penalised - learned, 100.0 * np.isin(np.arange(g.n_edges), bad))
    assert not np.isin(guidance_search(g, penalised, T + 1).edges, bad).any()


def test_radial_basis_features_mark_where_an_edge_runs(routes):
    from blind_cli.features import RBF_GRID, get_feature_set

    g = routes
    a, b = g.positions[g.edges[:, 0]], g.positions[g.edges[:, 1]]
    sensed = grid_map(0.02, [-0.5, -0.5, 0.5], [1.5, 0.5, 1.5], [0.3, -0.05, 0.9], [0.7, 0.05, 1.1])
    phi = get_feature_set("paper+rbf")(a, b, sensed)
    assert phi.shape == (len(a), 5 + int(np.prod(RBF_GRID)))
    assert np.allclose(phi[:, :5], get_feature_set("paper")(a, b, sensed))
    rbf = phi[:, 5:]
    assert np.all((rbf > 0) & (rbf <= 1))
    # edges far apart along x light up different bases
    mid = 0.5 * (a + b)
    first, last = np.argmin(mid[:, 0]), np.argmax(mid[:, 0])
    assert np.argmax(rbf[first]) != np.argmax(rbf[last])


# ------------------------------------------------------------------------- partial critiques


def first_bad_only(g, guidance):
    """The truthful critique as a person gives it who marks the first bad edge and stops: the edges
    before it good, the rest unlabelled (``Critique.labelled``)."""
    truth = truthful_critique(g, guidance)
    good = edge_labels(guidance, truth)
    first = int(np.flatnonzero(~good)[0])
    labelled_edge = np.arange(len(good)) <= first
    of = guidance.edge_of_segment(T)
    return Critique(False, (good | ~labelled_edge)[of], labelled=labelled_edge[of]), first


def test_unlabelled_edges_are_no_evidence_for_birl(routes):
    g = routes
    gd = guidance_search(g, base_costs(g), T + 1)
    partial, first = first_bad_only(g, gd)
    assert first < len(gd.edges) - 1  # edges after the first bad one are left unlabelled
    assert np.array_equal(edge_labelled(gd, partial), np.arange(len(gd.edges)) <= first)
    learner = BIRL(BIRL.Options(seed=2, chains=8, samples=10, burn_in=5))
    learner.reset(g, np.random.default_rng(0))
    learner.update(g, gd, partial)
    said = np.concatenate(learner._edges)
    assert set(said) <= set(gd.edges[: first + 1])  # nothing after the first bad edge became D+ or D-
    assert learner.stats["labels"] <= first + 1
    # the same critique with every edge labelled (what reading the blanks as good would give) counts more
    full = BIRL(BIRL.Options(seed=2, chains=8, samples=10, burn_in=5))
    full.reset(g, np.random.default_rng(0))
    full.update(g, gd, Critique(False, partial.segment_labels))
    assert len(np.concatenate(full._edges)) == len(gd.edges)


def test_penalty_raises_only_the_marked_bad_edge_of_a_partial_critique(routes):
    g = routes
    learner = Penalty(Penalty.Options(penalty=50.0))
    base = learner.reset(g, None)
    gd = guidance_search(g, base, T + 1)
    partial, first = first_bad_only(g, gd)
    costs = learner.update(g, gd, partial.labels())
    assert np.allclose(costs - base, np.isin(np.arange(g.n_edges), gd.edges[[first]]) * 50.0)


def test_a_unit_partly_unlabelled_is_unlabelled_unless_called_bad():
    from blind_cli.contracts import LabelUnits

    units = LabelUnits(np.array([0, 0, 1, 1, 2, 2]), "guidance edge")
    labels = np.array([True, True, False, True, True, True])
    labelled = np.array([True, True, True, False, True, False])
    np.testing.assert_array_equal(units.labelled(labels, labelled), [True, True, False])
    np.testing.assert_array_equal(units.labelled(labels, None), [True, True, True])
