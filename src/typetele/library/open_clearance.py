"""Test objects on a smaller hand: moved out of the palm until the open hand is as clear of them as LEAP's.

The palm map (:func:`typetele.library.transfer.palm_map`) scales positions by the ratio of the
hands' finger lengths (Shadow 0.74, Inspire 0.57) but an object keeps its size: a 7 cm ball that
sat 1 cm in front of the open LEAP palm would sink into the open Shadow palm. So after the map,
an object (or a rigid body of several parts) moves straight out of the palm, along the palm's
normal towards the side it is on, until its gap to the open hand is the LEAP gap times the scale.
Objects already that clear (a bead between two fingertips) do not move.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
CUTOFF = 0.05  # m: gaps are measured up to this far
TOLERANCE = 1e-4  # m: a gap this close to its goal is reached
ITERATIONS = 12


class Solid(Protocol):
    """What a design object and a hold body's part share: a shape, its size and its pose."""

    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]


Key = tuple[tuple[str, tuple[float, ...], tuple[float, ...], tuple[float, ...]], ...]


def _key(solids: Sequence[Solid]) -> Key:
    return tuple((s.shape, tuple(s.size), tuple(s.pos), tuple(s.quat)) for s in solids if s.shape != "none")


def open_gap(hand_name: str, solids: Key) -> float:
    """Smallest signed distance (m, negative: overlap; at most :data:`CUTOFF`) from the open hand's
    collision geoms to the solids, given in ``hand_name``'s palm frame."""
    from typetele.library.posture_scene import build_posture_scene
    from typetele.library.transfer import open_posture

    if not solids:
        return CUTOFF
    scene = build_posture_scene(hand_name, [_Placed(*s) for s in solids])
    scene.pose(open_posture(scene.hand))
    objects = scene.all_object_geoms
    model = scene.model
    best = CUTOFF
    for g in range(model.ngeom):
        if g in objects or model.geom_contype[g] == 0:
            continue
        for o in objects:
            best = min(best, mujoco.mj_geomDistance(model, scene.data, g, o, CUTOFF, None))
    return float(best)


class _Placed:
    """A solid as the posture scene builder reads it."""

    def __init__(self, shape: str, size: tuple[float, ...], pos: tuple[float, ...], quat: tuple[float, ...]) -> None:
        self.shape, self.size, self.pos, self.quat = shape, size, pos, quat


@functools.cache
def palm_normal(hand_name: str) -> FloatArray:
    """(3,) unit normal of the open palm in its palm frame, pointing to the side the fingers close to."""
    from typetele.library.transfer import ReducedFingertipIK, knuckle_frame, open_posture
    from typetele.robots.hands import load_hand

    hand = load_hand(hand_name)
    z = knuckle_frame(hand).rotation[:, 2]
    ik = ReducedFingertipIK(hand)
    open_q = open_posture(hand)
    middle = ik.coupling.joints(ik.coupling.u_limits.mean(axis=1))
    curl = ik.tips(middle) - ik.tips(open_q)
    return z if float(np.mean(curl @ z)) >= 0 else -z


def _moved(solids: Key, shift: FloatArray) -> Key:
    return tuple((shape, size, tuple(float(v) for v in np.asarray(pos) + shift), quat)
                 for shape, size, pos, quat in solids)


@functools.cache
def _shift(hand_name: str, source_name: str, stored: Key, mapped: Key, scale: float,
           origin: tuple[float, ...]) -> tuple[float, float, float]:
    goal = scale * max(open_gap(source_name, stored), 0.0)
    normal = palm_normal(hand_name)
    centre = np.mean([np.asarray(s[2]) for s in mapped], axis=0)
    direction = normal if float((centre - np.asarray(origin)) @ normal) >= 0 else -normal
    shift = np.zeros(3)
    for _ in range(ITERATIONS):
        gap = open_gap(hand_name, _moved(mapped, shift))
        if gap >= min(goal, CUTOFF) - TOLERANCE:
            break
        shift = shift + direction * (goal - gap + 0.5 * TOLERANCE)
    return tuple(float(v) for v in shift)


def clearance_shift(hand_name: str, stored: Sequence[Solid], mapped: Sequence[Solid]) -> FloatArray:
    """(3,) m to add to the positions of ``mapped`` (solids of one rigid object in ``hand_name``'s palm
    frame, carried there by the palm map from ``stored``, their LEAP palm-frame poses on the same side)
    so that the open hand clears them by the LEAP gap times the map's scale; zeros on a LEAP hand."""
    from typetele.library.transfer import SOURCE_FAMILY, knuckle_frame, palm_map
    from typetele.robots.hands import load_hand

    mapping = palm_map(hand_name)
    if mapping is None:
        return np.zeros(3)
    hand = load_hand(hand_name)
    source = f"{SOURCE_FAMILY}_{hand.spec.side}"
    origin = tuple(float(v) for v in knuckle_frame(hand).origin)
    return np.asarray(_shift(hand_name, source, _key(stored), _key(mapped), float(mapping.scale), origin))
