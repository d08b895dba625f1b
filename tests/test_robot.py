"""The robot model: kinematics against an independent chain, Jacobians against finite differences,
IK, the collision spheres, self-collision pairs, and (when the wheels are there) the real Fetch
meshes and the Panda."""

from __future__ import annotations

import importlib.util
import pickle
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from blind_cli import robot as robot_module
from blind_cli.errors import BlindError
from blind_cli.robot import FETCH_DIR, FETCH_TUCK, load_fetch, load_panda
from blind_cli.scenario import RobotSpec

SCENARIO_FIXED = {
    "head_pan_joint": 0.0,
    "head_tilt_joint": 0.75,
    "l_gripper_finger_joint": 0.05,
    "r_gripper_finger_joint": 0.05,
}

# The fetch_ros joint table (docs/fetch.md), written out again here so the test does not trust
# our URDF: (origin xyz in the parent, axis, kind) with kind R(evolute), P(rismatic), F(ixed).
ARM = [
    ((-0.086875, 0, 0.37743), (0, 0, 1), "P"),  # torso_lift_joint
    ((0.119525, 0, 0.34858), (0, 0, 1), "R"),  # shoulder_pan_joint
    ((0.117, 0, 0.06), (0, 1, 0), "R"),  # shoulder_lift_joint
    ((0.219, 0, 0), (1, 0, 0), "R"),  # upperarm_roll_joint
    ((0.133, 0, 0), (0, 1, 0), "R"),  # elbow_flex_joint
    ((0.197, 0, 0), (1, 0, 0), "R"),  # forearm_roll_joint
    ((0.1245, 0, 0), (0, 1, 0), "R"),  # wrist_flex_joint
    ((0.1385, 0, 0), (1, 0, 0), "R"),  # wrist_roll_joint
    ((0.16645, 0, 0), None, "F"),  # gripper_axis -> gripper_link
]
HEAD = [
    ((-0.086875, 0, 0.37743), (0, 0, 1), "P"),  # torso_lift_joint
    ((0.053125, 0, 0.603001), (0, 0, 1), "R"),  # head_pan_joint
    ((0.14253, 0, 0.057999), (0, 1, 0), "R"),  # head_tilt_joint
    ((0.055, 0, 0.0225), None, "F"),  # head_camera_joint
    ((0, 0.045, 0), None, "F"),  # the depth frame, 4.5 cm to the left
]


def chain(table, values) -> np.ndarray:
    """Plain product of homogeneous transforms: translate to the joint, then move along/about its axis."""
    T = np.eye(4)
    values = iter(values)
    for xyz, axis, kind in table:
        step = np.eye(4)
        step[:3, 3] = xyz
        T = T @ step
        if kind == "F":
            continue
        a, v = np.array(axis, dtype=float), next(values)
        move = np.eye(4)
        if kind == "P":
            move[:3, 3] = a * v
        else:  # Rodrigues
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            move[:3, :3] = np.eye(3) + np.sin(v) * K + (1 - np.cos(v)) * K @ K
        T = T @ move
    return T


@pytest.fixture(scope="module")
def fetch():
    return load_fetch(RobotSpec(name="fetch", fixed_joints=SCENARIO_FIXED))


@pytest.fixture(scope="module")
def configs(fetch):
    rng = np.random.default_rng(7)
    return np.vstack([np.zeros(fetch.dof), FETCH_TUCK, [fetch.random_configuration(rng) for _ in range(8)]])


def test_fetch_model_shape(fetch):
    assert fetch.name == "fetch" and fetch.dof == 8
    assert fetch.joint_names[0] == "torso_lift_joint" and fetch.joint_names[-1] == "wrist_roll_joint"
    assert fetch.ee_frame == "gripper_link" and fetch.camera_frame == "head_camera_depth_frame"
    assert fetch.model.nv == 8  # head and fingers are locked
    continuous = [fetch.joint_names.index(j) for j in ("upperarm_roll_joint", "forearm_roll_joint", "wrist_roll_joint")]
    assert np.allclose(fetch.lower[continuous], -np.pi) and np.allclose(fetch.upper[continuous], np.pi)
    assert fetch.lower[0] == 0.0 and fetch.upper[0] == pytest.approx(0.38615)
    S = len(fetch.sphere_radii)
    assert 40 <= S <= 80 and len(fetch.sphere_links) == S and (fetch.sphere_radii > 0).all()
    assert fetch.geometry.ngeoms == S
    assert all(isinstance(g.geometry, coal.Sphere) for g in fetch.geometry.geometryObjects)
    assert np.allclose([g.geometry.radius for g in fetch.geometry.geometryObjects], fetch.sphere_radii)
    for link in (
        "base_link",
        "torso_lift_link",
        "head_pan_link",
        "head_tilt_link",
        "gripper_link",
        "l_gripper_finger_link",
        "r_gripper_finger_link",
        "upperarm_roll_link",
    ):
        assert link in fetch.sphere_links


