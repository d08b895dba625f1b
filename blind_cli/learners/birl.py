"""BLIND's learner: Bayesian inverse reinforcement learning over the task model (paper Sec. III-B).

The connected roadmap G' is an MDP: vertices are states, out-edges are actions, and an edge's
cost is its negative reward. The reward is linear in the edge features,
R(e) = w · φ(e), on top of the shared base cost (:func:`blind_cli.roadmap.base_costs`), so

    c_w(e) = base(e) − w · φ(e).

A critique labels each guidance edge (s_i, a_i) good (D+) or bad (D−). Following Ramachandran &
Amir (2007, "Bayesian Inverse Reinforcement Learning"), the posterior over w is sampled with
PolicyWalk: a random walk on a grid of step δ inside [−bound, bound]^F (uniform prior), accepting
with the likelihood ratio. C chains run at once: their costs are an (E, C) matrix that goes
through the level-by-level DAG DP in one pass per MCMC step (:class:`blind_cli.roadmap.LevelDP`).

UpdateRoadmap (line 10) takes one reward from the posterior. By default it is a random sample
that honours the critiques in the paper's own terms, a_i ∉ E(s_i) for every (s_i, a_i) ∈ D−
(:func:`contradicted_labels`): the soft likelihood alone leaves a sample free to keep a rejected
guidance optimal, and a third of the queries then showed the person a guidance seen before.
When no sample honours them all (a linear reward over five features cannot say everything a
person says about a route), ``contradicted_cost`` raises the cost of exactly the bad edges the
chosen reward still prefers (:func:`raise_contradicted`): the reward generalises where it can,
P-BLIND's rule covers the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from blind_cli.contracts import Guidance, Labels, edge_labelled, edge_labels
from blind_cli.roadmap import ConnectedRoadmap, base_costs

LOG_HALF = -np.log(2.0)


def edge_costs(base: np.ndarray, phi: np.ndarray, w: np.ndarray) -> np.ndarray:
    """c_w(e) = base(e) − R(e) with R(e) = w · φ(e) (paper Sec. III-B); ``w`` (F,) or (F,C)."""
    return base[:, None] - phi @ w if w.ndim == 2 else base - phi @ w


def q_values(costs: np.ndarray, cost_to_go_next: np.ndarray) -> np.ndarray:
    """Q(s,a) = R(s,a) + V(next(a)) with V = −(cost-to-go), i.e. −(c(a) + C(next(a))) (Sec. III-B)."""
    return -(costs + cost_to_go_next)


def log1mexp(x: np.ndarray) -> np.ndarray:
    """log(1 − eˣ) for x ≤ 0, accurate at both ends (Mächler 2012)."""
    with np.errstate(divide="ignore"):
        return np.where(x > LOG_HALF, np.log(-np.expm1(x)), np.log1p(-np.exp(x)))


def live_actions(g: ConnectedRoadmap, states: np.ndarray) -> np.ndarray:
    """(n,) how many of each state's out-edges lead to a vertex from which the goal is reachable."""
    alive_out = np.concatenate([[0], np.cumsum(g.alive[g.edges[g.out_edges, 1]])])
    states = np.asarray(states, dtype=np.int64)
    return alive_out[g.out_ptr[states + 1]] - alive_out[g.out_ptr[states]]


