"""Writes wall.ply, the example's "recorded" point cloud: a depth camera at (1.3, 0, 1.1), looking
back at the arm, sees a 0.1 x 0.8 x 0.55 m wall standing 0.45 m in front of it (ours, made by
ray casting, like blind's simulated camera). Run: python examples/data/make_wall_cloud.py"""

from pathlib import Path

import numpy as np

from blind_cli.scenario import CameraSensor
from blind_cli.world.scene import Obstacle, pose_matrix
from blind_cli.world.sensor import depth_readings

ORIGIN = (1.3, 0.0, 1.1)


def main() -> None:
    wall = Obstacle("wall", "box", (0.1, 0.8, 0.55), pose_matrix((0.45, 0.0, 0.275)))
    camera = pose_matrix(ORIGIN, (0.0, 0.6, np.pi))  # turned to face -x, tilted down
    points = depth_readings(CameraSensor(width=120, height=90, fov_deg=70.0), camera, [wall]).astype("<f4")
    header = (
        f"ply\nformat binary_little_endian 1.0\ncomment sensor origin {ORIGIN}\nelement vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n"
    )
    path = Path(__file__).with_name("wall.ply")
    path.write_bytes(header.encode() + points.tobytes())
    print(f"wrote {path}: {len(points)} points")


if __name__ == "__main__":
    main()
