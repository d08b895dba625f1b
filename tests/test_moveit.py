"""MoveIt / MotionBenchMaker problems in: the YAML readers, import-scene, the full-knowledge map and
plan-benchmark (real planners, the oracle's coal check, the SQLite store)."""

import json
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from blind_cli.collision import Boxes
from blind_cli.errors import BlindError
from blind_cli.world.moveit import MoveItError, read_motion_plan_request, read_planning_scene

MBM = Path(__file__).parent / "fixtures" / "mbm"
BOX_SCENE, BOX_REQUEST = MBM / "box_fetch" / "scene0005.yaml", MBM / "box_fetch" / "request0005.yaml"
TABLE_SCENE = MBM / "table_pick_fetch" / "scene0006.yaml"


def blind(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blind_cli.cli", *args], capture_output=True, text=True, timeout=300)


def write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


# --- the readers -----------------------------------------------------------------------------------


def test_mbm_scene_primitives_and_poses():
    raw = yaml.safe_load(BOX_SCENE.read_text())["world"]["collision_objects"]
    scene = read_planning_scene(BOX_SCENE)
    assert scene.robot_model == "fetch" and len(scene.obstacles) == len(raw) == 7
    by_name = {o.name: o for o in scene.obstacles}
    for obj in raw:
        o = by_name[obj["id"]]
        pose = obj["primitive_poses"][0]
        np.testing.assert_allclose(o.pose[:3, 3], pose["position"])
        np.testing.assert_allclose(o.pose[:3, :3], Rotation.from_quat(pose["orientation"]).as_matrix(), atol=1e-12)
    can = by_name["Can1"]  # MoveIt's cylinder is (height, radius); ours (radius, length)
    assert can.type == "cylinder" and can.size == (0.03, 0.14)
    assert by_name["side_front"].type == "box" and by_name["side_front"].size == (0.04, 0.7, 0.6)


def test_ros_message_layout_object_pose_and_fixed_frames(tmp_path):
    """Mappings for vectors, numeric primitive types, an object pose composed with its primitive poses,
    a frame placed by fixed_frame_transforms."""
    turn = Rotation.from_euler("z", 90, degrees=True).as_quat()
    scene = {
        "robot_model_name": "fetch",
        "fixed_frame_transforms": [
            {
                "header": {"frame_id": "base_link"},
                "child_frame_id": "table",
                "transform": {
                    "translation": {"x": 1.0, "y": 0.0, "z": 0.5},
                    "rotation": dict(zip("xyzw", turn.tolist())),
                },
            }
        ],
        "world": {
            "collision_objects": [
                {
                    "id": "ball",
                    "header": {"frame_id": "table"},
                    "pose": {
                        "position": {"x": 0.1, "y": 0.0, "z": 0.0},
                        "orientation": {"x": 0, "y": 0, "z": 0, "w": 1},
                    },
                    "primitives": [{"type": 2, "dimensions": [0.05]}],
                    "primitive_poses": [{"position": [0.0, 0.2, 0.0], "orientation": [0, 0, 0, 1]}],
                },
                {"id": "gone", "operation": 1, "header": {"frame_id": "base_link"}},
            ]
        },
    }
    imported = read_planning_scene(write(tmp_path / "s.yaml", scene))
    (ball,) = imported.obstacles
    assert ball.type == "sphere" and ball.size == (0.05,)
    # table frame at (1, 0, 0.5) turned 90° about z: its (0.1, 0.2, 0) is base (1 - 0.2, 0.1, 0.5)
    np.testing.assert_allclose(ball.pose[:3, 3], [0.8, 0.1, 0.5], atol=1e-12)
    assert any("REMOVE" in n for n in imported.notes)


def test_mesh_is_one_clear_error_or_its_bounding_box(tmp_path):
    mesh = {
        "vertices": [[0, 0, 0], [0.2, 0, 0], [0, 0.1, 0], [0, 0, 0.4]],
        "triangles": [{"vertex_indices": [0, 1, 2]}],
    }
    scene = {
        "world": {
            "collision_objects": [
                {
                    "id": "mug",
                    "header": {"frame_id": "base_link"},
                    "meshes": [mesh],
                    "mesh_poses": [{"position": [1, 0, 0], "orientation": [0, 0, 0, 1]}],
                }
            ]
        }
    }
    path = write(tmp_path / "mesh.yaml", scene)
    with pytest.raises(MoveItError) as err:
        read_planning_scene(path)
    msg = str(err.value)
    assert "\n" not in msg and "mesh.yaml: world.collision_objects[0].meshes" in msg and "--mesh-boxes" in msg
    (box,) = read_planning_scene(path, mesh_boxes=True).obstacles
    assert box.type == "box" and np.allclose(box.size, (0.2, 0.1, 0.4))
    np.testing.assert_allclose(box.pose[:3, 3], [1.1, 0.05, 0.2])
    assert "bounding box" in read_planning_scene(path, mesh_boxes=True).notes[0]


@pytest.mark.parametrize(
    "change, where",
    [
        (lambda o: o["header"].update(frame_id="odom"), "header.frame_id: unknown frame 'odom'"),
        (lambda o: o["primitives"][0].update(dimensions=[1.0, 2.0]), "primitives[0].dimensions: expected 3 numbers"),
        (lambda o: o["primitives"][0].update(type="torus"), "primitives[0].type: unknown primitive type"),
        (lambda o: o["primitive_poses"][0].update(orientation=[0, 0, 0, 0]), "quaternion of zero length"),
    ],
)
def test_bad_scene_is_one_line_naming_the_field(tmp_path, change, where):
    data = yaml.safe_load(BOX_SCENE.read_text())
    change(data["world"]["collision_objects"][1])
    with pytest.raises(MoveItError) as err:
        read_planning_scene(write(tmp_path / "bad.yaml", data))
    assert where in str(err.value) and "world.collision_objects[1]" in str(err.value) and "\n" not in str(err.value)


def test_request_start_goal_group():
    req = read_motion_plan_request(BOX_REQUEST)
    raw = yaml.safe_load(BOX_REQUEST.read_text())
    assert req.group == "arm_with_torso" and len(req.goal) == 8
    assert req.goal["torso_lift_joint"] == next(
        c["position"] for c in raw["goal_constraints"][0]["joint_constraints"] if c["joint_name"] == "torso_lift_joint"
    )
    assert req.start["shoulder_pan_joint"] == 1.32 and req.start["head_tilt_joint"] == 0.0


def test_pose_goal_is_refused_in_one_line(tmp_path):
    data = yaml.safe_load(BOX_REQUEST.read_text())
    data["goal_constraints"] = [{"position_constraints": [{"link_name": "gripper_link"}]}]
    with pytest.raises(MoveItError, match="position_constraints.*joint goals only"):
        read_motion_plan_request(write(tmp_path / "r.yaml", data))


# --- import-scene ----------------------------------------------------------------------------------


def test_import_scene_writes_a_valid_scenario_with_the_request(tmp_path):
    from blind_cli.scenario import load_scenario
    from blind_cli.world.problems import load_robot, sample_problem

    out = tmp_path / "box5.yaml"
    proc = blind(
        "import-scene", str(BOX_SCENE), "--request", str(BOX_REQUEST), "--hidden", "side_back,Can1", "-o", str(out)
    )
    assert proc.returncode == 0, proc.stderr
    assert blind("validate", str(out)).returncode == 0
    sc = load_scenario(out)
    assert {o.name: o.sensed for o in sc.scene.objects} == {
        "Can1": False,
        "base": True,
        "side_back": False,
        "side_cap": True,
        "side_front": True,
        "side_left": True,
        "side_right": True,
    }
    assert sc.robot.name == "fetch" and sc.robot.planning_joints is None  # arm_with_torso is Fetch's default group
    assert sc.robot.fixed_joints == {
        "head_pan_joint": 0.0,
        "head_tilt_joint": 0.0,
        "l_gripper_finger_joint": 0.05,
        "r_gripper_finger_joint": 0.05,
    }
    req = read_motion_plan_request(BOX_REQUEST)
    robot = load_robot(sc)
    problem = sample_problem(sc, robot, 0)  # the camera still senses from the given start
    np.testing.assert_array_equal(problem.start, [req.start[j] for j in robot.joint_names])
    np.testing.assert_array_equal(problem.goal, [req.goal[j] for j in robot.joint_names])
    assert len(problem.planning.sensed.occupied) > 0
    # the imported poses are the scene's: the same obstacles as the reader gives
    from blind_cli.world.scene import nominal_scene

    for a, b in zip(nominal_scene(sc).obstacles, read_planning_scene(BOX_SCENE).obstacles):
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)


