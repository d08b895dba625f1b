"""The partially sensed world: scene variation, the depth camera + OctoMap, seeded problems."""

from __future__ import annotations

import pickle
from dataclasses import fields, is_dataclass

import numpy as np
import octomap
import pytest
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.collision import Boxes, self_clearance
from blind_cli.errors import BlindError
from blind_cli.world.problems import sample_problem, scene_clearance, test_seeds, train_seeds
from blind_cli.world.scene import Obstacle, Scene, nominal_scene, pose_matrix, sample_scene
from blind_cli.world.sensor import SensedMap, merge_voxels, ray_cast, sense


@pytest.fixture(scope="module")
def problems(scenario, robot):
    return [sample_problem(scenario, robot, s) for s in test_seeds(scenario, 3)]


def wall(scene: Scene, name: str) -> Obstacle:
    return next(o for o in scene.obstacles if o.name == name)


# --- scene -------------------------------------------------------------------------------------


def test_same_seed_same_scene_and_variation_within_bounds(scenario):
    a = sample_scene(scenario, np.random.default_rng(7))
    b = sample_scene(scenario, np.random.default_rng(7))
    c = sample_scene(scenario, np.random.default_rng(8))
    assert a == b and a != c
    for seed in range(20):
        s = sample_scene(scenario, np.random.default_rng(seed))
        # the pivot (the box centre) moves by the sampled offset; the box turns about it
        pivot = np.append(scenario.variation.pivot, 1.0)
        moved = (s.transform @ pivot)[:3] - pivot[:3]
        assert -0.1 <= moved[0] <= 0.1 and -0.1 <= moved[1] <= 0.1 and moved[2] == pytest.approx(0.0)
        assert abs(np.rad2deg(s.yaw)) <= 15 + 1e-9
        # the whole box moves rigidly: every obstacle is the nominal one moved by Scene.transform
        for o, n in zip(s.obstacles, nominal_scene(scenario).obstacles):
            np.testing.assert_allclose(o.pose, s.transform @ n.pose, atol=1e-12)


def test_surface_points_lie_on_the_surfaces(scenario):
    rng = np.random.default_rng(0)
    obstacles = (
        Obstacle("b", "box", (0.2, 0.4, 0.6), pose_matrix([1, 0, 0], [0.3, 0.2, 0.1])),
        Obstacle("c", "cylinder", (0.1, 0.5), pose_matrix([0, 1, 0], [0.5, 0, 0])),
        Obstacle("s", "sphere", (0.15,), pose_matrix([0, 0, 1])),
    )
    scene = Scene(obstacles, np.eye(4))
    pts, owner = scene.surface_points(3000, rng)
    assert len(pts) == 3000
    for i, ob in enumerate(obstacles):
        p = pts[owner == i]
        assert ob.contains(p, margin=1e-9).all() and not ob.contains(p, margin=-1e-3).any()
    # spread by area
    area = np.array([o.area for o in obstacles])
    np.testing.assert_allclose(np.bincount(owner) / 3000, area / area.sum(), atol=0.04)


# --- sensor ------------------------------------------------------------------------------------


def test_ray_cast_boxes_cylinders_spheres():
    o = np.zeros(3)
    d = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [-1.0, 0, 0]])
    obs = [
        Obstacle("box", "box", (0.2, 0.2, 0.2), pose_matrix([2, 0, 0], [0, 0, 0.3])),
        Obstacle("cyl", "cylinder", (0.1, 0.4), pose_matrix([0, 1, 0])),  # axis z: hit on its side
        Obstacle("cap", "cylinder", (0.1, 0.4), pose_matrix([0, 0, 1])),  # axis z along the ray: its cap
        Obstacle("sph", "sphere", (0.25,), pose_matrix([-1, 0, 0])),
    ]
    t = ray_cast(o, d, obs)
    half_diag = 0.1 / np.cos(0.3)  # the box is yawed: the ray enters through a turned face
    np.testing.assert_allclose(t, [2 - half_diag, 0.9, 0.8, 0.75], atol=1e-12)
    assert np.isinf(ray_cast(o, [[0, 0, -1.0]], obs)).all()


def test_occupied_voxels_lie_on_the_front_wall_and_other_walls_are_unknown(problems):
    for p in problems:
        m, scene = p.planning.sensed, p.scene
        assert len(m.occupied) > 50
        front = wall(scene, "front_wall")
        assert front.contains(m.occupied, margin=m.resolution).all()  # every voxel is on the front wall
        rng = np.random.default_rng(0)
        for name in ("left_wall", "right_wall", "back_wall", "lid"):
            ob = wall(scene, name)
            pts = ob.surface_points(4000, rng)
            away = ~front.contains(pts, margin=2 * m.resolution)  # corners shared with the front wall aside
            assert not m.is_known(pts[away]).any(), name
        # and the front face was seen well
        face = front.surface_points(4000, rng)
        local = (face - front.pose[:3, 3]) @ front.pose[:3, :3]
        assert m.is_occupied(face[local[:, 0] < -front.size[0] / 2 + 1e-6]).mean() > 0.2


