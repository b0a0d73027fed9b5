"""Object shapes of type files as MuJoCo geoms.

A shape is a name and sizes (m, rad) in the object's own frame:

- ``sphere`` (radius,); ``cylinder`` (radius, half-length) along z; ``box`` (three half-extents);
- ``capsule`` (radius, half-length) along z;
- ``loop`` (centre-line radius, tube radius, half-angle): a bent bar, an arc of a torus in the
  object's x-y plane centred on its +x axis and spanning +-half-angle (pi: a closed ring), made
  of short capsules. A mug's handle, a scissors' finger loop.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

SHAPE_SIZES = {"sphere": 1, "cylinder": 2, "box": 3, "capsule": 2, "loop": 3, "none": 0}
LOOP_SEGMENT = math.pi / 10  # rad of arc per capsule


@dataclass(frozen=True)
class GeomDef:
    """One primitive geom in the frame the object's pose is given in: MuJoCo type, size (3,), pose."""

    type: int
    size: tuple[float, float, float]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]


def _compose(pos: FloatArray, quat: FloatArray, local_pos: FloatArray, local_quat: FloatArray) -> tuple:
    out_pos = np.zeros(3)
    mujoco.mju_rotVecQuat(out_pos, local_pos, quat)
    out_quat = np.zeros(4)
    mujoco.mju_mulQuat(out_quat, quat, local_quat)
    return tuple(float(v) for v in out_pos + pos), tuple(float(v) for v in out_quat)


def _quat_z_to(direction: FloatArray) -> FloatArray:
    """Unit quaternion (wxyz) turning +z onto ``direction``."""
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, np.asarray(direction, dtype=float))
    return quat


def shape_geoms(
    shape: str, size: Sequence[float], pos: Sequence[float] = (0, 0, 0), quat: Sequence[float] = (1, 0, 0, 0)
) -> list[GeomDef]:
    """The primitive geoms of a shape posed at ``pos``/``quat`` (wxyz)."""
    pos_a, quat_a = np.asarray(pos, dtype=float), np.asarray(quat, dtype=float)
    geom = mujoco.mjtGeom
    if shape == "none":
        return []
    if shape in ("sphere", "cylinder", "box", "capsule"):
        kind = {
            "sphere": geom.mjGEOM_SPHERE,
            "cylinder": geom.mjGEOM_CYLINDER,
            "box": geom.mjGEOM_BOX,
            "capsule": geom.mjGEOM_CAPSULE,
        }[shape]
        padded = [*size, 0.0, 0.0, 0.0][:3]
        return [GeomDef(int(kind), tuple(padded), tuple(pos_a), tuple(quat_a))]  # type: ignore[arg-type]
    if shape == "loop":
        radius, tube, half_angle = size
        count = max(2, math.ceil(2 * half_angle / LOOP_SEGMENT))
        angles = np.linspace(-half_angle, half_angle, count + 1)
        out = []
        for a0, a1 in itertools.pairwise(angles):
            p0 = radius * np.array([math.cos(a0), math.sin(a0), 0.0])
            p1 = radius * np.array([math.cos(a1), math.sin(a1), 0.0])
            half = float(np.linalg.norm(p1 - p0)) / 2
            gpos, gquat = _compose(pos_a, quat_a, (p0 + p1) / 2, _quat_z_to(p1 - p0))
            out.append(GeomDef(int(geom.mjGEOM_CAPSULE), (tube, half, 0.0), gpos, gquat))
        return out
    raise ValueError(f"unknown shape {shape!r}; valid: {', '.join(SHAPE_SIZES)}")


def shape_volume(shape: str, size: Sequence[float]) -> float:
    """Volume of a shape, m^3 (for spreading a body's mass over its parts)."""
    if shape == "sphere":
        return 4.0 / 3.0 * math.pi * size[0] ** 3
    if shape == "cylinder":
        return math.pi * size[0] ** 2 * 2 * size[1]
    if shape == "box":
        return 8.0 * size[0] * size[1] * size[2]
    if shape == "capsule":
        return math.pi * size[0] ** 2 * 2 * size[1] + 4.0 / 3.0 * math.pi * size[0] ** 3
    if shape == "loop":
        return math.pi * size[1] ** 2 * 2 * size[2] * size[0]
    return 0.0


def shape_extent(shape: str, size: Sequence[float]) -> float:
    """Largest half-extent of a shape, m (big shapes are drawn as outlines)."""
    if shape == "loop":
        return size[0] + size[1]
    if shape in ("cylinder", "capsule"):
        return max(size[0], size[1])
    return max(size) if size else 0.0
