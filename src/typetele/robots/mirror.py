"""Make a left hand from a right one by reflecting its MJCF across a plane.

The reflection ``S = diag(1, -1, 1)`` (the x-z plane of the model frame) maps every
body, joint, geom, site and inertial frame. A rotation ``R`` becomes ``S R S``
(quaternion ``(w, -x, y, -z)``), a position ``p`` becomes ``S p``, a hinge axis
``a`` becomes ``-S a`` so that the same joint angle gives the mirrored motion, and
meshes get their vertices reflected through a negative scale. For equal joint
angles every point of the mirrored hand is ``S`` times the matching point of the
original.
"""

from __future__ import annotations

import mujoco
import numpy as np

REFLECTION = np.diag([1.0, -1.0, 1.0])


def _mirror_pos(pos: np.ndarray) -> np.ndarray:
    return np.array([pos[0], -pos[1], pos[2]])


def _mirror_quat(quat: np.ndarray) -> np.ndarray:
    return np.array([quat[0], -quat[1], quat[2], -quat[3]])


def _check_quat_orientation(element: object, what: str) -> None:
    alt = getattr(element, "alt", None)
    if alt is not None and alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT:
        raise ValueError(f"mirroring needs quaternion orientations; {what} uses {alt.type}")


def mirror_spec(spec: mujoco.MjSpec, rename: dict[str, str] | None = None) -> mujoco.MjSpec:
    """Reflect ``spec`` in place across the model frame's x-z plane and return it.

    Args:
        spec: an uncompiled model; every orientation must be a quaternion.
        rename: optional substring replacements for the model name (e.g. ``{"rh": "lh"}``).
    """
    for body in spec.bodies[1:]:  # [0] is the world body
        _check_quat_orientation(body, f"body {body.name!r}")
        body.pos = _mirror_pos(body.pos)
        body.quat = _mirror_quat(body.quat)
        body.ipos = _mirror_pos(body.ipos)
        body.iquat = _mirror_quat(body.iquat)
    for joint in spec.joints:
        joint.pos = _mirror_pos(joint.pos)
        if joint.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            axis = np.asarray(joint.axis, dtype=float)
            mirrored = _mirror_pos(axis)
            # A hinge axis is a pseudo-vector: it flips sign under a reflection.
            joint.axis = -mirrored if joint.type == mujoco.mjtJoint.mjJNT_HINGE else mirrored
    for geom in spec.geoms:
        _check_quat_orientation(geom, f"geom {geom.name!r}")
        geom.pos = _mirror_pos(geom.pos)
        geom.quat = _mirror_quat(geom.quat)
    for site in spec.sites:
        _check_quat_orientation(site, f"site {site.name!r}")
        site.pos = _mirror_pos(site.pos)
        site.quat = _mirror_quat(site.quat)
    for mesh in spec.meshes:
        scale = np.asarray(mesh.scale, dtype=float)
        mesh.scale = _mirror_pos(scale)
    for name, value in (rename or {}).items():
        spec.modelname = spec.modelname.replace(name, value)
    return spec
