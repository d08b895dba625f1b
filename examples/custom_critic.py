"""A critic of your own, as a plain Python function, in BLIND's loop (Algorithm 1).

The function gets the proposed trajectory (T+1 waypoints) and the problem, and answers
True/False or one label per segment (True = good). This one is a cautious person: a segment
is good only if the robot keeps 1 cm from the box everywhere along it (the oracle's swept
clearances on the true scene, which the robot itself only partly sees), and the gripper never
drops below the box's floor level. BLIND learns from those labels like from any critic's.

    python examples/custom_critic.py
"""

import numpy as np

import blind
from blind_cli.critics.oracle import Oracle

MARGIN = 0.01  # m from the true box along every segment


def main() -> None:
    sc = blind.load_scenario("fetch_box")
    # a small task model so the example runs in seconds: 8 demonstrations, not vetted
    sc = sc.model_copy(update={"roadmap": sc.roadmap.model_copy(update={"demos": 8, "vet": False})})
    problem = blind.sample_problem(sc, seed=1)
    oracle = Oracle()

    def person(trajectory: np.ndarray, problem: blind.Problem) -> np.ndarray:
        return oracle.clearances(problem, trajectory).scene >= MARGIN  # swept, on the true scene

    def show(query) -> None:
        labels = "".join("+" if ok else "-" for ok in query.critique.segment_labels)
        print(f"query {query.index}: {'accepted' if query.critique.accepted else 'rejected'} {labels}")

    episode = blind.solve(problem, critic=person, method="blind", scenario=sc, max_queries=5, on_query=show)
    if episode.success:
        clearance = oracle.clearances(problem, episode.final_trajectory).scene.min()
        print(f"accepted after {len(episode.queries)} queries; smallest clearance to the true box {clearance:.3f} m")
    else:
        print(f"no trajectory accepted in {len(episode.queries)} queries")


if __name__ == "__main__":
    main()
