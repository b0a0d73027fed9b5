"""What a trial did to the scene, watched from the simulation state, and why a failure failed.

:class:`TrialObserver` looks at the task's free objects (their lift while a hand
touches them, their loss afterwards), at contacts between two fingers of one hand (a
self-collision), and at the tools' joints (a trigger, blades, a lid). From that a
failed trial is given one :data:`FAILURE_KINDS` entry and the time it showed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from typetele.robots.fingers import SIDES

LIFTED_M = 0.02  # an object this far above its start while a hand touches it is held, m
SELF_COLLISION_S = 0.15  # links of one hand in contact this long is a self-collision, s
TOOL_MOVED = 0.5  # a tool joint that never passed this share of its range was not worked

FAILURE_KINDS: dict[str, str] = {
    "self_collision": "two fingers of one hand collide and block the grasp",
    "no_contact": "the hand never touches the object",
    "unstable_grasp": "the object is held, then slips out of the hand",
    "weak_grasp": "the hand touches the object but never lifts it",
    "wrong_contact": "the tool is held, but the fingers do not work its trigger, blades or lid",
    "incomplete": "the objects are held but do not end where the task needs them",
}


_FINGER_WORDS = {"th": "thumb", "if": "index", "mf": "middle", "rf": "ring", "lf": "little"}


def _finger_key(body_name: str) -> str | None:
    """``"right/if"`` for ``"right/hand_if_ds"``: which finger of which hand a link is on (``None``: not a finger)."""
    side, _, rest = body_name.partition("/hand_")
    finger = rest.split("_")[0] if rest else ""
    return f"{side}/{finger}" if finger and finger != "palm" and "_" in rest else None


@dataclass
class _ObjectTrack:
    body: int
    start_z: float
    touched: bool = False
    lifted_at: float | None = None
    lost_at: float | None = None
    held_now: bool = False


@dataclass
class View:
    """A moment that shows a failure: ``at_s`` s into the trial, the camera aimed at ``point`` (3,) m (world),
    else at ``body``'s origin, else at the failing hand's palm; ``label`` names the moment ("held", "lost")."""

    at_s: float
    label: str = ""
    body: str | None = None
    point: list[float] | None = None


@dataclass
class Diagnosis:
    """Why a trial failed: ``kind`` (a :data:`FAILURE_KINDS` key), when it showed (s) and in words.

    ``views`` are the moments a picture of the failure shows (an unstable grasp: held, then lost).
    """

    kind: str
    at_s: float
    detail: str
    side: str = "right"
    evidence: dict[str, float | str | None] = field(default_factory=dict)
    views: list[View] = field(default_factory=list)


class TrialObserver:
    """Watches one trial; call :meth:`update` with the time since its start at each check.

    ``hands`` are the sides the task uses (the first is shown when no object was touched).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, hands: tuple[str, ...] = ("right",)) -> None:
        self.model, self.data = model, data
        self.hands = hands or ("right",)
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self.objects = {model.body(model.jnt_bodyid[j]).name: _ObjectTrack(int(model.jnt_bodyid[j]), 0.0)
                        for j in free}
        self.tools = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                      and not model.joint(j).name.startswith(tuple(f"{s}/" for s in SIDES))]
        self.tool_progress = {model.joint(j).name: 0.0 for j in self.tools}
        names = [model.body(b).name for b in range(model.nbody)]
        self._hand_of_body = np.array([next((i for i, s in enumerate(SIDES) if n.startswith(f"{s}/hand_")), -1)
                                       for n in names])
        fingers: dict[str, int] = {}
        self._finger_of_body = np.array([fingers.setdefault(_finger_key(n), len(fingers)) if _finger_key(n) else -1
                                         for n in names])
        self._finger_names = {i: _FINGER_WORDS.get(k := key.split("/")[1], k) for key, i in fingers.items()}
        self.finger_pairs: dict[str, dict[tuple[str, str], float]] = {s: {} for s in SIDES}
        self.self_contact_s = {s: 0.0 for s in SIDES}
        self.self_collision_at: dict[str, float | None] = {s: None for s in SIDES}
        self.self_collision_point: dict[str, list[float] | None] = {s: None for s in SIDES}
        self.touch_side: dict[str, str] = {}
        self._last_t: float | None = None

    def start(self) -> None:
        """Note the objects' resting heights (call after the scene's reset)."""
        for track in self.objects.values():
            track.start_z = float(self.data.xpos[track.body][2])

    def update(self, t: float) -> None:
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        contacts = self.data.contact[: self.data.ncon]
        b1 = self.model.geom_bodyid[contacts.geom1]
        b2 = self.model.geom_bodyid[contacts.geom2]
        h1, h2 = self._hand_of_body[b1], self._hand_of_body[b2]
        f1, f2 = self._finger_of_body[b1], self._finger_of_body[b2]
        crossed = (f1 >= 0) & (f2 >= 0) & (f1 != f2)  # two fingers touch (a curled finger's own links do not count)
        for i, side in enumerate(SIDES):
            mine = (h1 == i) & (h2 == i) & crossed
            if np.any(mine):
                self.self_contact_s[side] += dt
                pairs = self.finger_pairs[side]
                for a, b in {tuple(sorted((int(x), int(y)))) for x, y in zip(f1[mine], f2[mine], strict=True)}:
                    pair = (self._finger_names[a], self._finger_names[b])
                    pairs[pair] = pairs.get(pair, 0.0) + dt
                if self.self_contact_s[side] >= SELF_COLLISION_S and self.self_collision_at[side] is None:
                    self.self_collision_at[side] = t
                    self.self_collision_point[side] = [float(v) for v in contacts.pos[np.flatnonzero(mine)[0]]]
        for name, track in self.objects.items():
            by_hand = np.concatenate([h2[b1 == track.body], h1[b2 == track.body]])
            by_hand = by_hand[by_hand >= 0]
            if by_hand.size:
                track.touched = True
                self.touch_side.setdefault(name, SIDES[int(by_hand[0])])
            lifted = float(self.data.xpos[track.body][2]) - track.start_z > LIFTED_M
            held = bool(by_hand.size) and lifted
            if held and track.lifted_at is None:
                track.lifted_at = t
            if track.lifted_at is not None and track.held_now and not by_hand.size and track.lost_at is None:
                track.lost_at = t
            if held:
                track.lost_at = None  # taken again
            track.held_now = held or (track.held_now and bool(by_hand.size))
        for j in self.tools:
            low, high = self.model.jnt_range[j]
            span = high - low if self.model.jnt_limited[j] and high > low else np.pi
            q = float(self.data.qpos[self.model.jnt_qposadr[j]])
            name = self.model.joint(j).name
            self.tool_progress[name] = max(self.tool_progress[name], abs(q - low) / span)

    def _gap(self, side: str) -> list[float] | None:
        """World point (3,) m halfway between ``side``'s palm and the object nearest to it, now."""
        palm = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"{side}/hand_palm")
        if palm < 0 or not self.objects:
            return None
        at = self.data.xpos[palm]
        objects = [self.data.xpos[t.body] for t in self.objects.values()]
        nearest = min(objects, key=lambda p: float(np.linalg.norm(p - at)))
        return [float(v) for v in (at + nearest) / 2]

    def diagnose(self, end_s: float) -> Diagnosis:
        """Why the (failed) trial failed, from what was seen; the first kind that applies."""
        sides_used = list(dict.fromkeys(self.touch_side.values())) or list(self.hands)
        for side in SIDES:
            at = self.self_collision_at[side]
            if at is not None and not any(t.lifted_at is not None for t in self.objects.values()):
                held_s = self.self_contact_s[side]
                pairs = sorted(self.finger_pairs[side].items(), key=lambda kv: -kv[1])
                names = ", ".join(f"{a}-{b} {t:.1f} s" for (a, b), t in pairs[:3])
                return Diagnosis("self_collision", at, f"{side} fingers touch for {held_s:.1f} s ({names})", side,
                                 {"self_contact_s": round(held_s, 2)},
                                 [View(at, "fingers collide", point=self.self_collision_point[side])])
        if not any(t.touched for t in self.objects.values()):
            side = next(iter(sides_used))
            return Diagnosis("no_contact", end_s, "no object was touched", side,
                             views=[View(end_s, "never touched", point=self._gap(side))])
        lost = [(t.lost_at, n) for n, t in self.objects.items() if t.lost_at is not None]
        if lost:
            at, name = min(lost)
            lifted = self.objects[name].lifted_at
            assert lifted is not None
            held = min(lifted + 0.5 * (at - lifted), lifted + 1.0)
            return Diagnosis("unstable_grasp", at, f"{name} lifted at {lifted:.1f} s, lost at {at:.1f} s",
                             self.touch_side.get(name, self.hands[0]), {"lifted_s": round(lifted, 2)},
                             [View(held, "held", body=name), View(at + 0.1, "lost", body=name)])
        unworked = [n for n, p in self.tool_progress.items() if p < TOOL_MOVED]
        if unworked:
            name = unworked[0]
            body = self.model.body(self.model.jnt_bodyid[self.model.joint(name).id]).name
            return Diagnosis("wrong_contact", end_s, f"{name} reached {100 * self.tool_progress[name]:.0f}% of its "
                             "range", next(iter(sides_used)), {"tool_progress": round(self.tool_progress[name], 2)},
                             [View(end_s, "tool not worked", body=body)])
        touched = [n for n, t in self.objects.items() if t.touched]
        never_lifted = [n for n in touched if self.objects[n].lifted_at is None]
        if never_lifted and not self.tools:
            name = never_lifted[0]
            return Diagnosis("weak_grasp", end_s, f"{name} touched but never lifted",
                             self.touch_side.get(name, self.hands[0]), views=[View(end_s, "not lifted", body=name)])
        return Diagnosis("incomplete", end_s, "objects held but not where the task needs them",
                         next(iter(sides_used)), views=[View(end_s, "where it ended", body=touched[0] if touched
                                                             else None)])
