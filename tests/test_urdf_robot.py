"""Any URDF/SRDF robot from the scenario: the bundled robots that way, a new one, and every bad file as one line."""

import pickle
import subprocess
import sys

import numpy as np
import pytest
import yaml

from blind_cli.description import RobotDescription
from blind_cli.errors import BlindError
from blind_cli.robot import Robot, load_fetch, load_panda
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot

ARM_URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="upper">
    <collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.04" length="0.5"/></geometry></collision>
  </link>
  <link name="fore">
    <collision><origin xyz="0 0 0.2"/><geometry><box size="0.06 0.05 0.4"/></geometry></collision>
    <collision><origin xyz="0 0 0.4"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1.5" effort="10"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.5"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" velocity="2.0" effort="10"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="fore"/><child link="tool"/><origin xyz="0 0 0.45"/></joint>
</robot>
"""

ARM_SRDF = """<?xml version="1.0"?>
<robot name="two_link">
  <group name="arm"><chain base_link="base" tip_link="tool"/></group>
  <disable_collisions link1="base" link2="fore" reason="Never"/>
</robot>
"""


def scenario_with_robot(tmp_path, robot: dict, files: dict | None = None):
    for name, text in (files or {}).items():
        (tmp_path / name).write_text(text)
    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["robot"] = robot
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def same_robot(a: Robot, b: Robot, frames=()) -> bool:
    rng = np.random.default_rng(0)
    Q = np.array([b.random_configuration(rng) for _ in range(10)])
    return (
        a.joint_names == b.joint_names
        and a.ee_frame == b.ee_frame
        and a.camera_frame == b.camera_frame
        and np.array_equal(a.lower, b.lower)
        and np.array_equal(a.upper, b.upper)
        and np.array_equal(a.velocity_limits, b.velocity_limits)
        and np.array_equal(a.sphere_radii, b.sphere_radii)
        and np.array_equal(a.self_pairs, b.self_pairs)
        and np.allclose(a.sphere_centers(Q), b.sphere_centers(Q))
        and all(np.allclose(a.fk_many(Q, f), b.fk_many(Q, f)) for f in (None, a.camera_frame, *frames))
    )


def test_fetch_from_its_urdf_in_a_scenario_is_the_fetch_plugin(tmp_path, scenario):
    fixed = scenario.robot.fixed_joints
    path = scenario_with_robot(
        tmp_path,
        {
            "urdf": "package://blind_cli/robots/fetch/fetch.urdf",
            "srdf": "package://blind_cli/robots/fetch/fetch.srdf",
            "planning_joints": [
                "torso_lift_joint",
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "upperarm_roll_joint",
                "elbow_flex_joint",
                "forearm_roll_joint",
                "wrist_flex_joint",
                "wrist_roll_joint",
            ],
            "end_effector": "gripper_link",
            "camera": "head_camera_depth_frame",
            "fixed_joints": dict(fixed),
        },
    )
    assert same_robot(load_robot(load_scenario(path)), load_fetch(scenario.robot), ["head_camera_link"])


def _have_panda() -> bool:
    try:
        load_panda()
        return True
    except BlindError:
        return False


@pytest.mark.skipif(not _have_panda(), reason="example-robot-data wheel not installed")
def test_panda_box_robot_is_its_urdf_and_srdf_and_the_panda_plugin():
    sc = load_scenario(resolve_scenario("panda_box"))
    assert sc.robot.urdf.startswith("package://example-robot-data/")
    assert same_robot(load_robot(sc), load_panda())


def test_a_robot_the_project_never_saw(tmp_path):
    """Group from an SRDF chain, end effector at its tip, boxes and cylinders as spheres, limits from the URDF."""
    path = scenario_with_robot(
        tmp_path,
        {
            "urdf": "arm.urdf",
            "srdf": "arm.srdf",
            "group": "arm",
            "camera_mount": {"parent": "universe", "position": [1, 0, 1], "rpy": [0, 0.5, 3.14]},
        },
        {"arm.urdf": ARM_URDF, "arm.srdf": ARM_SRDF},
    )
    robot = load_robot(load_scenario(path))
    assert robot.name == "two_link" and robot.joint_names == ["shoulder", "elbow"] and robot.ee_frame == "tool"
    assert np.allclose(robot.velocity_limits, [1.5, 2.0]) and np.allclose(robot.upper, [2, 2.5])
    assert np.allclose(robot.fk([0.0, 0.0])[:3, 3], [0, 0, 1.05])
    assert np.allclose(robot.fk([0.0, 0.0], "camera_frame")[:3, 3], [1, 0, 1])
    # every corner of the forearm's box lies in one of its spheres
    q = np.array([0.3, -0.7])
    fore = np.array([link == "fore" for link in robot.sphere_links])
    centres = robot.sphere_centers(q)[0][fore]
    frame = robot.fk(q, "fore")
    corners = np.array([[x, y, z] for x in (-0.03, 0.03) for y in (-0.025, 0.025) for z in (0.0, 0.4)])
    world = corners @ frame[:3, :3].T + frame[:3, 3]
    gap = np.linalg.norm(world[:, None] - centres[None], axis=2) - robot.sphere_radii[fore][None]
    assert np.all(gap.min(axis=1) <= 1e-9)
    # base-fore is disabled by the SRDF, base-upper and upper-fore are adjacent: no self pairs left
    assert len(robot.self_pairs) == 0
    assert same_robot(pickle.loads(pickle.dumps(robot)), robot)


def blind(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blind_cli.cli", *args], capture_output=True, text=True, timeout=120)


MESH_URDF = ARM_URDF.replace(
    '<geometry><cylinder radius="0.04" length="0.5"/></geometry>',
    '<geometry><mesh filename="package://nowhere/upper.stl"/></geometry>',
)


@pytest.mark.parametrize(
    "robot, files, message",
    [
        (
            {"urdf": "arm.urdf", "group": "arm", "srdf": "arm.srdf"},
            {"arm.urdf": ARM_URDF[:300], "arm.srdf": ARM_SRDF},
            "does not parse as XML",
        ),
        (
            {"urdf": "arm.urdf", "group": "arm", "srdf": "arm.srdf"},
            {"arm.urdf": MESH_URDF, "arm.srdf": ARM_SRDF},
            "link 'upper' has mesh collision geometry",
        ),
        ({"urdf": "gone.urdf", "planning_joints": ["elbow"]}, {}, "gone.urdf not found"),
        ({"urdf": "package://nowhere/arm.urdf", "planning_joints": ["elbow"]}, {}, "no package 'nowhere'"),
        (
            {"urdf": "arm.urdf", "group": "legs", "srdf": "arm.srdf"},
            {"arm.urdf": ARM_URDF, "arm.srdf": ARM_SRDF},
            "no group 'legs'",
        ),
        ({"urdf": "arm.urdf", "planning_joints": ["wrist"]}, {"arm.urdf": ARM_URDF}, "no joint named 'wrist'"),
        ({"urdf": "arm.urdf"}, {"arm.urdf": ARM_URDF}, "say which joints are planned"),
    ],
)
def test_bad_robot_files_are_one_line_and_exit_2(tmp_path, robot, files, message):
    path = scenario_with_robot(tmp_path, robot, files)
    proc = blind("inspect", str(path), "-o", str(tmp_path))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr


def test_the_mesh_error_names_the_spherize_command(tmp_path):
    (tmp_path / "arm.urdf").write_text(MESH_URDF)
    with pytest.raises(BlindError, match=r"blind spherize .*arm.urdf -o OUT.urdf"):
        Robot(RobotDescription(urdf=str(tmp_path / "arm.urdf"), planning_joints=("shoulder", "elbow")))
