"""Fetch sphere models measured the same way: how they cover the real meshes, and MotionBenchMaker's
box problems they call valid.

    python benchmarks/fetch_mbm.py --dest data/mbm --spherized     # MBM problems + VAMP's spherized Fetch
    python benchmarks/compare_fetch_spheres.py --mbm data/mbm [URDF ...]

Default models: ours (``blind_cli/robots/fetch/fetch.urdf``) and MotionBenchMaker's spherized Fetch
(``data/mbm/fetch_spherized.urdf``, as VAMP ships it). Needs the meshes extra (rtb-data: the real
Fetch collision meshes, CC BY-NC-SA, read from the wheel, never committed).

Per model, with the arm at the tuck pose (every body rigid, so the pose does not matter):

- enclosed: the share of mesh vertices inside a sphere of the same rigid body (the head and the
  torso are one body when the head is fixed, as the fingers are one with the gripper);
- protrusion (median, p95, max over spheres): how far each sphere's surface reaches out of its
  body's meshes (``blind_cli.spherize.coverage``);
- MBM box starts / goals valid: no sphere inside a true primitive, no self-collision
  (our SRDF's disabled pairs for every model).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from blind_cli import spherize  # noqa: E402
from blind_cli.collision import point_signed_distance, self_clearance  # noqa: E402
from blind_cli.description import RobotDescription  # noqa: E402
from blind_cli.robot import FETCH_DIR, FETCH_FIXED, FETCH_GROUP, FETCH_TUCK, Robot, fetch_description  # noqa: E402


def rtb_fetch() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("rtbdata")
    if spec is None:
        raise SystemExit("the Fetch meshes come from the rtb-data wheel: pip install 'blind[meshes]'")
    return Path(spec.submodule_search_locations[0]) / "xacro" / "fetch_description"


def rtb_meshes() -> dict[str, list]:
    """link -> the real collision meshes of fetch_ros (arm + head URDFs), in the link frame."""
    rtb = rtb_fetch()
    out = {}
    for urdf in ("fetch.urdf", "fetch_camera.urdf"):
        out.update(spherize.link_meshes(rtb / "robots" / urdf, (str(rtb.parent),)))
    return out


def load_model(urdf: Path) -> Robot:
    """Ours through its loader; another Fetch URDF with our planning joints and SRDF (links it adds
    on fixed joints, like MBM's ``torso_lift_link_collision_2``, get their parent's pairs)."""
    if urdf.resolve() == (FETCH_DIR / "fetch.urdf").resolve():
        return Robot(fetch_description())
    root = ET.parse(urdf).getroot()
    names = {j.get("name"): j for j in root.findall("joint")}
    fixed = tuple((j, v) for j, v in FETCH_FIXED.items() if j in names and names[j].get("type") != "fixed")
    parent = {
        j.find("child").get("link"): j.find("parent").get("link")
        for j in root.findall("joint")
        if j.get("type") == "fixed"
    }
    srdf = ET.parse(FETCH_DIR / "fetch.srdf").getroot()
    for d in list(srdf.iter("disable_collisions")):
        for alias, of in parent.items():
            for a, b in ((d.get("link1"), d.get("link2")), (d.get("link2"), d.get("link1"))):
                if a == of:
                    srdf.append(ET.Element("disable_collisions", link1=alias, link2=b, reason="alias"))
    path = Path(tempfile.mkdtemp()) / "fetch.srdf"
    ET.ElementTree(srdf).write(path)
    return Robot(
        RobotDescription(
            urdf=str(urdf.resolve()),
            srdf=str(path),
            planning_joints=tuple(FETCH_GROUP),
            end_effector="gripper_link",
            fixed_joints=fixed,
        )
    )


def fit(robot: Robot, meshes: dict[str, list]) -> dict:
    """Coverage of the real meshes by each rigid body's spheres, at the tuck pose, in the base frame."""
    q = FETCH_TUCK
    centers = robot.sphere_centers(q)[0]
    sphere_joint = np.array([g.parentJoint for g in robot.geometry.geometryObjects])
    body_meshes: dict[int, list] = {}
    for link, ms in meshes.items():
        if not robot.model.existFrame(link):
            continue
        joint = robot.model.frames[robot.model.getFrameId(link)].parentJoint
        pose = robot.fk(q, link)
        body_meshes.setdefault(joint, []).extend(m.copy().apply_transform(pose) for m in ms)
    enclosed, vertices, protrusion, per_body = 0.0, 0, [], {}
    for joint, ms in body_meshes.items():
        idx = np.flatnonzero(sphere_joint == joint)
        c = spherize.coverage(ms, centers[idx], robot.sphere_radii[idx])
        enclosed += c.enclosed * c.vertices
        vertices += c.vertices
        protrusion.append(c.protrusion)
        per_body[robot.model.names[joint]] = c.summary()
    p = np.concatenate(protrusion)
    return {
        "spheres": len(robot.sphere_radii),
        "enclosed": enclosed / vertices,
        "protrusion_median": float(np.median(p)),
        "protrusion_p95": float(np.percentile(p, 95)),
        "protrusion_max": float(p.max()),
        "bodies": per_body,
    }


