"""Your own robot and your own point cloud: plan, time, export.

The arm is examples/data/arm4.urdf (any URDF whose collision geometry is spheres, cylinders or
boxes; `blind spherize` fits spheres to meshes); the map is a recorded point cloud
(examples/data/wall.ply) and the position of the sensor that took it, so the free space between
them is known. The planner plans around what the cloud shows; the result is timed under the
URDF's velocity limits and written as a trajectory_msgs/JointTrajectory (JSON) and a CSV.

    python examples/own_robot_point_cloud.py [OUT_DIR]
"""

import sys
from pathlib import Path

import numpy as np

import blind

DATA = Path(__file__).resolve().parent / "data"


def main(out: Path) -> None:
    robot = blind.robot(
        DATA / "arm4.urdf", planning_joints=["base_yaw", "shoulder", "elbow", "wrist"], end_effector="tool"
    )
    cloud = blind.read_points(DATA / "wall.ply")
    sensed = blind.SensedMap.from_points(cloud, origin=[1.3, 0.0, 1.1], resolution=0.04)
    print(f"{robot}: {len(cloud)} points -> {sensed.n_occupied} occupied, {sensed.n_free} free cells")

    # from the wall's left to its right, the hand low in front of it: the arm has to lift over it
    start, goal = np.array([0.9, 0.9, 1.0, 0.6]), np.array([-0.9, 0.9, 1.0, 0.6])
    problem = blind.make_problem(robot, sensed, start, goal, waypoints=21, safe_distance=0.03)
    result = blind.plan(problem, "trajopt")
    print(
        f"plan: {result.status}, free on the sensed map: {result.valid_on_sensed_map}, "
        f"{result.timings['total'] * 1e3:.0f} ms"
    )

    timed = blind.time_trajectory(robot, result.waypoints, acceleration=2.0)
    out.mkdir(parents=True, exist_ok=True)
    timed.write(out / "arm4_trajectory.json")
    timed.write(out / "arm4_trajectory.csv")
    print(
        f"timed ({timed.path}): {timed.duration:.2f} s, {len(timed.time)} samples -> {out}/arm4_trajectory.json, .csv"
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/examples"))