@dataclass(frozen=True)
class Evidence:
    """Labelled (state, action) pairs laid out for vectorised softmax over each state's actions.

    ``actions`` lists, label after label, every action available at the label's state (edge
    positions in the DP's level order); ``starts`` are the segment starts for ``reduceat``;
    ``chosen`` indexes the labelled action in ``actions``. A bad label at a state with a single
    live action has likelihood 1 − 1 = 0 under EVERY reward, so it carries no information and is
    left out (``counts`` is False for it) instead of zeroing the whole posterior.
    """

    actions: np.ndarray  # (A,) level-order edge positions
    label_of: np.ndarray  # (A,) which label each action row belongs to
    starts: np.ndarray  # (L,)
    chosen: np.ndarray  # (L,)
    good: np.ndarray  # (L,) bool
    counts: np.ndarray  # (L,) bool
    doubted: np.ndarray | None = None  # (L,) bool: D− labels the hard reading leaves out (:func:`outvoted`)

    @property
    def bad(self) -> np.ndarray:
        """(L,) bool: the D− labels that count in the hard reading a_i ∉ E(s_i)."""
        bad = self.counts & ~self.good
        return bad if self.doubted is None else bad & ~self.doubted

    @classmethod
    def build(
        cls, g: ConnectedRoadmap, edges: np.ndarray, good: np.ndarray, doubted: np.ndarray | None = None
    ) -> Evidence:
        inv = np.empty(g.n_edges, dtype=np.int64)
        inv[g.dp.perm] = np.arange(g.n_edges)
        states = g.edges[edges, 0]
        lo, hi = g.out_ptr[states], g.out_ptr[states + 1]
        sizes = hi - lo
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        label_of = np.repeat(np.arange(len(edges)), sizes)
        rows = g.out_edges[lo[label_of] + np.arange(sizes.sum()) - starts[label_of]]
        chosen = starts + np.array(
            [np.flatnonzero(rows[s : s + n] == e)[0] for s, n, e in zip(starts, sizes, edges)], dtype=np.int64
        )
        good = np.asarray(good, bool)
        return cls(inv[rows], label_of, starts, chosen, good, good | (live_actions(g, states) > 1), doubted)


def action_values(g: ConnectedRoadmap, costs_sorted: np.ndarray, evidence: Evidence, alpha: float = 1.0):
    """(α Q(s, b) for every action b at every labelled state (A,C), its maximum per label (L,C)).
    Dead actions get −inf; the labelled action itself is always live, so the maximum is finite."""
    values = g.dp.values(costs_sorted)  # (V,C) cost-to-go, level order
    a = evidence.actions
    aq = alpha * q_values(costs_sorted[a], values[g.dp.dst_pos[a]])
    return aq, np.maximum.reduceat(aq, evidence.starts, axis=0)


def optimal_bad_actions(g: ConnectedRoadmap, costs_sorted: np.ndarray, evidence: Evidence) -> np.ndarray:
    """(B,C) for each counted D− label (in label order) and reward column: is its action still an
    optimal one at its state, a_i ∈ E(s_i), ties included?"""
    aq, top = action_values(g, costs_sorted, evidence)
    bad = evidence.bad
    tie = 1e-9 * np.maximum(1.0, np.abs(top[bad]))
    return aq[evidence.chosen[bad]] >= top[bad] - tie


def contradicted_labels(
    g: ConnectedRoadmap, costs_sorted: np.ndarray, evidence: Evidence, rejected: list[np.ndarray]
) -> np.ndarray:
    """(C,) how far each column's reward contradicts the critiques, lexicographically: (number of
    rejected guidances that are still a least-cost route) · (L+1) + (number of counted D− actions
    still optimal, :func:`optimal_bad_actions`). Zero means no labelled-bad edge is the best
    choice at its state, so the next guidance leaves every such state elsewhere; the first term
    catches a guidance shown again when some D− label cannot be honoured."""
    optimal_bad = optimal_bad_actions(g, costs_sorted, evidence).sum(axis=0)
    inv = np.empty(g.n_edges, dtype=np.int64)
    inv[g.dp.perm] = np.arange(g.n_edges)
    best = g.dp.values(costs_sorted)[g.dp.pos[g.start]]  # (C,) least route cost
    repeated = sum(
        (costs_sorted[inv[edges]].sum(axis=0) <= best + 1e-9 * np.maximum(1.0, np.abs(best))).astype(int)
        for edges in rejected
    )
    return repeated * (len(evidence.chosen) + 1) + optimal_bad