def test_fk_matches_an_independent_chain(fetch, configs):
    head = [SCENARIO_FIXED["head_pan_joint"], SCENARIO_FIXED["head_tilt_joint"]]
    for q in configs:
        assert np.allclose(fetch.fk(q), chain(ARM, q), atol=1e-9)
        assert np.allclose(fetch.fk(q, fetch.camera_frame), chain(HEAD, [q[0], *head]), atol=1e-9)
    assert np.allclose(fetch.fk_many(configs), [chain(ARM, q) for q in configs], atol=1e-9)


def test_camera_frame_where_the_notes_put_it():
    level = load_fetch()  # head level by default
    q = np.zeros(level.dof)
    q[0] = 0.1
    pose = level.fk(q, level.camera_frame)
    assert np.allclose(pose[:3, 3], [0.164, 0.045, 1.161], atol=1e-3)
    assert np.allclose(pose[:3, :3], np.eye(3))  # x forward, y left, z up


def test_continuous_joints_wrap(fetch):
    q = FETCH_TUCK.copy()
    q2 = q.copy()
    q2[3] += 2 * np.pi
    assert np.allclose(fetch.fk(q), fetch.fk(q2))


def test_jacobian_matches_finite_differences(fetch, configs):
    eps = 1e-6
    for frame in (None, fetch.camera_frame, "wrist_flex_link"):
        for q in configs[:5]:
            J = fetch.jacobian(q, frame)
            assert J.shape == (6, fetch.dof)
            fd = np.empty_like(J)
            for k in range(fetch.dof):
                dq = np.zeros(fetch.dof)
                dq[k] = eps
                Tp, Tm = fetch.fk(q + dq, frame), fetch.fk(q - dq, frame)
                fd[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
                fd[3:, k] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * eps)  # world-frame angular velocity
            assert np.allclose(J, fd, atol=1e-6)


def test_ik_reaches_reachable_targets(fetch):
    rng = np.random.default_rng(3)
    for _ in range(8):
        target = fetch.fk(fetch.random_configuration(rng))
        q = fetch.ik(target, rng)
        assert q is not None
        assert ((q >= fetch.lower - 1e-12) & (q <= fetch.upper + 1e-12)).all()
        reached = fetch.fk(q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) <= 1e-3
        assert np.linalg.norm(pin.log3(reached[:3, :3].T @ target[:3, :3])) <= 1e-2


def test_ik_position_only_and_seeded(fetch):
    rng = np.random.default_rng(4)
    q_true = fetch.random_configuration(rng)
    target = fetch.fk(q_true)
    assert np.allclose(fetch.ik(target, rng, seed_q=q_true), q_true)  # already there: no step taken
    target[:3, :3] = np.eye(3)  # orientation ignored below
    q = fetch.ik(target, rng, position_only=True)
    assert q is not None and np.linalg.norm(fetch.fk(q)[:3, 3] - target[:3, 3]) <= 1e-3


def test_ik_is_deterministic_and_fails_cleanly(fetch):
    target = fetch.fk(FETCH_TUCK + 0.3)
    a = fetch.ik(target, np.random.default_rng(11))
    b = fetch.ik(target, np.random.default_rng(11))
    assert a is not None and np.array_equal(a, b)
    far = np.eye(4)
    far[:3, 3] = [3.0, 0.0, 1.0]  # 3 m away: out of reach
    assert fetch.ik(far, np.random.default_rng(0), attempts=3) is None


