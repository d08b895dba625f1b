"""What a robot is, before pinocchio builds it: URDF and SRDF files, the planned joints, the frames.

:class:`RobotDescription` is a plain frozen dataclass (no pydantic, no scenario): the scenario's
``robot`` section, a named robot plugin (Fetch, Panda) or a Python user all build one, and
:class:`~blind_cli.robot.Robot` is built from it (and pickles as it). The conventions are
MoveIt's: the planned joints are an SRDF ``<group>`` (joints, chains or subgroups) or a list,
the end effector is a frame (by default the SRDF ``<end_effector>`` of that group, else the tip
of its chain), link pairs the SRDF's ``<disable_collisions>`` lists are never checked, and
``package://NAME/path`` resolves as ROS does, through a search path.

Collision geometry must be primitives: the planner models a robot as spheres (URDF spheres
as they are; cylinders and boxes are covered by chains and grids of spheres, robot.py). A link
whose collision geometry is a mesh is refused with the command that fits spheres to it.
"""

from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from blind_cli.errors import BlindError

PRIMITIVES = ("sphere", "cylinder", "box")


@dataclass(frozen=True)
class CameraMount:
    """A camera frame the URDF does not have, fixed to ``parent`` (``universe``: the world)."""

    name: str = "camera_frame"
    parent: str = "universe"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RobotDescription:
    """Everything that makes a :class:`~blind_cli.robot.Robot`; paths are absolute."""

    urdf: str
    name: str = ""  # default: the URDF's <robot name>
    srdf: str | None = None
    group: str | None = None  # an SRDF group: the planned joints, unless planning_joints
    planning_joints: tuple[str, ...] = ()
    end_effector: str | None = None
    camera: str | None = None
    camera_mount: CameraMount | None = None
    fixed_joints: tuple[tuple[str, float], ...] = ()  # joints not planned: their values (others 0)
    package_dirs: tuple[str, ...] = ()  # searched first for package://NAME

    @property
    def fixed(self) -> dict[str, float]:
        return dict(self.fixed_joints)


# --- files ----------------------------------------------------------------------------------------


def package_search_path(extra=()) -> list[Path]:
    """Where ``package://NAME`` is looked for, in order: ``extra`` dirs, ``ROS_PACKAGE_PATH`` and the
    ``share`` folders that cmeel wheels (example-robot-data, ...) install into site-packages; last,
    an importable Python package NAME (``package://blind_cli/robots/fetch/fetch.urdf``)."""
    dirs = [Path(d) for d in extra]
    dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    dirs += [
        Path(p) / "cmeel.prefix" / "share" for p in sys.path if p and (Path(p) / "cmeel.prefix" / "share").is_dir()
    ]
    return dirs


def _python_package(name: str) -> Path | None:
    """The folder of an importable Python package ``name`` (package://blind_cli/robots/...)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(name.replace("-", "_"))
    except (ImportError, ValueError):
        return None
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    return Path(locations[0]) if locations else None


def resolve_uri(uri: str, base: Path | None = None, package_dirs=()) -> Path:
    """A file named in a scenario or a URDF: ``package://NAME/rest`` through the search path (NAME
    itself, or a folder NAME below a search dir), ``file://`` or a path relative to ``base``."""
    if uri.startswith("package://"):
        name, _, rest = uri[len("package://") :].partition("/")
        for d in package_search_path(package_dirs):
            if d.name == name and (d / rest).exists():
                return d / rest
            if (d / name / rest).exists():
                return d / name / rest
        package = _python_package(name)
        if package is not None and (package / rest).exists():
            return package / rest
        raise BlindError(
            f"{uri}: no package {name!r} holding {rest!r} in the search path (robot.package_paths, "
            "ROS_PACKAGE_PATH, installed cmeel wheels, Python packages)"
        )
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri).expanduser()
    return path if path.is_absolute() or base is None else base / path


def parse_xml(path: Path, what: str) -> ET.Element:
    """The root of a URDF/SRDF, every way of failing as one line."""
    if not path.is_file():
        raise BlindError(f"{what} {path}: file not found")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise BlindError(f"{what} {path}: does not parse as XML: {exc}") from None


def attr(element: ET.Element | None, key: str, where: str = "robot") -> str:
    """An XML attribute the file must give (``<joint name=...>``, ``<parent link=...>``); a file
    without it is one error line."""
    value = None if element is None else element.get(key)
    if value is None:
        tag = "an element" if element is None else f"<{element.tag}{_named(element)}>"
        raise BlindError(f"{where}: {tag} has no {key}=... attribute")
    return value