def test_unsensed_objects_are_invisible_and_do_not_occlude(scenario):
    camera = pose_matrix([0, 0, 1.0], [0, 0.5, 0])
    glass = Obstacle("glass", "box", (0.05, 2.0, 2.0), pose_matrix([0.6, 0, 0.5]), sensed=False)
    behind = Obstacle("wall", "box", (0.05, 2.0, 2.0), pose_matrix([1.2, 0, 0.5]), sensed=True)
    only_glass = sense(scenario, camera, Scene((glass,), np.eye(4)))
    assert len(only_glass.occupied) == 0 and len(only_glass.hits) == 0 and only_glass.n_known == 0
    assert not only_glass.is_known(glass.surface_points(200, np.random.default_rng(0))).any()
    both = sense(scenario, camera, Scene((glass, behind), np.eye(4)))
    assert len(both.occupied) > 0 and behind.contains(both.occupied, margin=both.resolution).all()
    assert not glass.contains(both.occupied).any()


def test_octomap_free_cells_match_the_tree_leaf_volumes(problems):
    """extractPointCloud expands pruned leaves: our free count equals the tree's free volume."""
    m = problems[0].planning.sensed
    tree = octomap.OcTree(m.resolution)
    for k, pose in enumerate(m.camera_poses):  # every view of the head scan, in order
        tree.insertPointCloud(np.ascontiguousarray(m.hits[m.hit_views == k]), pose[:3, 3].copy(), maxrange=-1.0)
    free_volume = occupied_volume = 0.0
    for leaf in tree.begin_leafs():
        v = (leaf.getSize() / m.resolution) ** 3
        if tree.isNodeOccupied(leaf):
            occupied_volume += v
        else:
            free_volume += v
    assert m.n_free == round(free_volume) and m.n_occupied == round(occupied_volume) == len(m.occupied)
    assert m.n_free > 100
    # the lookups agree with the tree's own search
    known = m.known_centres()
    for c in known[:: max(1, len(known) // 50)]:
        node = tree.search(c)
        assert node is not None and bool(tree.isNodeOccupied(node)) == bool(m.is_occupied(c[None])[0])
    assert not m.is_known(np.array([[5.0, 5.0, 5.0]]))[0]


def test_merged_boxes_cover_exactly_the_occupied_voxels(problems):
    for p in problems:
        m = p.planning.sensed
        b = m.boxes
        assert 0 < len(b) < len(m.occupied) / 4  # few boxes
        volume = np.prod(2 * b.half, axis=1).sum()
        assert volume == pytest.approx(len(m.occupied) * m.resolution**3)  # disjoint, no extra cells
        inside = np.all(np.abs(m.occupied[:, None, :] - b.centers[None]) < b.half[None], axis=2)
        assert np.all(inside.sum(axis=1) == 1)  # every voxel in exactly one box
        np.testing.assert_allclose(b.rotations, np.broadcast_to(np.eye(3), b.rotations.shape))


def test_merge_voxels_on_an_l_shape():
    cells = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [0, 2, 0]])
    boxes = merge_voxels(cells, 0.1)
    assert len(boxes) == 2
    assert np.prod(2 * boxes.half, axis=1).sum() == pytest.approx(5 * 0.001)


def test_sensed_map_pickles_and_holds_no_scene(problems):
    m = problems[0].planning.sensed
    back = pickle.loads(pickle.dumps(m))
    assert isinstance(back, SensedMap)
    np.testing.assert_array_equal(back.grid, m.grid)
    np.testing.assert_array_equal(back.boxes.centers, m.boxes.centers)

    def walk(obj, depth=0):
        assert not isinstance(obj, (Scene, Obstacle)), "the sensed map must not reach the true scene"
        if is_dataclass(obj) and depth < 4:
            for f in fields(obj):
                walk(getattr(obj, f.name), depth + 1)
        elif isinstance(obj, (list, tuple)):
            for x in obj:
                walk(x, depth + 1)
        else:
            assert isinstance(obj, (np.ndarray, float, int, np.floating, np.integer)), type(obj)

    walk(m)


# --- problems ----------------------------------------------------------------------------------


def test_same_seed_same_problem(scenario, robot, problems):
    again = sample_problem(scenario, robot, problems[0].planning.seed)
    a, b = problems[0], again
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.goal, b.goal)
    assert a.scene == b.scene
    for f in ("occupied", "grid", "grid_origin", "camera_pose", "hits"):
        np.testing.assert_array_equal(getattr(a.planning.sensed, f), getattr(b.planning.sensed, f))
    np.testing.assert_array_equal(a.planning.sensed.boxes.half, b.planning.sensed.boxes.half)
    assert not np.array_equal(problems[1].start, a.start)


