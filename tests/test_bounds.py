"""Values that used to pass ``blind validate`` and then crash or eat the machine (issue 16) now fail
validation, one line naming the field; memory estimates fail before the allocation."""

import copy
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml

from blind_cli import resources
from blind_cli.errors import BlindError
from blind_cli.scenario import resolve_scenario, scenario_errors

BASE = yaml.safe_load(resolve_scenario("fetch_box").read_text())


def with_value(tmp_path, path: str, value, base=None):
    """fetch_box with ``value`` at the dotted ``path`` (integers index lists), written to a file."""
    doc = copy.deepcopy(base or BASE)
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    cur = doc
    for k in keys[:-1]:
        cur = cur.setdefault(k, {}) if isinstance(k, str) else cur[k]
    cur[keys[-1]] = value
    f = tmp_path / "case.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


@pytest.mark.parametrize(
    "path, value, field, says",
    [
        ("variation.x", [math.nan, 0.1], "variation.x[0]", "finite"),  # was an OverflowError traceback
        ("variation.yaw_deg", [-15.0, math.inf], "variation.yaw_deg[1]", "finite"),
        ("variation.x", [-1e300, 1e300], "variation.x[0]", "greater than or equal to -100"),
        ("sensor.width", 100_000_000, "sensor.width", "less than or equal to 8192"),  # was an 89 GiB allocation
        (
            "roadmap.demos",
            100_000_000_000,
            "roadmap.demos",
            "less than or equal to 10000",
        ),  # was 7.5 GB, then a failure
        ("sensor.resolution", 1e-9, "sensor.resolution", "greater than or equal to 0.001"),  # was 16 000 warnings
        ("sensor.resolution", 0.002, "sensor.resolution", "at most 1000 cells"),  # was 90 s and more per problem
        ("seeds.test", -5, "seeds.test", "greater than or equal to 0"),  # was a traceback
        (
            "scene.objects.3.pose.position",
            [1e12, 0.0, 0.7],
            "scene.objects[3].pose.position[0]",
            "less than or equal to 100",
        ),
        ("problems.goal.orientation_rpy", [0.0, 1e20, 0.0], "problems.goal.orientation_rpy[1]", "6.2832"),
        ("problems.ik_attempts", 10**9, "problems.ik_attempts", "less than or equal to 10000"),
        ("sensor.scan_pan_deg", list(range(100)), "sensor.scan_pan_deg", "at most 64"),
        ("planner.waypoints", 10**6, "planner.waypoints", "less than or equal to 1000"),
        ("learner.options.step", math.nan, "learner.options.step", "finite"),  # plugin options too
        ("name", "../../elsewhere", "name", "pattern"),  # names the cache file
        ("learner.options", {"new\x1eline": 1}, "learner.options['new\\x1eline']", "unknown key"),
    ],
)
def test_a_value_that_could_not_run_fails_validation_in_one_line_naming_its_field(tmp_path, path, value, field, says):
    f = with_value(tmp_path, path, value)
    _, errors = scenario_errors(f)
    assert errors, f"{path}: {value!r} passed validation"
    line = errors[0]
    assert line.startswith(f"{f}: {field}: "), line
    assert says in line and len(line.splitlines()) == 1, line


def test_the_bundled_scenarios_are_within_every_bound():
    for name in ("fetch_box", "panda_box"):
        assert scenario_errors(resolve_scenario(name))[1] == []