def test_import_scene_bad_input_is_one_line_exit_2(tmp_path):
    mesh = tmp_path / "mesh.yaml"
    write(
        mesh, {"world": {"collision_objects": [{"id": "m", "meshes": [{"vertices": [[0, 0, 0]]}], "mesh_poses": [{}]}]}}
    )
    for args in (
        ["import-scene", str(mesh), "-o", str(tmp_path / "o.yaml")],
        ["import-scene", str(BOX_SCENE), "-r", str(BOX_SCENE), "-o", str(tmp_path / "o.yaml")],
        ["import-scene", str(BOX_SCENE), "--hidden", "nope", "-o", str(tmp_path / "o.yaml")],
    ):
        proc = blind(*args)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert proc.stderr.strip().count("\n") == 0, proc.stderr


# --- the planner's map of the whole scene ---------------------------------------------------------


def test_full_map_holds_the_true_boxes_and_encloses_the_cylinders():
    from blind_cli.world.imported import full_map, planner_boxes

    obstacles = read_planning_scene(TABLE_SCENE).obstacles
    sensed = full_map(obstacles)
    boxes = planner_boxes(obstacles)
    np.testing.assert_array_equal(sensed.boxes.centers, boxes.centers)
    rng = np.random.default_rng(0)
    for i, o in enumerate(obstacles):
        pts = o.surface_points(200, rng)
        one = Boxes(boxes.centers[i : i + 1], boxes.rotations[i : i + 1], boxes.half[i : i + 1])
        local = one.to_local(pts)[:, 0]
        assert np.all(np.abs(local) <= one.half[0] + 1e-9), o.name  # every primitive inside its box
        if o.type == "box":
            np.testing.assert_allclose(boxes.half[i], np.array(o.size) / 2)
    # known everywhere on its grid; a cell is occupied iff its centre lies in a box
    assert sensed.n_known == sensed.grid.size and sensed.n_occupied > 0
    occ = sensed.occupied
    assert np.all((np.abs(boxes.to_local(occ)) <= boxes.half[None] + 1e-9).all(axis=2).any(axis=1))