def _named(element: ET.Element) -> str:
    return f" name={element.get('name')!r}" if element.get("name") is not None else ""


def mesh_links(urdf_root: ET.Element) -> list[tuple[str, str]]:
    """(link, mesh file) of every link with a mesh among its collision geometry."""
    out = []
    for link in urdf_root.findall("link"):
        for geometry in link.findall("collision/geometry"):
            mesh = geometry.find("mesh")
            if mesh is not None:
                out.append((attr(link, "name"), mesh.get("filename", "?")))
                break
    return out


def check_collision_primitives(urdf: Path, urdf_root: ET.Element, name: str) -> None:
    """Refuse mesh collision geometry, naming the link(s) and how to fit spheres instead."""
    meshes = mesh_links(urdf_root)
    if meshes:
        links = ", ".join(repr(link) for link, _ in meshes[:3]) + (
            f" and {len(meshes) - 3} more" if len(meshes) > 3 else ""
        )
        which = f"link {links} has" if len(meshes) == 1 else f"links {links} have"
        raise BlindError(
            f"robot {name!r}: {which} mesh collision geometry ({meshes[0][1]}); blind plans "
            f"with spheres: fit them with `blind spherize {urdf} -o OUT.urdf` and use OUT.urdf"
        )
    for link in urdf_root.findall("link"):
        for geometry in link.findall("collision/geometry"):
            kinds = [child.tag for child in geometry]
            if not kinds or kinds[0] not in PRIMITIVES:
                raise BlindError(
                    f"robot {name!r}: link {link.get('name')!r} has a {kinds[0] if kinds else 'empty'} "
                    f"collision geometry; supported: {', '.join(PRIMITIVES)} (or mesh, after `blind spherize`)"
                )


def adjacent_links(urdf_root: ET.Element) -> set[frozenset[str]]:
    """Link pairs joined by a joint in the URDF."""
    return {
        frozenset((attr(j.find("parent"), "link"), attr(j.find("child"), "link"))) for j in urdf_root.findall("joint")
    }


def disabled_pairs(srdf_root: ET.Element | None) -> set[frozenset[str]]:
    """The ``<disable_collisions>`` link pairs of an SRDF (MoveIt's format)."""
    if srdf_root is None:
        return set()
    return {
        frozenset((attr(d, "link1", "robot.srdf"), attr(d, "link2", "robot.srdf")))
        for d in srdf_root.iter("disable_collisions")
    }


def moving_joints(urdf_root: ET.Element) -> list[ET.Element]:
    """The URDF's joints that move (not fixed, floating or planar)."""
    return [j for j in urdf_root.findall("joint") if j.get("type") not in ("fixed", "floating", "planar")]


def _chain(urdf_root: ET.Element, base: str, tip: str, where: str) -> list[str]:
    """Joint names from ``base`` link to ``tip`` link (URDF tree order)."""
    parent_joint = {attr(j.find("child"), "link"): j for j in urdf_root.findall("joint")}
    out, link = [], tip
    while link != base:
        joint = parent_joint.get(link)
        if joint is None:
            raise BlindError(f"{where}: no chain from link {base!r} to link {tip!r} in the URDF")
        out.append(attr(joint, "name"))
        link = attr(joint.find("parent"), "link")
    return out[::-1]


def group_joints(
    srdf_root: ET.Element, urdf_root: ET.Element, group: str, where: str, _seen=()
) -> tuple[list[str], str | None]:
    """The moving joints of an SRDF group (``<joint>``, ``<chain>``, ``<link>``, subgroups), in URDF
    order, and the tip link of its chain if it has one."""
    groups = {
        attr(g, "name", where): g for g in srdf_root.findall("group")
    }  # top level: a nested <group> refers to one
    if group not in groups:
        raise BlindError(f"{where}: no group {group!r} in the SRDF (groups: {', '.join(groups) or 'none'})")
    if group in _seen:
        raise BlindError(f"{where}: group {group!r} contains itself")
    g, names, tip = groups[group], [], None
    child_of = {attr(j.find("child"), "link"): attr(j, "name") for j in urdf_root.findall("joint")}
    for item in g:
        if item.tag == "joint":
            names.append(attr(item, "name", where))
        elif item.tag == "chain":
            tip = attr(item, "tip_link", where)
            names += _chain(urdf_root, attr(item, "base_link", where), tip, where)
        elif item.tag == "link" and item.get("name") in child_of:
            names.append(child_of[attr(item, "name", where)])
        elif item.tag == "group":
            sub, sub_tip = group_joints(srdf_root, urdf_root, attr(item, "name", where), where, (*_seen, group))
            names += sub
            tip = tip or sub_tip
    moving = [attr(j, "name") for j in moving_joints(urdf_root)]
    return [j for j in moving if j in set(names)], tip