def raise_contradicted(
    g: ConnectedRoadmap, costs: np.ndarray, evidence: Evidence, cost: float
) -> tuple[np.ndarray, int]:
    """``costs`` (E,) with ``cost`` added to every D− edge that is still an optimal action at its
    state, again until none newly is (raising one edge changes the cost-to-go upstream); returns
    the new costs and how many edges were raised. What the linear reward cannot honour of the
    critique, P-BLIND's rule does: only there, so the reward's generalisation stays elsewhere."""
    bad_edges = g.dp.perm[evidence.actions[evidence.chosen[evidence.bad]]]
    costs, raised = costs.copy(), np.zeros(g.n_edges, dtype=bool)
    for _ in range(len(bad_edges)):
        new = optimal_bad_actions(g, costs[g.dp.perm][:, None], evidence)[:, 0] & ~raised[bad_edges]
        if not new.any():
            break
        newly = np.zeros(g.n_edges, dtype=bool)
        newly[bad_edges[new]] = True  # an edge labelled bad twice is raised once
        raised |= newly
        costs[newly] += cost
    return costs, int(raised.sum())


def log_likelihood(
    g: ConnectedRoadmap, costs_sorted: np.ndarray, evidence: Evidence, alpha: float, label_noise: float = 0.0
) -> np.ndarray:
    """log Pr(D+, D− | R) for each of C reward columns (paper Sec. III-B, Ramachandran & Amir 2007):

        Pr(a_i ∈ E(s_i) | R) = exp(α Q(s_i, a_i)) / Σ_b exp(α Q(s_i, b))     for (s_i, a_i) ∈ D+
        Pr(a_i ∉ E(s_i) | R) = 1 − exp(α Q(s_i, a_i)) / Σ_b exp(α Q(s_i, b)) for (s_i, a_i) ∈ D−

    the sum running over the actions b available at s_i; log-sum-exp per state by ``reduceat``.
    ``costs_sorted`` (E,C) are edge costs in the DP's level order.

    ``label_noise`` ε (ours, beyond the paper): the person gives each label wrong with probability
    ε, so what she said is observed with (the flip-noise likelihood of learning with noisy labels,
    Frénay & Verleysen 2014, "Classification in the presence of label noise: a survey")

        Pr(observed label | R) = (1 − ε) Pr(label | R) + ε (1 − Pr(label | R)) = ε + (1 − 2ε) Pr(label | R):

    a label no reward explains costs at most log ε instead of −∞, and ε → ½ says nothing. ε = 0 is the paper's.
    """
    aq, top = action_values(g, costs_sorted, evidence, alpha)
    with np.errstate(invalid="ignore"):
        total = np.add.reduceat(np.exp(aq - top[evidence.label_of]), evidence.starts, axis=0)
    log_p = aq[evidence.chosen] - top - np.log(total)
    log_p = np.minimum(log_p, 0.0)  # rounding can leave a hair above log 1
    per_label = np.where(evidence.good[:, None], log_p, log1mexp(log_p))
    if label_noise:
        with np.errstate(divide="ignore"):
            per_label = np.logaddexp(np.log(label_noise), np.log1p(-2.0 * label_noise) + per_label)
    return np.where(evidence.counts[:, None], per_label, 0.0).sum(axis=0)


def outvoted(edges: np.ndarray, good: np.ndarray) -> np.ndarray:
    """(L,) bool: the D− labels whose edge the person has called good at least as often as bad.

    A person who errs with probability ε < ½ calls a truly good edge bad less often than good, so
    when her own labels of one edge (the same guidance edge shown in several proposals) do not
    outvote "good", the hard reading of her D− there (:func:`optimal_bad_actions`,
    :func:`raise_contradicted`, the no-repeat rule of :func:`contradicted_labels`) would lock the
    learner onto what is most likely her mistake; the soft likelihood still weighs every label.
    """
    edges, good = np.asarray(edges, dtype=np.int64), np.asarray(good, dtype=bool)
    ids, at = np.unique(edges, return_inverse=True)
    net = np.zeros(len(ids), dtype=np.int64)  # (bad labels) − (good labels) per edge
    np.add.at(net, at, np.where(good, -1, 1))
    return ~good & (net[at] <= 0)