def test_sphere_jacobians_match_finite_differences(fetch, configs):
    c, J = fetch.sphere_centers_and_jacobians(configs)
    S = len(fetch.sphere_radii)
    assert c.shape == (len(configs), S, 3) and J.shape == (len(configs), S, 3, fetch.dof)
    assert np.allclose(c, fetch.sphere_centers(configs))
    eps = 1e-6
    for n, q in enumerate(configs[:4]):
        fd = np.stack(
            [
                (fetch.sphere_centers(q + eps * e)[0] - fetch.sphere_centers(q - eps * e)[0]) / (2 * eps)
                for e in np.eye(fetch.dof)
            ],
            axis=-1,
        )
        assert np.allclose(J[n], fd, atol=1e-7)
    base = [s for s, link in enumerate(fetch.sphere_links) if link == "base_link"]
    assert np.allclose(J[:, base], 0.0)  # nothing moves the base


def test_sphere_centers_follow_their_links(fetch, configs):
    """Each sphere keeps its place in its link's frame, whatever the configuration."""
    links = sorted(set(fetch.sphere_links))
    local = []
    for q in configs[:3]:
        c = fetch.sphere_centers(q)[0]
        per = []
        for link in links:
            T = fetch.fk(q, link)
            idx = [s for s, name in enumerate(fetch.sphere_links) if name == link]
            per.append((c[idx] - T[:3, 3]) @ T[:3, :3])
        local.append(np.vstack(per))
    assert np.allclose(local[0], local[1]) and np.allclose(local[0], local[2])


def _adjacent(urdf: Path) -> set[frozenset[str]]:
    root = ET.parse(urdf).getroot()
    return {frozenset((j.find("parent").get("link"), j.find("child").get("link"))) for j in root.iter("joint")}


def test_self_pairs_exclude_adjacent_and_same_links(fetch):
    adjacent = _adjacent(FETCH_DIR / "fetch.urdf")
    pairs = {frozenset((fetch.sphere_links[i], fetch.sphere_links[j])) for i, j in fetch.self_pairs}
    assert all(len(p) == 2 for p in pairs)  # never two spheres of one link
    assert not pairs & adjacent
    assert (fetch.self_pairs[:, 0] < fetch.self_pairs[:, 1]).all()
    # the arm can hit the torso, the base and the head: those pairs are checked
    for a, b in (
        ("torso_lift_link", "gripper_link"),
        ("base_link", "wrist_flex_link"),
        ("head_pan_link", "forearm_roll_link"),
    ):
        assert frozenset((a, b)) in pairs
    assert frozenset(("shoulder_pan_link", "shoulder_lift_link")) not in pairs


def test_self_collision(fetch):
    assert not fetch.in_self_collision(FETCH_TUCK)
    assert fetch.self_distances(FETCH_TUCK).shape == (1, len(fetch.self_pairs))
    down = np.zeros(fetch.dof)
    down[2] = 1.518  # shoulder lift: the straight arm points down into the base
    assert fetch.in_self_collision(down)
    assert not fetch.in_self_collision(np.zeros(fetch.dof))  # arm straight out
    d = fetch.self_distances(np.zeros(fetch.dof))[0].min()
    assert fetch.in_self_collision(np.zeros(fetch.dof), margin=d + 1e-6)


def test_bad_specs_are_one_line_errors():
    with pytest.raises(BlindError, match="fixed_joints: no joint named 'neck'"):
        load_fetch(RobotSpec(fixed_joints={"neck": 0.0}))
    with pytest.raises(BlindError, match="planning_joints: no joint named 'elbow'"):
        load_fetch(RobotSpec(planning_joints=["elbow"]))
    with pytest.raises(BlindError, match=r"head_tilt_joint = 2 is outside its limits \[-0.76, 1.45\]"):
        load_fetch(RobotSpec(fixed_joints={"head_tilt_joint": 2.0}))
    with pytest.raises(BlindError, match="is also a planning joint"):
        load_fetch(RobotSpec(fixed_joints={"torso_lift_joint": 0.1}))
    with pytest.raises(BlindError, match="camera_frame: 'eye' is not a frame"):
        load_fetch(RobotSpec(camera_frame="eye"))
    with pytest.raises(BlindError, match="no frame named 'nose'"):
        load_fetch().fk(np.zeros(8), "nose")


