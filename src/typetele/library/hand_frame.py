"""The palm's directions of any hand model, read from its kinematics.

Every hand model's palm frame is its model frame, but the axes differ between families
(the LEAP palm faces -z with the fingers along +x). Views and function tests need to know
where the fingers point, which way the palm faces and where the thumb is; this module
measures them: the fingers' direction from each long finger's first joint to its tip with
the hand straight (all joints 0) along its last link, the palm's facing from where the tips go
when the flexion joints (those with lopsided limits) bend a little (then snapped to the palm
body's nearest box face, where it has one), the thumb side from where the thumb tip lies.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.kinematics import FingertipFK
from typetele.robots.hands import load_hand

FloatArray = npt.NDArray[np.float64]
FLEX = 0.3  # rad each flexion joint bends to show which way the palm faces
#: a palm box face within this angle of the fingers' flexion direction is the palm's front, deg. Allegro's fingertip
#: sites sit on the pads, 18 mm in front of the links, and tilt its flexion direction 30.3 deg off its palm face
FACE_SNAP_DEG = 40.0


@dataclass(frozen=True)
class PalmAxes:
    """Unit vectors in the palm frame.

    Attributes:
        fingers: along the straight fingers, from the palm to the tips.
        normal: out of the palm's front (the side the fingers close towards).
        thumb: across the palm towards the thumb side.
        centre: (3,) m a point on the palm's front, between the long fingers' bases.
    """

    fingers: FloatArray
    normal: FloatArray
    thumb: FloatArray
    centre: FloatArray

    def matrix(self) -> FloatArray:
        """(3, 3) columns fingers, thumb, normal."""
        return np.stack([self.fingers, self.thumb, self.normal], axis=1)


def _palm_face_normal(hand, data, rough: FloatArray) -> FloatArray | None:
    """The outward normal of a box face of the palm body closest to ``rough`` (within :data:`FACE_SNAP_DEG`)."""
    import mujoco

    model = hand.model
    palm = model.body(hand.spec.palm_body).id if hand.spec.palm_body != "world" else 0
    best, normal = np.cos(np.radians(FACE_SNAP_DEG)), None
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != palm or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        axes = data.geom_xmat[g].reshape(3, 3)
        for k in range(3):
            for sign in (1.0, -1.0):
                candidate = sign * axes[:, k]
                if candidate @ rough > best:
                    best, normal = float(candidate @ rough), candidate.copy()
    return normal


@functools.cache
def palm_axes(hand_name: str) -> PalmAxes:
    """The :class:`PalmAxes` of hand model ``hand_name`` (cached)."""
    import mujoco

    hand = load_hand(hand_name)
    model = hand.model
    fk = FingertipFK(hand)
    straight = np.zeros(hand.n_joints)
    tips = fk.positions(straight)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    long_fingers = [f for f in hand.fingers if f != "thumb"]
    bases, directions, flex_moves = [], [], []
    for finger in long_fingers:
        k = hand.fingers.index(finger)
        chain = hand.finger_joints[finger]
        bases.append(data.xanchor[model.joint(hand.joint_names[chain[0]]).id].copy())
        last = model.joint(hand.joint_names[chain[-1]]).id
        along = tips[k] - data.xanchor[last]
        directions.append(
            along - along @ data.xaxis[last] * data.xaxis[last]
        )  # the anchor may sit anywhere on the axis
        flexed = straight.copy()
        for j in chain:
            low, high = hand.joint_limits[j]
            if abs(high) > 2 * abs(low) or abs(low) > 2 * abs(high):  # flexion, not side motion
                flexed[j] = FLEX if abs(high) > abs(low) else -FLEX
        flex_moves.append(fk.positions(flexed)[k] - tips[k])
    fingers = np.mean(directions, axis=0)
    fingers /= np.linalg.norm(fingers)
    normal = np.mean(flex_moves, axis=0)
    normal -= normal @ fingers * fingers
    normal /= np.linalg.norm(normal)
    face = _palm_face_normal(hand, data, normal)
    if face is not None:  # the palm's own front face, where its geometry has one
        normal = face
        fingers -= fingers @ normal * normal
        fingers /= np.linalg.norm(fingers)
    thumb = np.cross(normal, fingers)
    thumb_tip = tips[hand.fingers.index("thumb")]
    if (thumb_tip - np.mean(bases, axis=0)) @ thumb < 0:
        thumb = -thumb
    base_centre = np.mean(bases, axis=0)
    return PalmAxes(fingers=fingers, normal=normal, thumb=thumb, centre=base_centre)