def upstream_blame(g: ConnectedRoadmap, edges: np.ndarray, good: np.ndarray) -> np.ndarray:
    """Labels of a guidance's edges with a bad edge's blame also laid on the choice that led to it
    when its own state offers no other live action.

    Such a label says nothing about the reward (1 − softmax = 0 for every w, see
    :class:`Evidence`), yet the route was still bad: the last state with a choice chose it. The
    vertex just before the goal, say, often has the goal edge alone; without this its collision
    would never move the guidance off the vertex.
    """
    good = np.asarray(good, dtype=bool).copy()
    live = live_actions(g, g.edges[edges, 0])
    for k in range(len(edges) - 1, 0, -1):
        if not good[k] and live[k] <= 1:
            good[k - 1] = False
    return good


def policy_walk(log_post, z0: np.ndarray, n_grid: int, steps: int, burn_in: int, rng: np.random.Generator):
    """PolicyWalk (Ramachandran & Amir 2007, Alg. 2) on integer grid coordinates z ∈ [−n, n]^F,
    C chains in the columns of ``z0`` (F,C): move one random coordinate of each chain by ±1 and
    accept with probability min(1, P(z')/P(z)); a move off the grid has prior 0 and is refused.

    Returns (samples (steps·C, F) after ``burn_in``, their log posteriors (steps·C,), final z
    (F,C), acceptance rate, evaluations).
    """
    F, C = z0.shape
    z, ll = z0.copy(), log_post(z0)
    cols = np.arange(C)
    kept, kept_ll, accepted = [], [], 0
    for step in range(burn_in + steps):
        j = rng.integers(F, size=C)
        z1 = z.copy()
        z1[j, cols] += rng.choice((-1, 1), size=C)
        inside = np.abs(z1[j, cols]) <= n_grid
        z1[:, ~inside] = z[:, ~inside]  # never evaluate off the grid; those moves are refused below
        ll1 = log_post(z1)
        with np.errstate(invalid="ignore"):
            better = np.log(rng.random(C)) < ll1 - ll
        accept = inside & (better | (np.isneginf(ll) & (ll1 > -np.inf)))  # a chain at zero likelihood moves on
        z[:, accept], ll[accept] = z1[:, accept], ll1[accept]
        accepted += int(accept.sum())
        if step >= burn_in:
            kept.append(z.T.copy())
            kept_ll.append(ll.copy())
    samples = np.concatenate(kept) if kept else z.T.copy()
    lls = np.concatenate(kept_ll) if kept_ll else ll.copy()
    return samples, lls, z, accepted / (C * (burn_in + steps)), C * (burn_in + steps + 1)