# --- plan-benchmark --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def problems(tmp_path_factory):
    """The two fixtures and a third box problem whose goal is inside an added box."""
    from blind_cli.scenario import RobotSpec  # noqa: F401
    from blind_cli.world.problems import load_robot

    root = tmp_path_factory.mktemp("mbm")
    shutil.copytree(MBM / "box_fetch", root / "box_fetch")
    shutil.copytree(MBM / "table_pick_fetch", root / "table_pick_fetch")
    req = read_motion_plan_request(BOX_REQUEST)
    from blind_cli.scenario import load_scenario, resolve_scenario

    robot = load_robot(load_scenario(resolve_scenario("fetch_box")))
    gripper = robot.fk(np.array([req.goal[j] for j in robot.joint_names]))[:3, 3]
    scene = yaml.safe_load(BOX_SCENE.read_text())
    scene["world"]["collision_objects"].append(
        {
            "id": "block",
            "header": {"frame_id": "base_link"},
            "primitives": [{"type": "box", "dimensions": [0.1, 0.1, 0.1]}],
            "primitive_poses": [{"position": gripper.tolist(), "orientation": [0, 0, 0, 1]}],
        }
    )
    write(root / "box_fetch" / "scene0099.yaml", scene)
    shutil.copy(BOX_REQUEST, root / "box_fetch" / "request0099.yaml")
    return root


