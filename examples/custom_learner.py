"""A learner of your own in BLIND's loop: any object with ``reset`` and ``update`` (the Learner protocol).

``reset(g, rng)`` gives the first edge costs of the connected task model g; ``update(g, guidance,
labels)`` the costs after a critique (``labels``: accepted, and good/bad per trajectory segment). This one spreads the blame in space: an edge labelled
bad gets P-BLIND's large cost, and every edge whose midpoint lies within ``radius`` of a bad
edge's midpoint gets a share of it, falling off with distance — what went wrong near there
probably goes wrong for the neighbouring routes too.

    python examples/custom_learner.py
"""

import numpy as np

import blind
from blind_cli.contracts import edge_labels
from blind_cli.roadmap import base_costs


class NearbyPenalty:
    def __init__(self, penalty: float = 100.0, radius: float = 0.15):
        self.penalty, self.radius = penalty, radius

    def reset(self, g, rng=None) -> np.ndarray:
        self.midpoints = 0.5 * (g.positions[g.edges[:, 0]] + g.positions[g.edges[:, 1]])  # (E, 3)
        self.extra = np.zeros(g.n_edges)
        return base_costs(g) + self.extra

    def update(self, g, guidance, labels) -> np.ndarray:
        bad = guidance.edges[~edge_labels(guidance, labels)]
        for e in bad:
            d = np.linalg.norm(self.midpoints - self.midpoints[e], axis=1)
            self.extra += self.penalty * np.clip(1.0 - d / self.radius, 0.0, None)  # 1 at the edge, 0 at radius
        return base_costs(g) + self.extra


def main() -> None:
    sc = blind.load_scenario("fetch_box")
    # a small task model so the example runs in seconds: 8 demonstrations, not vetted
    sc = sc.model_copy(update={"roadmap": sc.roadmap.model_copy(update={"demos": 8, "vet": False})})
    problem = blind.sample_problem(sc, seed=5)
    roadmap = blind.build_roadmap(sc, problem.robot)  # cached after the first run
    for name, learner in (("nearby-penalty (ours)", NearbyPenalty()), ("p-blind", "penalty")):
        episode = blind.solve(problem, critic="oracle", learner=learner, roadmap=roadmap, scenario=sc, max_queries=5)
        outcome = "accepted" if episode.success else "not accepted"
        print(f"{name}: {outcome} after {len(episode.queries)} queries")


if __name__ == "__main__":
    main()