class BIRL:
    """BIRL + UpdateRoadmap (Alg. 1 lines 9–10): edge costs from the posterior over w given every
    critique of the episode."""

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        alpha: float = Field(
            default=5.0, gt=0, description="confidence α of the softmax policy (both presets; 20 tried, not adopted)"
        )
        step: float = Field(
            default=0.02, gt=0, description="PolicyWalk grid step δ on each weight (blind: 0.02; paper: 0.2)"
        )
        bound: float = Field(
            default=0.1,
            gt=0,
            description="weights lie in [-bound, bound] (uniform prior on the grid; "
            "blind: 0.1; paper: 1, with which the features' metres drown "
            "the base cost)",
        )
        chains: int = Field(default=32, ge=1, description="MCMC chains run together (one DP pass per step)")
        samples: int = Field(default=50, ge=1, description="MCMC steps kept per chain after burn-in")
        burn_in: int = Field(default=50, ge=0, description="MCMC steps discarded per chain at every update")
        estimate: Literal["mean", "sample", "map", "consistent", "least-change"] = Field(
            default="consistent",
            description="edge costs from a random posterior sample whose reward honours the critiques (no edge "
            "labelled bad optimal at its state, no rejected guidance a least-cost route; measured best "
            "on fetch_box; both presets); experimental (tried, not adopted): from the sample among those "
            "that honour them that changes the base costs least (least-change), from any posterior sample "
            "(Thompson sampling), from the posterior mean, or from the most probable sample (MAP)",
        )
        label_noise: float = Field(
            default=0.0,
            ge=0,
            lt=0.5,
            description="ε: the chance that the person gives a label wrong (each label observed with "
            "ε + (1 − 2ε) Pr(label | R), log_likelihood; with ε > 0 the hard reading of D− also leaves "
            "out the edges her own labels call good at least as often, outvoted); 0: the paper's, every "
            "label true",
        )
        seed: int | None = Field(default=None, description="fixed seed; None: the episode's generator")
        bad_edge_cost: float = Field(
            default=0.0,
            ge=0,
            description="experimental (method blind+, tried, not adopted): also add this cost to every edge labelled "
            "bad (P-BLIND's penalty on top of the learned reward); 0: BLIND (both presets)",
        )
        contradicted_cost: float = Field(
            default=100.0,
            ge=0,
            description="add this cost to the edges labelled bad that the chosen reward still makes the best "
            "action at their state (what no linear reward honours; blind: 100); 0: none (paper)",
        )

    def __init__(self, options: BIRL.Options | None = None):
        self.options = options or self.Options()
        self.rng = np.random.default_rng(self.options.seed)
        self.n_grid = int(np.floor(self.options.bound / self.options.step + 1e-9))
        self._edges: list[np.ndarray] = []  # the labelled edges of each critique
        self._good: list[np.ndarray] = []
        self._rejected: list[np.ndarray] = []  # this problem's rejected guidances (edge ids)
        self.z: np.ndarray | None = None
        self.weights = np.zeros(0)  # the w behind the last costs
        self.samples = np.zeros((0, 0))  # posterior samples of w of the last update
        self.stats: dict = {}
        self._consistency: dict = {}

    def costs(self, g: ConnectedRoadmap, w: np.ndarray) -> np.ndarray:
        costs = edge_costs(base_costs(g), g.features, w)
        if self.options.bad_edge_cost and self._edges:
            # the person's own words about an edge outweigh what the linear reward can express
            bad = np.concatenate(self._edges)[~np.concatenate(self._good)]
            costs = costs.copy()
            costs[np.unique(bad)] += self.options.bad_edge_cost
        return costs

    def reset(self, g: ConnectedRoadmap, rng: np.random.Generator | None = None) -> np.ndarray:
        """No critique yet: the prior mean w = 0, i.e. the base costs."""
        if self.options.seed is not None or rng is None:
            self.rng = np.random.default_rng(self.options.seed)
        else:
            self.rng = rng
        self._edges, self._good, self._rejected = [], [], []
        F = g.features.shape[1]
        self.z = self.rng.integers(-self.n_grid, self.n_grid + 1, size=(F, self.options.chains))
        self.weights, self.samples, self.stats, self._consistency = np.zeros(F), np.zeros((0, F)), {}, {}
        return self.costs(g, self.weights)

    def update(self, g: ConnectedRoadmap, guidance: Guidance, labels: Labels) -> np.ndarray:
        """Add the critique's edge labels to the episode's evidence and resample the posterior;
        chains continue from where the last update left them (a warm start), then burn in again."""
        if self.z is None or self.z.shape[0] != g.features.shape[1]:
            self.reset(g, self.rng)
        edges = np.asarray(guidance.edges, dtype=np.int64)
        good = upstream_blame(g, edges, edge_labels(guidance, labels))
        # what the person said nothing of is no evidence, neither D+ nor D- (a blamed choice is D-)
        said = edge_labelled(guidance, labels) | ~good
        self._edges.append(edges[said])
        self._good.append(good[said])
        self._rejected.append(edges)
        return self._resample(g)

    def recall(self, g: ConnectedRoadmap, routes) -> np.ndarray:
        """Start from a session's earlier problems (:mod:`blind_cli.session`): their labelled
        routes, laid onto this G' (edge ids, labels, accepted), are evidence like this problem's
        own, and the posterior is sampled given all of it (one reward for the whole task)."""
        for edges, good, _ in routes:
            self._edges.append(np.asarray(edges, dtype=np.int64))
            self._good.append(upstream_blame(g, edges, good))
        return self._resample(g)

    def _resample(self, g: ConnectedRoadmap) -> np.ndarray:
        """Sample the posterior given the evidence so far; UpdateRoadmap from the chosen reward."""
        o = self.options
        edges, good = np.concatenate(self._edges), np.concatenate(self._good)
        doubted = outvoted(edges, good) if o.label_noise else None
        evidence = Evidence.build(g, edges, good, doubted)
        rejected = self._rejected
        if doubted is not None:  # a rejected guidance with no edge still believed bad may be shown again
            believed_bad = edges[~good & ~doubted]
            rejected = [r for r in rejected if np.isin(r, believed_bad).any()]
        base_s, phi_s = base_costs(g)[g.dp.perm], g.features[g.dp.perm]

        def log_post(z):  # uniform prior on the grid: posterior ∝ likelihood
            return log_likelihood(g, edge_costs(base_s, phi_s, z * o.step), evidence, o.alpha, o.label_noise)

        assert self.z is not None  # (reset above)
        samples, lls, self.z, acceptance, evaluations = policy_walk(
            log_post, self.z, self.n_grid, o.samples, o.burn_in, self.rng
        )
        self.samples = samples * o.step
        if o.estimate == "mean":
            self.weights = self.samples.mean(axis=0)
        elif o.estimate == "map":
            self.weights = self.samples[int(np.argmax(lls))]
        elif o.estimate in ("consistent", "least-change"):
            self.weights = self.samples[self._consistent_sample(g, evidence, base_s, phi_s, rejected)]
        else:
            self.weights = self.samples[self.rng.integers(len(self.samples))]
        costs = self.costs(g, self.weights)
        raised = 0
        if o.contradicted_cost:
            costs, raised = raise_contradicted(g, costs, evidence, o.contradicted_cost)
        self.stats = {
            "labels": int(evidence.counts.sum()),
            "raised": raised,
            **self._consistency,
            "acceptance": acceptance,
            "dp_evaluations": evaluations,
            "posterior_mean": self.samples.mean(axis=0).tolist(),
            "posterior_std": self.samples.std(axis=0).tolist(),
        }
        return costs

    def _consistent_sample(self, g: ConnectedRoadmap, evidence: Evidence, base_s, phi_s, rejected) -> int:
        """Index of a random kept sample whose reward honours the critiques: no D− action optimal
        at its state (Thompson sampling conditioned on the hard reading of D−, a_i ∉ E(s_i)) and
        no rejected guidance still a least-cost route (:func:`contradicted_labels`). Samples are
        tried in random order, ``chains`` at a time (one DP pass each); when no linear reward
        honours every label, the first that contradicts them least.

        ``estimate: least-change``: samples are tried from the smallest mean |R(e)| over the roadmap's edges
        up, so the first that honours the critiques is the reward that moves the base costs least
        (P-BLIND's minimal detour, with the reward's generalisation)."""
        if self.options.estimate == "least-change":
            unique, first = np.unique(self.samples, axis=0, return_index=True)
            change = np.abs(phi_s @ unique.T).mean(axis=0)
            order = first[np.lexsort((self.rng.random(len(first)), change))]
        else:
            order = self.rng.permutation(len(self.samples))
        C = self.options.chains
        best, best_score = int(order[0]), np.inf
        for lo in range(0, len(order), C):
            idx = order[lo : lo + C]
            score = contradicted_labels(g, edge_costs(base_s, phi_s, self.samples[idx].T), evidence, rejected)
            k = int(np.argmin(score))
            if score[k] < best_score:
                best, best_score = int(idx[k]), int(score[k])
            if best_score == 0:
                break
        self._consistency = {"consistent_tried": int(min(lo + C, len(order))), "contradiction": best_score}
        return best