def test_plan_benchmark_rows_summary_resume_and_coal_recheck(problems, tmp_path):
    out = tmp_path / "bench"
    args = ["plan-benchmark", str(problems), "--planners", "trajopt,ompl", "--timeout", "3", "-j", "2", "-o", str(out)]
    proc = blind(*args)
    assert proc.returncode == 0, proc.stderr
    conn = sqlite3.connect(out / "results.sqlite")
    rows = {
        (s, p, n): (ok, reason)
        for s, p, n, ok, reason in conn.execute("SELECT problem_set, problem, planner, success, reason FROM plans")
    }
    assert len(rows) == 6
    assert rows[("box_fetch", "0099", "trajopt")] == (0, "goal invalid") == rows[("box_fetch", "0099", "ompl")]
    assert rows[("table_pick_fetch", "0006", "trajopt")][0] == 1  # converges in well under a second when idle
    # Planner Arena: one experiment per problem set, one run per plan, the status enum described
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 6
    assert {n for (n,) in conn.execute("SELECT name FROM experiments")} == {"box_fetch", "table_pick_fetch"}
    assert dict(conn.execute("SELECT value, description FROM enums WHERE name = 'status'"))[1] == "start invalid"
    summary = json.loads((out / "summary.json").read_text())
    table = {(s["problem_set"], s["planner"]): s for s in summary}
    assert table[("box_fetch", "trajopt")]["problems"] == 2
    assert table[("box_fetch", "trajopt")]["failures"].get("goal invalid") == 1
    assert (out / "summary.md").exists() and (out / "plans.csv").exists() and (out / "plan-benchmark.log").exists()

    # every success is free on the TRUE scene by the oracle's coal check (done again here)
    from blind_cli.benchmark.planning import find_problems, problem_scenario
    from blind_cli.contracts import PlanningProblem, Problem  # noqa: F401
    from blind_cli.critics.oracle import Oracle
    from blind_cli.world.imported import imported_problem
    from blind_cli.world.problems import load_robot

    files = {(p.problem_set, p.name): p for p in find_problems(problems)}
    for s, p, n, traj in conn.execute("SELECT problem_set, problem, planner, trajectory FROM plans WHERE success = 1"):
        sc = problem_scenario(files[(s, p)], n, {}, 21, 0.02)
        problem = imported_problem(sc, load_robot(sc))
        W = np.array(json.loads(traj))
        c = Oracle().clearances(problem, W)
        assert c.scene.min() >= 0 and c.self.min() >= 0
        np.testing.assert_allclose(W[[0, -1]], [problem.start, problem.goal], atol=1e-6)
    conn.close()

    again = blind(*args)  # resumes: nothing left to run
    assert again.returncode == 0 and "6 plans already in" in again.stdout and "0 to run" in again.stdout


def test_plan_benchmark_bad_options_are_one_line(problems, tmp_path):
    for extra in (
        ["--planners", "nope"],
        ["--set", "trajopt.bogus=1"],
        ["--set", "ompl.timeout=-1"],
        ["--sets", "kitchen"],
        ["--robot-urdf", str(tmp_path / "none.urdf")],
        ["--robot-srdf", str(MBM / "README.md")],  # without --robot-urdf
    ):
        proc = blind("plan-benchmark", str(problems), "-o", str(tmp_path / "x"), *extra)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, (extra, proc.stderr)
        assert proc.stderr.strip().count("\n") == 0, proc.stderr
    with pytest.raises(BlindError, match="no problems"):
        from blind_cli.benchmark.planning import find_problems

        find_problems(tmp_path)