def srdf_end_effector(srdf_root: ET.Element, group: str) -> str | None:
    """The parent link of the SRDF ``<end_effector>`` attached to ``group``."""
    for ee in srdf_root.iter("end_effector"):
        if ee.get("parent_group") == group:
            return ee.get("parent_link")
    return None


@dataclass(frozen=True)
class ResolvedDescription:
    """A description with its files read: planned joints, frames and the link pairs not checked."""

    description: RobotDescription
    name: str
    urdf_root: ET.Element
    joints: list[str]
    end_effector: str
    camera: str | None
    disabled: set[frozenset[str]]


def resolve(d: RobotDescription) -> ResolvedDescription:
    """Read the URDF (and SRDF) of a description and settle what it leaves to them."""
    urdf = Path(d.urdf)
    root = parse_xml(urdf, "robot.urdf")
    if root.tag != "robot":
        raise BlindError(f"robot.urdf {urdf}: the root element is <{root.tag}>, not <robot>")
    name = d.name or root.get("name") or urdf.stem
    for joint in root.findall("joint"):
        if joint.find("parent") is None or joint.find("child") is None:
            raise BlindError(
                f"robot.urdf {urdf}: joint {joint.get('name')!r} needs a <parent link=...> and a <child link=...>"
            )
    check_collision_primitives(urdf, root, name)
    srdf = parse_xml(Path(d.srdf), "robot.srdf") if d.srdf else None
    joints, tip = list(d.planning_joints), None
    if d.group:
        if srdf is None:
            raise BlindError(f"robot {name!r}: robot.group {d.group!r} needs robot.srdf")
        group, tip = group_joints(srdf, root, d.group, f"robot {name!r}: robot.group")
        joints = joints or group
    if not joints:
        raise BlindError(f"robot {name!r}: say which joints are planned: robot.planning_joints or robot.group")
    end_effector = d.end_effector or (srdf_end_effector(srdf, d.group) if srdf is not None and d.group else None) or tip
    if end_effector is None:
        child = {attr(j, "name"): attr(j.find("child"), "link") for j in root.findall("joint")}
        end_effector = child.get(joints[-1])
    if end_effector is None:
        raise BlindError(f"robot {name!r}: robot.planning_joints: no joint named {joints[-1]!r}")
    camera = d.camera_mount.name if d.camera_mount is not None else d.camera
    return ResolvedDescription(d, name, root, joints, end_effector, camera, adjacent_links(root) | disabled_pairs(srdf))


def mount_placement(mount: CameraMount):
    """The pinocchio SE3 of a camera mount in its parent frame (URDF rpy: R = Rz Ry Rx)."""
    import pinocchio as pin

    return pin.SE3(pin.utils.rpyToMatrix(*mount.rpy), np.asarray(mount.position, dtype=float))


def from_spec(spec, base: Path | None) -> RobotDescription:
    """The description a scenario's ``robot`` section (with ``urdf``) gives; paths relative to ``base``."""
    package_dirs = tuple(str(resolve_uri(p, base)) for p in spec.package_paths)
    urdf = resolve_uri(spec.urdf, base, package_dirs)
    srdf = None if spec.srdf is None else resolve_uri(spec.srdf, base, package_dirs)
    m = spec.camera_mount
    mount = None if m is None else CameraMount(m.name, m.parent, tuple(m.position), tuple(m.rpy))
    return RobotDescription(
        urdf=str(urdf.resolve()),
        name=spec.name or "",
        srdf=None if srdf is None else str(srdf.resolve()),
        group=spec.group,
        planning_joints=tuple(spec.planning_joints or ()),
        end_effector=spec.end_effector_frame,
        camera=spec.camera_frame,
        camera_mount=mount,
        fixed_joints=tuple(sorted(spec.fixed_joints.items())),
        package_dirs=package_dirs,
    )
