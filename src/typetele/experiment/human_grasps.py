"""The grasp a person makes with their own hand on each type's object (the baseline's operator).

A retargeting system has no types: the operator shapes their hand as they would to
hold the object themselves, and the system copies that hand. For each type the
tasks use, the table gives the human grasp of its object as per-finger flexion
(thumb, index, middle, ring, little; 0 stretched .. 1 fully curled) of the
synthetic human hand at a full grasp, and how far the thumb opens in opposition
(palmar abduction, degrees): to wrap a can or a handle a person swings the thumb out
of the palm's plane to the object's far side before closing; the synthetic hand's
thumb otherwise lies in that plane and folds across the palm. A phase's closure
scales the flexion; the thumb takes its opposition with the hand's shape.

The abductions were chosen on seeds 0-99 (the tuning seeds), like every other constant
of the experiment.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from typetele.devices.synthetic_hand import grasp_flexion
from typetele.errors import UnknownNameError

FloatArray = npt.NDArray[np.float64]
WRAP_ABDUCTION_DEG = 40.0  # the thumb opened round a can, a ball, a bottle
HANDLE_ABDUCTION_DEG = 20.0  # the thumb opened less round a thin handle it closes over

#: type id -> (what a person does, the human grasp's flexion, the thumb's abduction in degrees)
HUMAN_GRASP_FOR_TYPE: Mapping[str, tuple[str, tuple[float, ...], float]] = {
    # a ball, a basketball, a box's contents: the whole hand around it
    "power_sphere_grasp": ("power grasp around the ball", tuple(grasp_flexion("power")), WRAP_ABDUCTION_DEG),
    # a broom stick: the fist closes around it
    "small_diameter_wrap": ("fist around the stick", (0.85, 0.95, 0.95, 0.95, 0.95), WRAP_ABDUCTION_DEG),
    # a doll: the hand around its body, gently
    "soft_object_grasp": ("gentle power grasp", (0.7, 0.75, 0.75, 0.75, 0.75), WRAP_ABDUCTION_DEG),
    # a can taken from a stand and passed on: each hand around the can
    "handover": ("power grasp around the can", tuple(grasp_flexion("power")), WRAP_ABDUCTION_DEG),
    # a pan's or a kettle's handle: the whole hand wraps it
    "three_finger_load_bearing_wrap": ("fist around the handle", (0.85, 0.95, 0.95, 0.95, 0.95),
                                       HANDLE_ABDUCTION_DEG),
    # scissors: thumb in one bow, index and middle in the other, closing together
    "scissors_grasp": ("thumb and two fingers in the bows", (0.75, 0.7, 0.7, 0.45, 0.4), 0.0),
    # a spray bottle: the grip wrapped, the index curling on the trigger
    "trigger_grasp": ("grip wrapped, index on the trigger", (0.8, 0.9, 0.95, 0.95, 0.95), WRAP_ABDUCTION_DEG),
    # a paper strip held out for cutting: pinched between the thumb and the index
    "finger_clamp": ("strip pinched between thumb and index", (0.6, 0.55, 0.3, 0.3, 0.3), 0.0),
    # a box lid's edge: the fingers hooked under it
    "hook_pull": ("fingers hooked under the lid", tuple(grasp_flexion("hook")), 0.0),
    # a cup and a cylinder in one hand: the last fingers hold one, thumb and index the other
    "dual_object_grasp": ("last fingers around one, thumb and index on the other", (0.75, 0.65, 0.85, 0.85, 0.85),
                          0.0),
}


def human_grasps(type_ids: list[str] | None = None) -> dict[str, FloatArray]:
    """type id -> (6,) the human grasp: flexion (5,), then the thumb's abduction in rad; for ``type_ids``
    (default: all in the table)."""
    ids = list(HUMAN_GRASP_FOR_TYPE) if type_ids is None else type_ids
    out = {}
    for type_id in ids:
        if type_id not in HUMAN_GRASP_FOR_TYPE:
            raise UnknownNameError("type with a human grasp", type_id, HUMAN_GRASP_FOR_TYPE)
        _, flexion, abduction = HUMAN_GRASP_FOR_TYPE[type_id]
        out[type_id] = np.array([*flexion, np.radians(abduction)], dtype=np.float64)
    return out
