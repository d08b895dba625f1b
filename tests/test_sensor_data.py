"""Sensed maps from a user's own data: point clouds, depth images, OctoMap files, exact boxes."""

import subprocess
import sys

import numpy as np
import octomap
import pytest
import yaml

from blind_cli.collision import Boxes
from blind_cli.errors import BlindError
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.cloud_files import read_points
from blind_cli.world.problems import sample_problem
from blind_cli.world.scene import sample_scene
from blind_cli.world.sensor import BODY_TO_OPTICAL, SensedMap, camera_rays, depth_readings, ray_cast, scan_poses, sense


def same_map(a: SensedMap, b: SensedMap) -> bool:
    return (
        a.resolution == b.resolution
        and np.array_equal(a.grid_origin, b.grid_origin)
        and np.array_equal(a.grid, b.grid)
        and np.allclose(a.boxes.centers, b.boxes.centers)
        and np.allclose(a.boxes.half, b.boxes.half)
    )


@pytest.fixture(scope="module")
def view(scenario, robot):
    """fetch_box's problem 0: the scene, the camera pose at the start, and sense()'s map."""
    problem = sample_problem(scenario, robot, 0)
    pose = scan_poses(robot, problem.start, scenario.sensor)[0]
    return problem.scene, pose, sense(scenario, pose, problem.scene)


def test_a_point_cloud_rendered_from_the_simulated_camera_gives_sense_s_map(scenario, view):
    scene, pose, sensed = view
    points = depth_readings(scenario.sensor, pose, scene.sensed)
    assert len(points) > 1000
    from_cloud = SensedMap.from_points(points, pose[:3, 3], scenario.sensor.resolution)
    assert same_map(from_cloud, sensed)
    assert from_cloud.n_occupied > 50 and from_cloud.n_free > 500


def depth_image(sensor, pose, obstacles):
    """The simulated camera's depth image (H, W) along its optical axis (inf: no reading) and K."""
    dirs = camera_rays(sensor)
    t = ray_cast(pose[:3, 3], dirs @ pose[:3, :3].T, obstacles)
    depth = t * dirs[:, 0]
    depth[~((depth >= sensor.min_range) & (depth <= sensor.max_range))] = np.inf
    f = (sensor.width / 2) / np.tan(np.deg2rad(sensor.fov_deg) / 2)
    # camera_rays passes pixel centres u + 0.5 - W/2; K puts pixel centres at integer u
    K = (float(f), float(f), sensor.width / 2 - 0.5, sensor.height / 2 - 0.5)
    return depth.reshape(sensor.height, sensor.width), K


def test_a_depth_image_with_intrinsics_and_pose_gives_sense_s_map(scenario, view, tmp_path):
    scene, pose, sensed = view
    depth, K = depth_image(scenario.sensor, pose, scene.sensed)
    optical = pose @ BODY_TO_OPTICAL
    from_depth = SensedMap.from_depth(depth, K, optical, scenario.sensor.resolution)
    assert same_map(from_depth, sensed)
    assert np.allclose(from_depth.camera_pose, optical)
    # the same image as a 16-bit millimetre PNG (ROS 16UC1), through a scenario
    from PIL import Image

    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    Image.fromarray(mm).save(tmp_path / "depth.png")
    sc = _scenario_with(
        tmp_path,
        {
            "type": "depth",
            "file": "depth.png",
            "depth_scale": 0.001,
            "intrinsics": list(K),
            "camera_pose": optical.tolist(),
            "resolution": 0.04,
        },
    )
    from blind_cli.world.sensor import recorded_map

    png = recorded_map(sc)
    agree = np.mean(png.is_occupied(sensed.occupied))
    assert agree > 0.97  # millimetre rounding moves a few hits across a cell boundary


def write_ply(path, points, binary: bool):
    header = (
        f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\nproperty uchar intensity\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode())
        if binary:
            rec = np.zeros(len(points), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("i", "u1")])
            rec["x"], rec["y"], rec["z"] = points.T
            f.write(rec.tobytes())
        else:
            f.write("".join(f"{x} {y} {z} 7\n" for x, y, z in points).encode())


