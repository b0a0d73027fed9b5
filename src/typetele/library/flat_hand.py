"""Flat-hand postures for the palm-facing function tests (press, support, sweep) on another hand.

A LEAP posture carried over to a hand whose fingers or thumb mount otherwise can leave a finger
standing out in front of the palm: an Allegro's curled thumb tip stands 40 mm proud of its palm
face, so a plate pressed onto the hand meets the thumb and never the palm. :func:`flattened`
turns each such finger, joint by joint within its limits (mimic joints follow their leaders),
until it stands no further out along the palm normal than the palm's own front, or as little as
it can without touching the rest of the hand, and moves it no further than that. What the
fingers cannot reach (the Allegro thumb's base stands 6 mm proud whatever its joints do)
stays; the function test judges the result.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
#: function tests whose fixture meets the palm's front, where a flattened candidate is worth trying
FLAT_TESTS = ("palm_press", "palm_up_support", "edge_sweep")
GRID = 9  # values tried across each joint's range per pass
PASSES = 2
MARGIN_M = 0.001  # a finger counts as flat once this far behind the palm's front


def flattened(hand_name: str, q: FloatArray) -> FloatArray:
    """``q`` (n_joints,) rad with every finger standing out of the palm's front turned back behind it.

    Returns a posture with the hand's couplings exact and every joint within its limits.
    """
    from typetele.library.function_test import hand_points
    from typetele.library.hand_frame import palm_axes
    from typetele.library.posture_scene import build_posture_scene
    from typetele.library.transfer import as_stored, joint_coupling
    from typetele.robots.hands import load_hand

    hand = load_hand(hand_name)
    normal = palm_axes(hand_name).normal
    scene = build_posture_scene(hand_name)
    coupling = joint_coupling(hand)
    u = coupling.free_part(np.asarray(q, dtype=np.float64))
    front = float(hand_points(hand_name, coupling.joints(u), "palm", scene=scene).dot(normal).max()) - MARGIN_M

    def cost(values: FloatArray, finger: str) -> tuple[float, float]:
        """(self-collision depth m, how far the finger stands out of the palm's front m)."""
        q_trial = coupling.joints(values)
        points = hand_points(hand_name, q_trial, finger, scene=scene)
        depth = sum(d for _, _, d in scene.self_collisions(q_trial))
        return round(depth, 4), max(0.0, float(points.dot(normal).max()) - front)

    for finger in hand.fingers:
        columns = [c for c, j in enumerate(coupling.free) if int(j) in hand.finger_joints[finger]]
        if not columns or cost(u, finger)[1] <= 0.0:
            continue
        start = u.copy()
        for _ in range(PASSES):
            for c in columns:
                low, high = coupling.u_limits[c]
                best = (*cost(u, finger), abs(u[c] - start[c]), u[c])
                for value in np.linspace(low, high, GRID):
                    trial = u.copy()
                    trial[c] = value
                    score = (*cost(trial, finger), abs(value - start[c]), value)
                    if score[:3] < best[:3]:
                        best = score
                u[c] = best[3]
    return as_stored(hand, coupling.joints(u))