def test_planning_joints_subset_and_order():
    arm = [
        "wrist_roll_joint",
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "upperarm_roll_joint",
        "elbow_flex_joint",
        "forearm_roll_joint",
        "wrist_flex_joint",
    ]
    robot = load_fetch(RobotSpec(planning_joints=arm, fixed_joints={"torso_lift_joint": 0.2}))
    assert robot.dof == 7 and robot.joint_names == arm
    q = np.array([0.3, 0.1, -0.2, 0.4, 0.5, -0.6, 0.7])
    ordered = [0.2, 0.1, -0.2, 0.4, 0.5, -0.6, 0.7, 0.3]  # torso, then the table's order
    assert np.allclose(robot.fk(q), chain(ARM, ordered), atol=1e-9)
    _, J = robot.sphere_centers_and_jacobians(q)
    e = np.eye(7)[0] * 1e-6
    fd = (robot.sphere_centers(q + e)[0] - robot.sphere_centers(q - e)[0]) / 2e-6
    assert np.allclose(J[0, :, :, 0], fd, atol=1e-7)


def test_robot_pickles_as_its_spec(fetch):
    copy = pickle.loads(pickle.dumps(fetch))
    assert copy.joint_names == fetch.joint_names and copy.spec == fetch.spec
    assert np.allclose(copy.fk(FETCH_TUCK), fetch.fk(FETCH_TUCK))
    assert np.array_equal(copy.self_pairs, fetch.self_pairs)


# ----- against the real Fetch meshes (rtb-data wheel, CC BY-NC-SA: never committed) ------------


def _rtb_fetch() -> Path | None:
    spec = importlib.util.find_spec("rtbdata")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(spec.submodule_search_locations[0]) / "xacro" / "fetch_description"


RTB = _rtb_fetch()
needs_rtb = pytest.mark.skipif(RTB is None, reason="rtb-data wheel (the Fetch meshes) not installed")


def _collision_meshes(urdf: Path) -> dict[str, tuple[Path, pin.SE3]]:
    """link -> (mesh file, origin of its <collision> element) from a fetch_ros URDF."""
    out = {}
    for link in ET.parse(urdf).getroot().iter("link"):
        col = link.find("collision")
        if col is None or col.find("geometry/mesh") is None:
            continue
        origin = col.find("origin")
        xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
        name = col.find("geometry/mesh").get("filename").split("/")[-1]
        out[link.get("name")] = (RTB / "meshes" / name, pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)))
    return out


@needs_rtb
def test_spheres_enclose_the_real_meshes(fetch):
    meshes = {
        **_collision_meshes(RTB / "robots" / "fetch.urdf"),
        **_collision_meshes(RTB / "robots" / "fetch_camera.urdf"),
    }
    q = FETCH_TUCK
    centers = fetch.sphere_centers(q)[0]
    loader = coal.MeshLoader()
    checked = 0
    for link in sorted(set(fetch.sphere_links)):
        path, origin = meshes[link]
        vertices = np.array(loader.load(str(path)).vertices())
        world = pin.SE3(fetch.fk(q, link)) * origin
        v = vertices @ world.rotation.T + world.translation
        idx = [s for s, name in enumerate(fetch.sphere_links) if name == link]
        inside = (np.linalg.norm(v[:, None] - centers[idx][None], axis=-1) <= fetch.sphere_radii[idx] + 1e-6).any(
            axis=1
        )
        assert inside.mean() >= 0.99, f"{link}: {100 * inside.mean():.1f} % of its mesh vertices inside its spheres"
        checked += 1
    assert checked == 15


@needs_rtb
def test_fk_matches_the_fetch_ros_urdf(fetch, configs):
    arm = pin.buildModelFromUrdf(str(RTB / "robots" / "fetch.urdf"))
    head = pin.buildModelFromUrdf(str(RTB / "robots" / "fetch_camera.urdf"))
    for q in configs:
        qa = pin.neutral(arm)
        for name, v in zip(fetch.joint_names, q):
            j = arm.joints[arm.getJointId(name)]
            qa[j.idx_q : j.idx_q + j.nq] = [np.cos(v), np.sin(v)] if j.nq == 2 else [v]
        data = arm.createData()
        pin.framesForwardKinematics(arm, data, qa)
        for link in ("gripper_link", "wrist_flex_link", "r_gripper_finger_link", "torso_fixed_link"):
            theirs = data.oMf[arm.getFrameId(link)].homogeneous
            ours = fetch.fk(q, link)
            if link.endswith("finger_link"):  # theirs is welded shut, ours open by 5 cm along +y
                ours[:3, 3] -= ours[:3, 1] * SCENARIO_FIXED["r_gripper_finger_joint"]
            assert np.allclose(ours[:3, 3], theirs[:3, 3], atol=1e-3) and np.allclose(
                ours[:3, :3], theirs[:3, :3], atol=1e-3
            )
        qh = pin.neutral(head)
        qh[head.joints[head.getJointId("torso_lift_joint")].idx_q] = q[0]
        qh[head.joints[head.getJointId("head_tilt_joint")].idx_q] = SCENARIO_FIXED["head_tilt_joint"]
        hdata = head.createData()
        pin.framesForwardKinematics(head, hdata, qh)
        assert np.allclose(
            fetch.fk(q, "head_camera_link"), hdata.oMf[head.getFrameId("head_camera_link")].homogeneous, atol=1e-3
        )