def fetch_model_like_mbms(path: Path, grow: float) -> Path:
    """Our Fetch URDF as another model of the same robot, the way MotionBenchMaker's spherized Fetch
    differs: the head and fingers on fixed joints, the roll joints revolute within ±3.14159 (π
    rounded), every sphere ``grow`` m larger."""
    import re

    from blind_cli.robot import FETCH_DIR

    text = re.sub(
        r'<sphere radius="([0-9.]+)"/>',
        lambda m: f'<sphere radius="{float(m.group(1)) + grow:.4f}"/>',
        (FETCH_DIR / "fetch.urdf").read_text(),
    )
    for joint in ("head_pan_joint", "head_tilt_joint", "l_gripper_finger_joint", "r_gripper_finger_joint"):
        text = re.sub(rf'(<joint name="{joint}" type=")\w+(")', r"\1fixed\2", text)
    text = re.sub(r'type="continuous"', 'type="revolute"', text)
    text = re.sub(
        r'<limit effort="([0-9.]+)" velocity', r'<limit lower="-3.14159" upper="3.14159" effort="\1" velocity', text
    )
    path.write_text(text)
    return path


def test_plan_benchmark_plans_with_another_model_of_the_robot(tmp_path):
    """--robot-urdf/--robot-srdf: the problems' robot from other files (the scenario's robot section),
    the request's joints planned, the joints that URDF fixes left out of fixed_joints, the model in
    the resume key, and its own verdicts (a fatter Fetch collides where ours is free)."""
    from blind_cli.benchmark.planning import RobotFiles, find_problems, prepare, problem_scenario, run_plan
    from blind_cli.robot import FETCH_DIR
    from blind_cli.world.problems import load_robot

    fat = RobotFiles(str(fetch_model_like_mbms(tmp_path / "fat.urdf", 0.02)), str(FETCH_DIR / "fetch.srdf"))
    box = find_problems(MBM, ["box"])[0]
    ours, theirs = problem_scenario(box, "ompl", {}, 21, 0.02), problem_scenario(box, "ompl", {}, 21, 0.02, robot=fat)
    assert ours.robot.urdf is None and "head_pan_joint" in ours.robot.fixed_joints
    assert theirs.robot.urdf == fat.urdf and theirs.robot.fixed_joints == {}  # the URDF fixes them itself
    assert load_robot(theirs).joint_names == load_robot(ours).joint_names
    assert theirs.robot.end_effector_frame == "gripper_link"
    goal = dict(zip(theirs.robot.planning_joints, theirs.problems.goal.configuration))
    assert 3.14159 < read_motion_plan_request(BOX_REQUEST).goal["upperarm_roll_joint"] < 3.14159 + 1e-5  # π in MBM's
    assert goal["upperarm_roll_joint"] == 3.14159  # onto that URDF's limit (π rounded), not refused

    named = run_plan(box, "ompl", {"timeout": 0.01}, 21, 0.02, 0.01)
    other = run_plan(box, "ompl", {"timeout": 0.01}, 21, 0.02, 0.01, robot_files=fat)
    assert named["error"] is None and other["error"] is None
    assert min(named["start_clearance"], named["goal_clearance"]) >= 0 and named["reason"] != "start invalid"
    assert other["reason"] == "start invalid" and other["start_clearance"] < 0

    a = prepare(MBM, "ompl", tmp_path / "a", sets=["box"])
    b = prepare(MBM, "ompl", tmp_path / "b", sets=["box"], robot_urdf=Path(fat.urdf), robot_srdf=Path(fat.srdf))
    assert b.robot == fat and a.robot is None
    assert a.configs["ompl"] != b.configs["ompl"]  # the other model plans again, never resumes ours
