"""The TRUE scene: what the person sees (paper Sec. IV), before the robot senses any of it.

A scenario gives the nominal obstacles in the robot base frame; every problem moves the whole
scene by a sampled variation (a planar offset and a yaw about a pivot, "±10 cm along X and Y
and ±15° relative to the robot base"). ``Scene.transform`` is that variation, the pose of the
scene frame in the base frame, so start and goal regions given in the scene frame move with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from blind_cli.scenario import Primitive, Scenario, VariationSpec


def pose_matrix(position, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4×4 pose from a position and URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()
    T[:3, 3] = position
    return T


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A convex primitive. ``size``: box (x, y, z) full lengths; cylinder (radius, length) along
    its local z; sphere (radius,). ``sensed``: False if the camera cannot detect it."""

    name: str
    type: str  # "box" | "cylinder" | "sphere"
    size: tuple[float, ...]
    pose: np.ndarray  # (4,4) in the base frame
    sensed: bool = True

    def __post_init__(self):
        object.__setattr__(self, "size", tuple(float(s) for s in self.size))
        object.__setattr__(self, "pose", _frozen(self.pose))

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Obstacle)
            and (self.name, self.type, self.size, self.sensed) == (other.name, other.type, other.size, other.sensed)
            and np.array_equal(self.pose, other.pose)
        )

    # (an __eq__ of its own makes instances unhashable, as they hold arrays)

    @classmethod
    def from_spec(cls, spec: Primitive, index: int = 0) -> Obstacle:
        return cls(
            spec.name or f"{spec.type}{index}",
            spec.type,
            tuple(spec.size),
            pose_matrix(spec.pose.position, spec.pose.rpy),
            spec.sensed,
        )

    def moved(self, transform: np.ndarray) -> Obstacle:
        """The same obstacle with ``transform`` applied on the left (base ← moved base)."""
        return Obstacle(self.name, self.type, self.size, transform @ self.pose, self.sensed)

    @property
    def area(self) -> float:
        if self.type == "box":
            x, y, z = self.size
            return 2 * (x * y + y * z + x * z)
        if self.type == "cylinder":
            r, length = self.size
            return 2 * np.pi * r * (r + length)
        return 4 * np.pi * self.size[0] ** 2

    def surface_points(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n points uniformly distributed over the surface, in the base frame: (n,3)."""
        if self.type == "box":
            half = np.array(self.size) / 2
            faces = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]])  # per axis
            axis = rng.choice(3, size=n, p=faces / faces.sum())
            local = rng.uniform(-1, 1, (n, 3)) * half
            local[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1.0, 1.0) * half[axis]
        elif self.type == "cylinder":
            r, length = self.size
            side = rng.random(n) < length / (length + r)  # side area 2πrL vs caps 2πr²
            phi = rng.uniform(0, 2 * np.pi, n)
            rho = np.where(side, r, r * np.sqrt(rng.random(n)))
            z = np.where(
                side, rng.uniform(-length / 2, length / 2, n), np.where(rng.random(n) < 0.5, -length / 2, length / 2)
            )
            local = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
        else:
            v = rng.normal(size=(n, 3))
            local = self.size[0] * v / np.linalg.norm(v, axis=1, keepdims=True)
        return local @ self.pose[:3, :3].T + self.pose[:3, 3]

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which points (n,3) lie inside the obstacle grown by ``margin``: (n,) bool."""
        local = (np.asarray(points, dtype=float) - self.pose[:3, 3]) @ self.pose[:3, :3]
        if self.type == "box":
            return np.all(np.abs(local) <= np.array(self.size) / 2 + margin, axis=1)
        if self.type == "cylinder":
            r, length = self.size
            return (np.hypot(local[:, 0], local[:, 1]) <= r + margin) & (np.abs(local[:, 2]) <= length / 2 + margin)
        return np.linalg.norm(local, axis=1) <= self.size[0] + margin


@dataclass(frozen=True, eq=False)
class Scene:
    """The true obstacles (base frame, variation applied) and the variation itself."""

    obstacles: tuple[Obstacle, ...]
    transform: np.ndarray  # (4,4) scene frame -> base frame; identity for the nominal scene

    def __post_init__(self):
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "transform", _frozen(self.transform))

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, Scene)
            and self.obstacles == other.obstacles
            and np.array_equal(self.transform, other.transform)
        )

    # (an __eq__ of its own makes instances unhashable, as they hold arrays)

    @property
    def sensed(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.sensed)

    def offset(self, pivot) -> np.ndarray:
        """The sampled planar offset (x, y) of a scene varied about ``pivot`` (``variation.pivot``):
        the translation of :func:`variation_transform`, without the part the yaw about the pivot adds."""
        pivot = np.asarray(pivot, dtype=float)
        return (self.transform[:3, 3] - pivot + self.transform[:3, :3] @ pivot)[:2]

    @property
    def yaw(self) -> float:
        """The sampled yaw of the scene (rad)."""
        return float(np.arctan2(self.transform[1, 0], self.transform[0, 0]))

    def surface_points(
        self, n: int, rng: np.random.Generator, sensed: bool | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """About n points spread uniformly by area over the obstacles' surfaces.

        ``sensed``: None = all obstacles, True/False = only those with that flag. Returns the
        points (m,3) and the index of the obstacle each lies on (m,).
        """
        chosen = [i for i, o in enumerate(self.obstacles) if sensed is None or o.sensed == sensed]
        if not chosen:
            return np.zeros((0, 3)), np.zeros(0, dtype=int)
        area = np.array([self.obstacles[i].area for i in chosen])
        counts = rng.multinomial(n, area / area.sum())
        pts = [self.obstacles[i].surface_points(c, rng) for i, c in zip(chosen, counts)]
        owner = np.repeat(chosen, counts)
        return np.concatenate(pts), owner


def nominal_scene(scenario: Scenario) -> Scene:
    """The scenario's obstacles as written (no variation)."""
    return Scene(tuple(Obstacle.from_spec(o, i) for i, o in enumerate(scenario.scene.objects)), np.eye(4))


def variation_transform(dx: float, dy: float, yaw: float, pivot) -> np.ndarray:
    """T = Trans(pivot + (dx, dy, 0)) · Rz(yaw) · Trans(-pivot): yaw about the pivot, then offset."""
    pivot = np.asarray(pivot, dtype=float)
    T = pose_matrix(pivot + np.array([dx, dy, 0.0]), (0.0, 0.0, yaw))
    T[:3, 3] -= T[:3, :3] @ pivot
    return T


def sample_variation(variation: VariationSpec, rng: np.random.Generator) -> np.ndarray:
    """A uniformly sampled variation (x, y offset, yaw about the pivot) as a 4×4 transform."""
    dx = rng.uniform(*variation.x)
    dy = rng.uniform(*variation.y)
    yaw = np.deg2rad(rng.uniform(*variation.yaw_deg))
    return variation_transform(dx, dy, yaw, variation.pivot)


def sample_scene(scenario: Scenario, rng: np.random.Generator) -> Scene:
    """The nominal scene moved by a variation drawn from ``rng`` (same generator state, same scene)."""
    T = sample_variation(scenario.variation, rng)
    return Scene(tuple(o.moved(T) for o in nominal_scene(scenario).obstacles), T)