def test_start_and_goal_are_free_and_in_their_regions(scenario, robot, problems):
    d_s = scenario.planner.safe_distance
    for p in problems:
        Q = np.stack([p.start, p.goal])
        assert np.all(scene_clearance(robot, Q, p.scene) >= d_s)
        assert np.all(self_clearance(robot, Q) >= 0)
        assert np.all((Q >= robot.lower - 1e-9) & (Q <= robot.upper + 1e-9))
        for q, region in ((p.start, scenario.problems.start), (p.goal, scenario.problems.goal)):
            ee = robot.fk(q)
            local = np.linalg.inv(p.scene.transform) @ ee  # regions move with the scene
            assert np.all(np.abs(local[:3, 3] - region.center) <= np.array(region.tolerance) + 2e-3)
        # the camera looked from the start configuration
        np.testing.assert_allclose(p.planning.sensed.camera_pose, robot.fk(p.start, robot.camera_frame))
        assert p.planning.waypoints == scenario.planner.waypoints
        assert p.planning.safe_distance == d_s


def test_the_straight_path_collides_with_the_true_box(robot, problems):
    from blind_cli.collision import path_is_free

    hits = 0
    for p in problems:
        Q = np.linspace(p.start, p.goal, 21)
        ok, _ = path_is_free(robot, Q, Boxes.from_obstacles(p.scene.obstacles), 0.0, 0.05, 0.02)
        hits += not ok
    assert hits >= 2  # usually: that is what makes the task hard


def test_seeds_are_disjoint(scenario):
    test, train = test_seeds(scenario, 100), train_seeds(scenario, 100)
    assert len(set(test)) == 100 and not set(test) & set(train)
    bad = scenario.model_copy(update={"seeds": scenario.seeds.model_copy(update={"train": 5, "test": 0})})
    with pytest.raises(BlindError):
        test_seeds(bad, 10)


def test_unreachable_region_is_one_clear_error(scenario, robot):
    far = scenario.problems.goal.model_copy(update={"center": (3.0, 0.0, 0.7)})
    bad = scenario.model_copy(update={"problems": scenario.problems.model_copy(update={"goal": far, "ik_attempts": 3})})
    with pytest.raises(
        BlindError, match=r"fetch_box\.yaml: problems\.goal: no collision-free IK solution in 3 attempts"
    ):
        sample_problem(bad, robot, 0)


def test_inspect_command_writes_the_picture(tmp_path):
    result = CliRunner().invoke(app, ["inspect", "fetch_box", "--seed", "1", "-o", str(tmp_path)], terminal_width=160)
    assert result.exit_code == 0, result.output
    assert "occupied voxels" in result.output and "surface seen" in result.output
    png = tmp_path / "inspect.png"
    assert png.exists() and png.stat().st_size > 20_000 and str(png) in result.output.replace("\n", "")


def test_a_scene_without_room_for_start_or_goal_is_drawn_again(scenario, robot):
    """The box moved up to 1 m away: many drawn scenes put the goal out of reach; those problems
    are drawn again from the same generator instead of failing, and stay a function of the seed."""
    far = scenario.model_copy(
        update={
            "variation": scenario.variation.model_copy(update={"x": (0.0, 1.0)}),
            "problems": scenario.problems.model_copy(update={"ik_attempts": 10}),
        }
    )
    first_shift = {s: sample_scene(far, np.random.default_rng(s)).transform[0, 3] for s in range(40)}
    seed = next(s for s, dx in first_shift.items() if dx > 0.9)  # the goal ~1.6 m from the base: no IK
    problem = sample_problem(far, robot, seed)
    assert problem.scene.transform[0, 3] < first_shift[seed]  # another draw of the scene
    again = sample_problem(far, robot, seed)
    assert np.array_equal(problem.planning.start, again.planning.start)
    assert np.array_equal(problem.scene.transform, again.scene.transform)


def test_a_region_no_scene_draw_reaches_is_one_error_naming_the_draws(scenario, robot):
    far = scenario.problems.goal.model_copy(update={"center": (3.0, 0.0, 0.7)})
    bad = scenario.model_copy(
        update={"problems": scenario.problems.model_copy(update={"goal": far, "ik_attempts": 2, "scene_draws": 3})}
    )
    with pytest.raises(
        BlindError,
        match=r"problems\.goal: no collision-free IK solution in 2 attempts .*; in every one "
        r"of 3 scene draws \(problems\.scene_draws\)$",
    ):
        sample_problem(bad, robot, 5)
