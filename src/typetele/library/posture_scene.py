"""A hand fixed at the origin with optional static objects: for designing, checking and rendering postures."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.library.schema import RepresentativeObject
from typetele.library.shapes import shape_extent, shape_geoms
from typetele.robots.hands import HandModel, build_hand_spec, load_hand

FloatArray = npt.NDArray[np.float64]
OBJECT_RGBA = (0.95, 0.62, 0.2, 0.55)


def mirrored_object(obj: RepresentativeObject) -> RepresentativeObject:
    """The same object for the other hand: reflected across the palm's x-z plane."""
    x, y, z = obj.pos
    w, qx, qy, qz = obj.quat
    return dataclasses.replace(obj, pos=(x, -y, z), quat=(w, -qx, qy, -qz))


def mapped_object(obj: RepresentativeObject, hand: HandModel) -> RepresentativeObject:
    """An object stored in the right LEAP hand's palm frame, in ``hand``'s: mirrored for a left hand,
    carried by the LEAP palm frame's map onto another hand's (:func:`typetele.library.transfer.palm_map`)."""
    from typetele.library.transfer import palm_map

    placed = mirrored_object(obj) if hand.spec.side == "left" else obj
    mapping = palm_map(hand.name)
    return placed if mapping is None else mapping.placed(placed)


def objects_for_hand(solids: Sequence[RepresentativeObject], hand: HandModel) -> tuple[list[RepresentativeObject],
                                                                                        FloatArray]:
    """The solids of one rigid object (design objects or a hold body's parts), stored in the right LEAP
    palm frame, in ``hand``'s: each :func:`mapped_object`, then on another hand than LEAP all moved out
    of the palm together, as far as they must to clear the open hand as they cleared LEAP's
    (:mod:`typetele.library.open_clearance`). Returns them and that shift, (3,) m."""
    from typetele.library.open_clearance import clearance_shift
    from typetele.library.transfer import palm_map

    mapped = [mapped_object(o, hand) for o in solids]
    if palm_map(hand.name) is None:
        return mapped, np.zeros(3)
    stored = [mirrored_object(o) if hand.spec.side == "left" else o for o in solids]
    shift = clearance_shift(hand.name, stored, mapped)
    return [dataclasses.replace(m, pos=tuple(float(v) for v in np.asarray(m.pos) + shift)) for m in mapped], shift


def object_for_hand(obj: RepresentativeObject, hand: HandModel) -> RepresentativeObject:
    """One design object in ``hand``'s palm frame (:func:`objects_for_hand`)."""
    return objects_for_hand([obj], hand)[0][0]


