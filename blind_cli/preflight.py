"""Checks that sample a scenario's first problems before a run.

The schema (``blind validate``) cannot know that no IK solution reaches a region or that the camera
sees nothing from the start configuration: only sampling a problem tells. ``blind validate --deep``
samples a few test and training problems and reports both, one line each, in seconds; a roadmap
build samples its first training problems before it starts any worker, so an impossible region
fails at once, with the reason, instead of after every demonstration slot has spent its retries.
"""

from __future__ import annotations

from blind_cli.contracts import Problem
from blind_cli.errors import BlindError
from blind_cli.scenario import Scenario

PROBES = 3  # problems sampled per kind (test, training)


def sample(scenario: Scenario, robot, seed: int) -> Problem | BlindError:
    """Problem ``seed``, or the one-line error that says why it cannot be sampled."""
    from blind_cli.world.problems import sample_problem

    try:
        return sample_problem(scenario, robot, int(seed))
    except BlindError as exc:
        return exc


def _seed_list(seeds: list[int]) -> str:
    return ", ".join(str(s) for s in seeds)


def require_a_problem(scenario: Scenario, robot, seeds: list[int], kind: str = "training") -> Problem:
    """The first of ``seeds`` whose problem can be sampled; if none can, a BlindError with the reason."""
    errors = []
    for seed in seeds:
        result = sample(scenario, robot, seed)
        if isinstance(result, Problem):
            return result
        errors.append(result)
    raise BlindError(f"{errors[0]} (every one of {kind} problems {_seed_list(seeds)})")


def deep_check(scenario: Scenario, robot, n: int = PROBES) -> tuple[list[str], list[str]]:
    """(errors, warnings) from sampling the first ``n`` test and training problems: regions no IK
    reaches, and a camera that senses nothing from the start configuration."""
    from blind_cli.world.problems import test_seeds, train_seeds

    source = scenario.source or scenario.name
    errors: list[str] = []
    warnings: list[str] = []
    if not any(o.sensed for o in scenario.scene.objects):
        warnings.append(
            f"{source}: scene.objects: no object is sensed (sensed: true): the planner will see an empty map"
        )
    for kind, seeds in (("test", test_seeds(scenario, n)), ("training", train_seeds(scenario, n))):
        results = {seed: sample(scenario, robot, seed) for seed in seeds}
        failed: dict[str, list[int]] = {}
        for seed, r in results.items():
            if isinstance(r, BlindError):
                failed.setdefault(str(r), []).append(seed)
        for message, which in failed.items():
            every = len(which) == len(seeds)
            (errors if every else warnings).append(
                f"{message} ({'every one of' if every else f'{len(which)} of {len(seeds)}'} {kind} problems "
                f"{_seed_list(seeds) if every else _seed_list(which)})"
            )
        sampled = {seed: r for seed, r in results.items() if isinstance(r, Problem)}
        blind = [seed for seed, p in sampled.items() if len(p.planning.sensed.hits) == 0]
        if blind and scenario.sensor.type == "camera" and any(o.sensed for o in scenario.scene.objects):
            s = scenario.sensor
            line = (
                f"{source}: sensor: the camera senses nothing from the start of {kind} problem"
                f"{'s' if len(blind) > 1 else ''} {_seed_list(blind)} (no reading on a sensed object within "
                f"{s.min_range:g}-{s.max_range:g} m, {s.fov_deg:g}° field of view): check sensor.min_range, "
                f"sensor.max_range, sensor.fov_deg, robot.camera_frame and which scene.objects are sensed"
            )
            (errors if len(blind) == len(sampled) else warnings).append(line)
    return errors, warnings
