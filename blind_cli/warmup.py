"""Compiled code, loaded once in the forkserver that forks the demonstration workers.

numba keeps the machine code of every compiled function on disk (``cache=True``), but a process
still loads it at each function's first call, and the demonstrations run in worker processes
forked from a forkserver (:mod:`blind_cli.demos`): without this module each worker loaded some 30
functions again (~60 ms of CPU; when a worker was forked per demo, more than the demo's own work).
Imported by the forkserver (``demos.DEMO_PRELOAD``), :func:`warm_up` does one demonstration's work
on the bundled default scenario except OMPL's solve — samples its first training problem (IK,
sensing), checks configurations and motions on the sensed map and reviews a path with the oracle —
so every worker inherits the loaded code, and the default scenario's robot (``load_robot`` caches it).

It never calls OMPL, so the workers still start from a process that has never drawn from OMPL's
generator (the roadmap's determinism rests on that), and it changes no result: a worker that finds
nothing loaded loads it itself.
"""

from __future__ import annotations

import gc

import numpy as np

from blind_cli.errors import BlindError


def warm_up() -> None:
    """Run every compiled function a demonstration calls once (see the module docstring)."""
    from blind_cli.demos import truth_check
    from blind_cli.methods import build_automatic_critic
    from blind_cli.planners.ompl import SensedValidity, recheck, waypoints_along
    from blind_cli.registration import footprint_frame
    from blind_cli.scenario import DEFAULT_SCENARIO, load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot, sample_problem, train_seeds

    scenario = load_scenario(resolve_scenario(DEFAULT_SCENARIO))
    robot = load_robot(scenario)
    problem = sample_problem(scenario, robot, train_seeds(scenario, 1)[0])
    planning = problem.planning
    validity = SensedValidity(robot, planning.sensed.boxes, 0.0, scenario.roadmap.check_resolution)
    path = waypoints_along(
        np.array([planning.start, robot.random_configuration(np.random.default_rng(0)), planning.goal]),
        scenario.planner.waypoints,
    )
    validity.configurations_valid(path)
    recheck(path, validity.is_valid, validity.joint_step, validity.segment_valid)
    for q0, q1 in zip(path[:-1], path[1:]):
        validity.segment_valid(q0, q1)
    footprint_frame(planning.sensed.occupied)
    truth_check(scenario, problem, path)
    build_automatic_critic(scenario).review(problem, path)


try:
    warm_up()
except (
    BlindError,
    OSError,
    ValueError,
):  # e.g. an installation without the bundled scenarios: workers load it themselves
    pass
gc.freeze()  # the workers' garbage collections then leave the server's objects (and their pages) alone