def mbm_validity(robot: Robot, problems: Path, problem_set: str = "box") -> dict:
    """Starts and goals of one MBM set that the model calls free (true primitives, self pairs)."""
    from blind_cli.world.imported import configurations, robot_spec
    from blind_cli.world.moveit import read_motion_plan_request, read_planning_scene

    folder = problems / f"{problem_set}_fetch"
    rows = []
    for scene_file in sorted(folder.glob("scene*.yaml")):
        request_file = folder / scene_file.name.replace("scene", "request")
        scene = read_planning_scene(scene_file)
        request = read_motion_plan_request(request_file)
        spec = robot_spec(scene, request, "fetch", str(request_file))
        start, goal = configurations(spec, request, str(request_file))
        joints = spec.planning_joints or FETCH_GROUP
        Q = np.array([[dict(zip(joints, c))[j] for j in robot.joint_names] for c in (start, goal)])
        sd = point_signed_distance(robot.sphere_centers(Q), tuple(scene.obstacles)) - robot.sphere_radii[None, :, None]
        world = sd.min(axis=(1, 2))
        own = self_clearance(robot, Q) if len(robot.self_pairs) else np.full(2, np.inf)
        rows.append((scene_file.stem, world, own))
    world = np.array([r[1] for r in rows])
    own = np.array([r[2] for r in rows])
    free = (world >= 0) & (own >= 0)
    return {
        "problems": len(rows),
        "starts_valid": int(free[:, 0].sum()),
        "goals_valid": int(free[:, 1].sum()),
        "worst_clearance_mm": float(1e3 * world.min()),
        "self_invalid": int((own < 0).sum()),
        "invalid": [
            f"{name}:{'start' if k == 0 else 'goal'} {1e3 * w[k]:.1f} mm"
            for name, w, o in rows
            for k in range(2)
            if w[k] < 0 or o[k] < 0
        ],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("urdf", nargs="*", type=Path, help="sphere models (default: ours and MBM's)")
    ap.add_argument(
        "--mbm", type=Path, default=Path("data/mbm"), help="benchmarks/fetch_mbm.py --dest (default data/mbm)"
    )
    ap.add_argument("--bodies", action="store_true", help="also print each rigid body's figures")
    args = ap.parse_args()
    models = args.urdf or [FETCH_DIR / "fetch.urdf", args.mbm / "fetch_spherized.urdf"]
    meshes = rtb_meshes()
    print(
        "| model | spheres | vertices enclosed | sticks out: median / p95 / max (mm) | MBM box starts valid | goals valid | worst (mm) |"
    )
    print("|---|---|---|---|---|---|---|")
    for urdf in models:
        robot = load_model(urdf)
        f = fit(robot, meshes)
        v = mbm_validity(robot, args.mbm / "problems")
        print(
            f"| {urdf} | {f['spheres']} | {100 * f['enclosed']:.1f} % | {1e3 * f['protrusion_median']:.0f} / "
            f"{1e3 * f['protrusion_p95']:.0f} / {1e3 * f['protrusion_max']:.0f} | {v['starts_valid']}/{v['problems']} | "
            f"{v['goals_valid']}/{v['problems']} | {v['worst_clearance_mm']:.1f} |",
            flush=True,
        )
        if args.bodies:
            for body, s in f["bodies"].items():
                print(
                    f"    {body:24s} {s['spheres']:3d} spheres  enclosed {100 * s['enclosed']:5.1f} %  sticks out "
                    f"{1e3 * s['protrusion_median']:.0f} / {1e3 * s['protrusion_p95']:.0f} / {1e3 * s['protrusion_max']:.0f} mm"
                )
            print("    invalid: " + ", ".join(v["invalid"][:20]))


if __name__ == "__main__":
    main()
