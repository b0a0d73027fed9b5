"""Quaternion helpers (wxyz, unit norm) on plain numpy arrays (mujoco is imported only for matrices)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product ``a * b`` of two (4,) wxyz quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conj(q: FloatArray) -> FloatArray:
    """Conjugate (the inverse of a unit quaternion), (4,)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_normalize(q: FloatArray) -> FloatArray:
    """``q`` scaled to unit norm with a non-negative w (one of the two equal rotations)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q)
    return -q if q[0] < 0 else q


def quat_from_rotvec(v: FloatArray) -> FloatArray:
    """Unit quaternion of the rotation vector ``v`` (3,) rad (axis * angle)."""
    v = np.asarray(v, dtype=np.float64)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([1.0, *(0.5 * v)]) / np.sqrt(1.0 + 0.25 * float(v @ v))
    half = 0.5 * angle
    return np.array([np.cos(half), *(np.sin(half) * v / angle)])


def quat_to_rotvec(q: FloatArray) -> FloatArray:
    """Rotation vector (3,) rad of the unit quaternion ``q``; the angle is in [0, pi]."""
    q = quat_normalize(q)
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-12:
        return 2.0 * q[1:]
    angle = 2.0 * np.arctan2(s, q[0])
    return q[1:] / s * angle


def quat_from_matrix(r: FloatArray) -> FloatArray:
    """Unit quaternion of a (3, 3) rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=np.float64).reshape(9))
    return quat_normalize(q)


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """(3, 3) rotation matrix of the unit quaternion ``q``."""
    import mujoco

    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(q, dtype=np.float64))
    return r.reshape(3, 3)


def orientation_error(current: FloatArray, target: FloatArray) -> FloatArray:
    """Rotation vector (3,) rad, in the fixed (base) frame, that turns ``current`` into ``target``."""
    return quat_to_rotvec(quat_mul(target, quat_conj(current)))


def quat_slerp(a: FloatArray, b: FloatArray, t: float) -> FloatArray:
    """Spherical interpolation from ``a`` (t=0) to ``b`` (t=1)."""
    return quat_normalize(quat_mul(quat_from_rotvec(t * orientation_error(a, b)), a))


def rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Vector(s) ``v`` (..., 3) rotated by ``q``."""
    return np.asarray(v, dtype=np.float64) @ quat_to_matrix(q).T
