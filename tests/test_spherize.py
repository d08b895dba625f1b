"""``blind spherize``: spheres fitted to real meshes (example-robot-data's UR5, the panda extra)
enclose every vertex, stick out no further than asked, and make a URDF the planner loads; bad
input is one line and exit 2."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import numpy as np
import pytest

from blind_cli import spherize
from blind_cli.description import RobotDescription
from blind_cli.errors import BlindError
from blind_cli.robot import Robot


def _ur_meshes() -> Path | None:
    try:
        share = Path(distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data"))
    except PackageNotFoundError:
        return None
    folder = share / "robots" / "ur_description" / "meshes" / "ur5" / "collision"
    return folder if folder.is_dir() else None


UR = _ur_meshes()
needs_ur = pytest.mark.skipif(UR is None, reason="example-robot-data (the panda extra: UR5 meshes) not installed")

# two links of the UR5 (its own meshes and joint), the wrist's mesh scaled and turned by its <origin>
TWO_LINKS = """<?xml version="1.0"?>
<robot name="wrist">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.02"/></geometry></collision></link>
  <link name="wrist_3_link">
    <collision><origin xyz="0 0.01 0" rpy="0.3 0 0"/><geometry><mesh filename="{mesh}" scale="1.2 1.2 1.2"/></geometry></collision>
  </link>
  <joint name="wrist_3_joint" type="revolute"><parent link="base"/><child link="wrist_3_link"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="3" effort="10"/></joint>
</robot>
"""


def blind(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blind_cli.cli", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def wrist(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wrist")
    (folder / "arm.urdf").write_text(TWO_LINKS.format(mesh=UR / "wrist3.stl"))
    return folder / "arm.urdf"


@needs_ur
def test_the_spheres_hold_every_vertex_and_stick_out_at_most_the_tolerance(wrist):
    meshes = spherize.link_meshes(wrist)
    assert list(meshes) == ["wrist_3_link"]  # the box link is not a mesh: left alone
    mesh = meshes["wrist_3_link"][0]
    raw = spherize.load_mesh(UR / "wrist3.stl", "test")
    assert np.isclose(mesh.volume, raw.volume * 1.2**3)  # scale applied (origin: a rigid motion)
    options = spherize.Options(max_spheres=60, tolerance=0.01, samples=800, medial=500)
    fit = spherize.fit_link("wrist_3_link", meshes["wrist_3_link"], options)
    assert 1 < len(fit.radii) <= 60 and fit.tolerance == pytest.approx(0.01)
    c = spherize.coverage(meshes["wrist_3_link"], fit.centers, fit.radii)
    assert c.enclosed == 1.0
    assert c.protrusion.max() <= 0.01 + 2e-3  # the bound, up to rounding and the surface between samples
    few = spherize.fit_link(
        "wrist_3_link",
        meshes["wrist_3_link"],
        spherize.Options(max_spheres=3, tolerance=0.001, samples=800, medial=500),
    )
    assert len(few.radii) <= 3 and few.tolerance > 0.01  # capped: the tolerance grew instead
    assert spherize.coverage(meshes["wrist_3_link"], few.centers, few.radii).enclosed == 1.0


@needs_ur
def test_the_command_makes_a_urdf_the_planner_loads(wrist, tmp_path):
    with pytest.raises(BlindError, match="blind spherize"):  # what the planner says of the mesh URDF
        Robot(RobotDescription(urdf=str(wrist), planning_joints=("wrist_3_joint",)))
    out = tmp_path / "out" / "arm_spheres.urdf"
    proc = blind("spherize", str(wrist), "-o", str(out), "--max-spheres", "6", "--samples", "500")
    assert proc.returncode == 0, proc.stderr
    assert "wrist_3_link" in proc.stdout and f"{out}:" in proc.stdout
    robot = Robot(RobotDescription(urdf=str(out), planning_joints=("wrist_3_joint",)))
    links = robot.sphere_links
    assert 1 < links.count("wrist_3_link") <= 6 and links.count("base") == 25  # the box kept: a 5 x 5 grid (robot.py)
    assert "<mesh" not in out.read_text().split("wrist_3_link", 1)[1].split("</link>", 1)[0]


@pytest.mark.parametrize(
    "urdf, message",
    [
        (
            '<robot name="a"><link name="l"><collision><geometry><mesh filename="gone.stl"/></geometry></collision></link></robot>',
            "mesh file not found",
        ),
        ('<robot name="a"><link name="l"', "does not parse as XML"),
        (
            '<robot name="a"><link name="l"><collision><geometry><box size="1 1 1"/></geometry></collision></link></robot>',
            "no link has mesh collision geometry",
        ),
        (
            '<robot name="a"><link name="l"><collision><geometry><mesh filename="bad.stl"/></geometry></collision></link></robot>',
            "bad.stl",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, urdf, message):
    (tmp_path / "a.urdf").write_text(urdf)
    (tmp_path / "bad.stl").write_text("solid nothing\nendsolid nothing\n")
    proc = blind("spherize", str(tmp_path / "a.urdf"), "-o", str(tmp_path / "out.urdf"))
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert not (tmp_path / "out.urdf").exists()