@dataclass(eq=False)
class PostureScene:
    """A compiled hand-plus-objects model and helpers to pose it and read contacts.

    Attributes:
        hand: the hand model the scene was built from (joint order is the same).
        model, data: MuJoCo model and data of the scene.
        object_geoms: geom ids of each object (one tuple per object, in the order given;
            a loop has several geoms, a ``none`` object none).
    """

    hand: HandModel
    model: mujoco.MjModel
    data: mujoco.MjData
    object_geoms: tuple[tuple[int, ...], ...]

    @property
    def all_object_geoms(self) -> set[int]:
        return {g for group in self.object_geoms for g in group}

    def object_of_geom(self) -> dict[int, int]:
        """geom id -> index of the object it belongs to."""
        return {g: k for k, group in enumerate(self.object_geoms) for g in group}

    def pose(self, q: FloatArray) -> None:
        """Set the hand joints (n_joints,) rad and update positions and contacts."""
        self.data.qpos[: self.hand.n_joints] = q
        mujoco.mj_fwdPosition(self.model, self.data)

    def _contacts(self) -> list[tuple[int, int, float]]:
        n = self.data.ncon
        return [(int(c.geom1), int(c.geom2), float(c.dist)) for c in self.data.contact[:n]]

    def self_collisions(self, q: FloatArray, tolerance: float = 0.0) -> list[tuple[str, str, float]]:
        """Pairs of hand bodies in contact at ``q`` deeper than ``tolerance`` m: (body1, body2, depth)."""
        self.pose(q)
        found = []
        objects = self.all_object_geoms
        for g1, g2, dist in self._contacts():
            if g1 in objects or g2 in objects or dist >= -tolerance:
                continue
            b1 = self.model.body(self.model.geom_bodyid[g1]).name
            b2 = self.model.body(self.model.geom_bodyid[g2]).name
            found.append((b1, b2, -dist))
        return found

    def object_penetration(
        self, q: FloatArray, bodies: set[int] | None = None, objects: Sequence[int] | None = None
    ) -> float:
        """Deepest penetration (m, >= 0) of hand geoms into the objects at ``q``.

        Args:
            bodies: restrict to hand geoms on these body ids (default: all).
            objects: restrict to these object indices (default: all).
        """
        self.pose(q)
        every = self.all_object_geoms
        objects = {g for i in objects for g in self.object_geoms[i]} if objects is not None else every
        depth = 0.0
        for g1, g2, dist in self._contacts():
            if (g1 in every) == (g2 in every) or not ({g1, g2} & objects):
                continue
            hand_geom = g2 if g1 in every else g1
            if bodies is not None and int(self.model.geom_bodyid[hand_geom]) not in bodies:
                continue
            depth = max(depth, -dist)
        return depth

    def distance_to_objects(
        self, q: FloatArray, body_ids: set[int], cutoff: float = 0.05, objects: Sequence[int] | None = None
    ) -> float:
        """Smallest signed distance (m) from geoms of ``body_ids`` to the objects at ``q``.

        Args:
            objects: restrict to these object indices (default: all).
        """
        self.pose(q)
        best = cutoff
        chosen = objects if objects is not None else range(len(self.object_geoms))
        targets = [g for i in chosen for g in self.object_geoms[i]]
        for g in range(self.model.ngeom):
            if int(self.model.geom_bodyid[g]) not in body_ids or self.model.geom_contype[g] == 0:
                continue
            for o in targets:
                best = min(best, mujoco.mj_geomDistance(self.model, self.data, g, o, cutoff, None))
        return best

    def finger_bodies(self, finger: str) -> set[int]:
        """Body ids of the links moved by ``finger``'s joints, with the jointless bodies welded to them
        (an Allegro fingertip is a body of its own, fixed to the distal link)."""
        joints = self.hand.finger_joints[finger]
        bodies = {int(self.model.jnt_bodyid[j]) for j in joints}
        for b in range(1, self.model.nbody):  # a parent's id is below its children's
            if self.model.body_jntnum[b] == 0 and int(self.model.body_parentid[b]) in bodies:
                bodies.add(b)
        return bodies

    def jointed_body(self, body: int) -> int:
        """``body`` itself if a joint moves it, else its nearest ancestor that has one (0: the world)."""
        while body > 0 and self.model.body_jntnum[body] == 0:
            body = int(self.model.body_parentid[body])
        return body


def build_posture_scene(
    hand_name: str, objects: Sequence[RepresentativeObject] = (), *, for_render: bool = False
) -> PostureScene:
    """A scene of hand ``hand_name`` at the origin with ``objects`` (already in its palm frame)."""
    hand = load_hand(hand_name)
    spec = build_hand_spec(hand_name)
    spec.option.gravity = [0, 0, 0]
    groups: list[list[str]] = []
    for i, obj in enumerate(objects):
        see_through = shape_extent(obj.shape, obj.size) >= 0.09  # big ones: drawn see-through
        names = []
        for j, geom in enumerate(shape_geoms(obj.shape, obj.size, obj.pos, obj.quat)):
            name = f"design_object_{i}_{j}"
            spec.worldbody.add_geom(
                name=name,
                type=mujoco.mjtGeom(geom.type),
                size=list(geom.size),
                pos=list(geom.pos),
                quat=list(geom.quat),
                rgba=[*OBJECT_RGBA[:3], 0.22 if see_through else OBJECT_RGBA[3]],
                contype=1,
                conaffinity=1,
                group=2,
            )
            names.append(name)
        groups.append(names)
    if for_render:
        _add_render_dressing(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    ids = tuple(tuple(model.geom(n).id for n in names) for names in groups)
    return PostureScene(hand=hand, model=model, data=data, object_geoms=ids)


def _add_render_dressing(spec: mujoco.MjSpec) -> None:
    """Soft lights, a light grey hand, and a gradient sky for readable pictures."""
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]
    spec.worldbody.add_light(pos=[0.0, 0.0, 0.6], dir=[0, 0, -1], diffuse=[0.55, 0.55, 0.55])
    spec.worldbody.add_light(pos=[0.0, 0.0, -0.6], dir=[0, 0, 1], diffuse=[0.55, 0.55, 0.55])
    sky = spec.add_texture(name="typetele_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX)
    sky.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
    sky.rgb1 = [0.98, 0.98, 1.0]
    sky.rgb2 = [0.82, 0.86, 0.92]
    sky.width = sky.height = 256
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_BOX and not geom.name.startswith("design_object"):
            geom.group = 3  # collision boxes: hidden, the visual meshes show the hand
    for material in spec.materials:
        if material.name == "black":
            material.rgba = [0.28, 0.30, 0.34, 1]