def write_pcd(path, points, binary: bool):
    header = (
        f"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
        f"WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\n"
        f"DATA {'binary' if binary else 'ascii'}\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode())
        if binary:
            f.write(np.column_stack([points, np.zeros(len(points))]).astype("<f4").tobytes())
        else:
            f.write("".join(f"{x} {y} {z} 0\n" for x, y, z in points).encode())


@pytest.mark.parametrize("kind", ["ply-ascii", "ply-binary", "pcd-ascii", "pcd-binary", "npy"])
def test_point_cloud_files_read_back(tmp_path, kind):
    points = np.random.default_rng(0).uniform(-1, 1, (50, 3)).astype(np.float32).astype(float)
    fmt, _, mode = kind.partition("-")
    path = tmp_path / f"cloud.{fmt}"
    if fmt == "ply":
        write_ply(path, points, mode == "binary")
    elif fmt == "pcd":
        write_pcd(path, points, mode == "binary")
    else:
        np.save(path, points)
    assert np.allclose(read_points(path), points, atol=1e-6)


def _scenario_with(tmp_path, sensor: dict, **changes):
    data = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    data["sensor"] = sensor
    data.update(changes)
    path = tmp_path / "recorded.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_scenario(path)


def test_a_scenario_plans_on_a_recorded_point_cloud(scenario, robot, view, tmp_path):
    """sensor: {type: pointcloud}: every problem's planner gets the cloud's map, file relative to the scenario."""
    scene, pose, sensed = view
    points = depth_readings(scenario.sensor, pose, scene.sensed)
    write_ply(tmp_path / "cloud.ply", points, binary=True)
    sc = _scenario_with(
        tmp_path, {"type": "pointcloud", "file": "cloud.ply", "origin": pose[:3, 3].tolist()}, variation={}
    )
    problem = sample_problem(sc, robot, 0)
    assert np.sum(problem.planning.sensed.is_occupied(sensed.occupied)) >= 0.99 * len(sensed.occupied)
    assert sample_problem(sc, robot, 1).planning.sensed is problem.planning.sensed  # read once


def test_octomap_files_round_trip(tmp_path, view):
    _, pose, sensed = view
    tree = octomap.OcTree(sensed.resolution)
    tree.insertPointCloud(np.ascontiguousarray(sensed.hits), pose[:3, 3].copy(), maxrange=-1.0)
    for name in ("map.bt", "map.ot"):
        ok = (
            tree.writeBinary(str(tmp_path / name).encode())
            if name.endswith(".bt")
            else tree.write(str(tmp_path / name).encode())
        )
        assert ok
        assert same_map(SensedMap.from_octree(tmp_path / name), sensed)


def test_from_boxes_is_fully_known_and_keeps_the_exact_boxes(scenario):
    scene = sample_scene(scenario, np.random.default_rng(0))
    boxes = Boxes.from_obstacles(scene.obstacles)
    m = SensedMap.from_boxes(boxes, 0.04)
    assert m.boxes is boxes
    inside = scene.obstacles[3].pose[:3, 3]  # the front wall's centre
    assert m.is_occupied(inside[None])[0] and m.is_free(np.array([[0.8, 0.0, 0.9]]))[0]
    assert m.n_known == m.grid.size  # nothing unknown


def test_bad_data_is_one_error_line(tmp_path):
    nan = np.ones((10, 3))
    nan[4, 1] = np.nan
    with pytest.raises(BlindError, match="1 of 10 points are NaN"):
        SensedMap.from_points(nan, np.zeros(3))
    skew = np.eye(4)
    skew[0, 1] = 0.3
    with pytest.raises(BlindError, match="not a rotation"):
        SensedMap.from_depth(np.ones((4, 4)), (2, 2, 2, 2), skew)
    (tmp_path / "junk.bt").write_text("junk")
    with pytest.raises(BlindError, match="not an OctoMap"):
        SensedMap.from_octree(tmp_path / "junk.bt")
    (tmp_path / "short.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 9\n"
        b"property float x\nproperty float y\nproperty float z\nend_header\n\0\0"
    )
    with pytest.raises(BlindError, match="truncated"):
        read_points(tmp_path / "short.ply")
    (tmp_path / "odd.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\n"
        "property float y\nproperty float z\nend_header\n1 2 3\n"
    )
    with pytest.raises(BlindError, match="PLY property 'x' has type 'float128'; expected one of char"):
        read_points(tmp_path / "odd.ply")  # was "cannot read the point cloud: 'float128'"
    (tmp_path / "nosize.pcd").write_text("FIELDS x y z\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n")
    with pytest.raises(BlindError, match="the PCD header has no SIZE line"):
        read_points(tmp_path / "nosize.pcd")  # was "cannot read the point cloud: 'SIZE'"


@pytest.mark.parametrize(
    "sensor, message",
    [
        ({"type": "pointcloud", "file": "nan.npy", "origin": [0, 0, 1]}, "points are NaN or infinite"),
        ({"type": "pointcloud", "file": "missing.ply", "origin": [0, 0, 1]}, "not found"),
        (
            {
                "type": "depth",
                "file": "d.npy",
                "intrinsics": [100, 100, 2, 2],
                "camera_pose": [[1, 0.2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
            },
            "sensor.camera_pose",
        ),
    ],
)
def test_bad_sensor_data_through_the_cli_is_one_line_and_exit_2(tmp_path, sensor, message):
    cloud = np.ones((5, 3))
    cloud[2] = np.nan
    np.save(tmp_path / "nan.npy", cloud)
    np.save(tmp_path / "d.npy", np.ones((4, 4)))
    _write = yaml.safe_load(resolve_scenario("fetch_box").read_text())
    _write["sensor"] = sensor
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(_write))
    proc = subprocess.run(
        [sys.executable, "-m", "blind_cli.cli", "inspect", str(tmp_path / "s.yaml"), "-o", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