def test_a_nan_fails_blind_validate_with_exit_2_and_no_traceback(tmp_path):
    f = with_value(tmp_path, "variation.x", [math.nan, 0.1])
    for command in ("validate", "inspect"):
        proc = subprocess.run(
            [sys.executable, "-m", "blind_cli", command, str(f)], capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert "variation.x[0]" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


# ------------------------------------------------------------------------------------- memory estimates


def test_memory_limit_reads_sizes_with_units(monkeypatch):
    for text, expected in (
        ("512M", 512 * 2**20),
        ("8G", 8 * 2**30),
        ("1.5g", int(1.5 * 2**30)),
        ("1024", 1024),
        ("2GiB", 2 * 2**30),
    ):
        monkeypatch.setenv(resources.ENV, text)
        assert resources.memory_limit() == expected
    monkeypatch.delenv(resources.ENV)
    assert resources.memory_limit() == resources.DEFAULT_LIMIT
    monkeypatch.setenv(resources.ENV, "lots")
    with pytest.raises(BlindError, match="BLIND_MEMORY_LIMIT: expected a size"):
        resources.memory_limit()


def test_a_depth_image_too_large_for_the_memory_limit_fails_validation_and_the_limit_can_be_raised(
    tmp_path, monkeypatch
):
    doc = copy.deepcopy(BASE)
    doc["sensor"].update(width=8000, height=8000)
    f = with_value(tmp_path, "sensor.fov_deg", 60.0, doc)
    monkeypatch.delenv(resources.ENV, raising=False)
    _, errors = scenario_errors(f)
    assert len(errors) == 1 and errors[0].startswith(
        f"{f}: sensor.width, sensor.height: casting a 8000 × 8000 depth image"
    )
    assert "above the limit of 4.0 GiB" in errors[0] and "BLIND_MEMORY_LIMIT" in errors[0]
    monkeypatch.setenv(resources.ENV, "64G")
    assert scenario_errors(f)[1] == []


def test_sensing_checks_the_octomap_cells_against_the_limit_before_inserting(scenario, robot, monkeypatch):
    from blind_cli.world.problems import sample_problem
    from blind_cli.world.sensor import scan_poses, sense

    problem = sample_problem(scenario, robot, 0)
    fine = scenario.model_copy(update={"sensor": scenario.sensor.model_copy(update={"resolution": 0.005})})
    monkeypatch.setenv(resources.ENV, "20M")
    with pytest.raises(resources.ResourceError, match=r"sensor\.resolution: mapping \d+ depth readings at 0\.005 m"):
        sense(fine, scan_poses(robot, problem.start, fine.sensor), problem.scene)
    monkeypatch.delenv(resources.ENV)
    assert len(sense(fine, scan_poses(robot, problem.start, fine.sensor), problem.scene).occupied) > 0


MEASURE = """
import resource, sys
import numpy as np
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot, sample_problem
from blind_cli.world.sensor import depth_readings, scan_poses, sense, check_mapping
from blind_cli.world.scene import Obstacle
from blind_cli import resources
sc = load_scenario(resolve_scenario("fetch_box"))
robot = load_robot(sc)
p = sample_problem(sc, robot, 0)
what = sys.argv[1]
status = lambda key: int(next(l for l in open("/proc/self/status") if l.startswith(key)).split()[1]) * 1024
# the peak is this process's own high-water mark (VmHWM), reset just before the measured call: not
# ru_maxrss, which a child started by vfork inherits from its parent (pytest's whole RSS), and not
# numba compiling or loading the kernels (done by a small call first)
peak = lambda: status("VmHWM")
# from the resident size now (not the peak so far: memory freed after the imports is reused)
now = lambda: status("VmRSS")
def reset_peak():
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
if what == "rays":  # 640 x 480 rays against three sensed boxes
    boxes = [Obstacle(o.name, o.type, o.size, o.pose, True) for o in p.scene.obstacles if o.type == "box"][:3]
    sensor = sc.sensor.model_copy(update={"width": 640, "height": 480})
    camera = scan_poses(robot, p.start, sc.sensor)[0]
    depth_readings(sc.sensor.model_copy(update={"width": 4, "height": 3}), camera, boxes)  # kernels loaded
    reset_peak()
    before = now()
    depth_readings(sensor, camera, boxes)
    print(peak() - before, resources.ray_cast_bytes(640 * 480, 3))
else:  # the OctoMap of a 5 mm map
    fine = sc.model_copy(update={"sensor": sc.sensor.model_copy(update={"resolution": 0.005})})
    poses = scan_poses(robot, p.start, fine.sensor)
    readings = [depth_readings(fine.sensor, q, p.scene.sensed) for q in poses]
    cells = sum(float(np.sum(np.linalg.norm(r - q[:3, 3], axis=1))) / 0.005 + len(r) for r, q in zip(readings, poses))
    sense(sc, poses, p.scene)  # the kernels loaded first
    reset_peak()
    before = now()
    m = sense(fine, poses, p.scene)
    print(peak() - before, resources.octree_bytes(cells) + 3 * m.grid.size)
"""


@pytest.mark.parametrize("what", ["rays", "octree"])
def test_memory_estimates_bound_the_measured_peak(what):
    proc = subprocess.run([sys.executable, "-c", MEASURE, what], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    measured, estimate = map(float, proc.stdout.split())
    assert 2**20 < measured <= estimate, (what, measured, estimate)
    assert estimate < 20 * measured, (what, measured, estimate)  # an estimate, not a refusal of all work


# ------------------------------------------------------------------------------------- scene variation


def test_inspect_reports_the_sampled_offset_without_the_pivot_rotation(scenario):
    from blind_cli.world.scene import sample_scene

    v = scenario.variation
    assert v.pivot != (0.0, 0.0, 0.0) and v.yaw_deg[1] > 0
    raw_outside = 0
    for seed in range(50):
        scene = sample_scene(scenario, np.random.default_rng(seed))
        dx, dy = scene.offset(v.pivot)
        assert v.x[0] <= dx <= v.x[1] and v.y[0] <= dy <= v.y[1]
        raw = scene.transform[:2, 3]
        raw_outside += not (v.x[0] <= raw[0] <= v.x[1] and v.y[0] <= raw[1] <= v.y[1])
    assert raw_outside > 0  # the translation alone includes the pivot's turn: what inspect used to show