# ----- Panda (example-robot-data wheel) ----------------------------------------------------------


def _have_panda() -> bool:
    try:
        robot_module.panda_files()
        return True
    except BlindError:
        return False


@pytest.mark.skipif(not _have_panda(), reason="example-robot-data wheel not installed")
def test_panda():
    panda = load_panda()
    assert panda.dof == 7 and panda.ee_frame == "panda_hand_tcp" and panda.camera_frame == "camera_frame"
    assert all(isinstance(g.geometry, coal.Sphere) for g in panda.geometry.geometryObjects)
    camera = panda.fk(np.zeros(7), panda.camera_frame)
    assert np.allclose(camera[:3, 3], [0, 0, 1.2]) and camera[2, 0] < 0  # looking forward and down
    ready = np.array([0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398])
    assert not panda.in_self_collision(ready)
    rng = np.random.default_rng(0)
    target = panda.fk(panda.random_configuration(rng))
    q = panda.ik(target, rng)
    assert q is not None and np.linalg.norm(panda.fk(q)[:3, 3] - target[:3, 3]) <= 1e-3
    c, J = panda.sphere_centers_and_jacobians(ready)
    e = np.eye(7)[3] * 1e-6
    assert np.allclose(
        J[0, :, :, 3], (panda.sphere_centers(ready + e)[0] - panda.sphere_centers(ready - e)[0]) / 2e-6, atol=1e-7
    )
    # the chains of spheres enclose the capsules of the URDF
    urdf, _ = robot_module.panda_files()
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.COLLISION)
    data, gdata = model.createData(), pin.GeometryData(geom)
    q_full = pin.neutral(model)
    q_full[:7] = ready
    q_full[7:] = 0.04
    pin.updateGeometryPlacements(model, data, geom, gdata, q_full)
    u = np.random.default_rng(1).uniform(-1, 1, (200, 2))
    for g, placement in zip(geom.geometryObjects, gdata.oMg):
        if isinstance(g.geometry, coal.Cylinder):
            angle, z = np.pi * u[:, 0], g.geometry.halfLength * u[:, 1]
            r = g.geometry.radius
            local = np.stack([r * np.cos(angle), r * np.sin(angle), z], axis=1)
            points = local @ placement.rotation.T + placement.translation
            link = model.frames[g.parentFrame].name
            idx = [s for s, name in enumerate(panda.sphere_links) if name == link]
            d = np.linalg.norm(points[:, None] - c[0, idx][None], axis=-1) - panda.sphere_radii[idx]
            assert (d.min(axis=1) <= 1e-9).all(), link


def test_panda_without_the_wheel_says_what_to_install(monkeypatch):
    def missing(name):
        raise robot_module.PackageNotFoundError(name)

    monkeypatch.setattr(robot_module, "distribution", missing)
    with pytest.raises(BlindError, match=r"needs the example-robot-data wheel: pip install 'blind\[panda\]'"):
        load_panda()


def test_fetch_twins_share_the_end_effector_pose_and_lie_in_the_limits():
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot

    robot = load_robot(load_scenario(resolve_scenario("fetch_box")))
    names = robot.joint_names
    # upper-arm roll / elbow flex / forearm roll and forearm roll / wrist flex / wrist roll
    assert [tuple(names[i] for i in t) for t in robot.wrist_flips] == [
        ("upperarm_roll_joint", "elbow_flex_joint", "forearm_roll_joint"),
        ("forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint"),
    ]
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = robot.random_configuration(rng)
        twins = robot.equivalent_configurations(q)
        assert np.array_equal(twins[0], q) and len(twins) == 4
        assert np.all(twins >= robot.lower - 1e-9) and np.all(twins <= robot.upper + 1e-9)
        F = robot.fk_many(twins)
        assert np.abs(F - F[0]).max() < 1e-9
        assert np.abs(twins[1:] - q).max(axis=1).min() > 1.0  # genuinely other configurations
