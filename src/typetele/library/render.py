"""Pictures of types: stretch and contract side by side, from the palm side and from the side.

Each picture shows the hand (or, for a bimanual type, both hands at their pair-test palm
poses) with the type's objects: the design objects, or the hold test's first objects, or the
function test's surface. Objects larger than a hand are drawn as outlines (their edges and a
faint fill) so the fingers stay visible. Views are set from the hand's own palm directions
(:func:`typetele.library.hand_frame.palm_axes`), so every hand model gets the same two views.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.core.label_font import label_font
from typetele.library.schema import ManipulationType, Part

os.environ.setdefault("MUJOCO_GL", "egl")  # headless, before MuJoCo's first import picks a backend
FloatArray = npt.NDArray[np.float64]
VIEW_TITLES = {"palm": "palm side", "side": "side"}
OUTLINE_EXTENT = 0.06  # m: objects with a larger half-extent are drawn as outlines
OBJECT_RGBA = (0.95, 0.62, 0.2, 0.85)
OUTLINE_RGBA = (0.85, 0.45, 0.1, 1.0)
FILL_RGBA = (0.95, 0.62, 0.2, 0.10)
FOVY = 40.0  # deg
LABEL_H = 22  # px of each panel's label strip


@dataclass(frozen=True)
class Shown:
    """Something drawn in a picture: a hand at a palm pose in the postures of each frame, or objects."""

    hand: str
    postures: tuple[FloatArray, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


def _ensure_gl() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


# --------------------------------------------------------------------------- outlines


def _circle(radius: float, z: float, n: int = 24) -> list[tuple[FloatArray, FloatArray]]:
    pts = [
        np.array([radius * math.cos(2 * math.pi * k / n), radius * math.sin(2 * math.pi * k / n), z])
        for k in range(n + 1)
    ]
    return list(itertools.pairwise(pts))


def outline_segments(part: Part) -> list[tuple[FloatArray, FloatArray]]:
    """Edges of a part in its own frame: (start, end) pairs, m."""
    s = part.size
    if part.shape == "box":
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * np.array(s)
        edges = []
        for i in range(8):
            for j in range(i + 1, 8):
                if np.count_nonzero(corners[i] != corners[j]) == 1:
                    edges.append((corners[i], corners[j]))
        return edges
    if part.shape in ("cylinder", "capsule"):
        r, h = s[0], s[1]
        edges = _circle(r, -h) + _circle(r, h)
        for k in range(4):
            a = k * math.pi / 2
            p = np.array([r * math.cos(a), r * math.sin(a), 0.0])
            up = np.array([0.0, 0.0, h])
            edges.append((p - up, p + up))
        return edges
    if part.shape == "sphere":
        r = s[0]
        flat = _circle(r, 0.0)
        swap = [(a[[0, 2, 1]], b[[0, 2, 1]]) for a, b in flat]
        swap2 = [(a[[2, 0, 1]], b[[2, 0, 1]]) for a, b in flat]
        return flat + swap + swap2
    return []


def _add_part(spec, part: Part, name: str) -> None:
    """``part`` as a mocap body (so each picture can pose it), drawn solid or, when large, as an outline."""
    import dataclasses

    import mujoco

    from typetele.library.physics import add_solid
    from typetele.library.shapes import shape_extent

    body = spec.worldbody.add_body(name=name, mocap=True, pos=list(part.pos), quat=list(part.quat))
    local = dataclasses.replace(part, pos=(0.0, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0))
    if shape_extent(part.shape, part.size) <= OUTLINE_EXTENT or part.shape == "loop":
        add_solid(body, local, mass=0.0, rgba=OBJECT_RGBA, name=name, contype=0, conaffinity=0, group=2)
        return
    add_solid(body, local, mass=0.0, rgba=FILL_RGBA, name=f"{name}_fill", contype=0, conaffinity=0, group=2)
    for k, (a, b) in enumerate(outline_segments(part)):
        body.add_geom(
            name=f"{name}_edge{k}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*a, *b],
            size=[0.0016, 0, 0],
            rgba=list(OUTLINE_RGBA),
            contype=0,
            conaffinity=0,
            group=2,
        )


# --------------------------------------------------------------------------- scene and cameras


def _dress(spec) -> None:
    import mujoco

    spec.visual.headlight.ambient = [0.38, 0.38, 0.38]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]
    spec.visual.global_.offwidth = 1024
    spec.visual.global_.offheight = 1024
    sky = spec.add_texture(name="typetele_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX)
    sky.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
    sky.rgb1 = [0.98, 0.98, 1.0]
    sky.rgb2 = [0.86, 0.89, 0.94]
    sky.width = sky.height = 256


def _hand_into(spec, shown: Shown, index: int) -> str:
    import mujoco

    from typetele.robots.hands import build_hand_spec, load_hand

    child = build_hand_spec(shown.hand)
    for geom in child.geoms:
        if (geom.contype or geom.conaffinity) and geom.type != mujoco.mjtGeom.mjGEOM_MESH:
            geom.group = 3  # collision boxes hidden: the visual meshes (and mesh pads) show the hand
    fused = load_hand(shown.hand).spec.palm_body == "world"  # palm fused into the model's world (Inspire)
    if fused:
        for geom in child.worldbody.geoms:  # that palm has no mesh: its boxes are all there is to draw
            geom.group = 0
    for material in child.materials:
        if material.name == "black":
            material.rgba = [0.28, 0.30, 0.34, 1]
    child.option = spec.option  # no attach-conflict warnings: a picture needs no solver
    prefix = f"h{index}/"
    frame = spec.worldbody.add_frame(pos=list(shown.pos), quat=list(shown.quat))
    if fused:
        spec.attach(child, prefix=prefix, frame=frame)
    else:
        frame.attach_body(child.worldbody.first_body(), prefix, "")
    return prefix


def _view_basis(view: str, axes_in_scene: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(forward, up) of a view from the palm's (fingers, thumb, normal) columns in the scene frame."""
    fingers, thumb, normal = axes_in_scene[:, 0], axes_in_scene[:, 1], axes_in_scene[:, 2]
    # palm: in front of the palm, a little to the thumb side, looking back at it;
    # side: from the thumb side, a little in front of the palm
    forward = -(normal + 0.25 * thumb) if view == "palm" else -(thumb + 0.2 * normal)
    forward /= np.linalg.norm(forward)
    up = fingers - fingers @ forward * forward
    return forward, up / np.linalg.norm(up)


def _camera_quat(forward: FloatArray, up: FloatArray) -> FloatArray:
    import mujoco

    right = np.cross(forward, up)
    rot = np.stack([right, up, -forward], axis=1)  # a MuJoCo camera looks along its -z
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(9))
    return quat


def render_views(
    shown: Sequence[Shown],
    parts: Sequence[Part] = (),
    *,
    moved: Sequence[Sequence[Part]] | None = None,
    views: Sequence[str] = ("palm", "side"),
    width: int = 320,
    height: int = 320,
) -> dict[str, list[npt.NDArray[np.uint8]]]:
    """view -> (height, width, 3) RGB images, one per posture frame of the hands in ``shown``.

    ``parts`` are drawn in the scene frame (the first hand's palm frame for a single hand);
    ``moved``, one list per posture frame (the same parts in order), poses them per picture (an
    object where the closed hand holds it). The views follow the first hand's palm directions.
    """
    _ensure_gl()
    import mujoco

    from typetele.library.hand_frame import palm_axes

    spec = mujoco.MjSpec()
    _dress(spec)
    prefixes = [_hand_into(spec, s, i) for i, s in enumerate(shown)]
    for k, part in enumerate(parts):
        _add_part(spec, part, f"object{k}")
    spec.worldbody.add_light(pos=[0.0, 0.0, 0.8], dir=[0, 0, -1], diffuse=[0.45, 0.45, 0.45])
    spec.worldbody.add_light(pos=[0.0, 0.0, -0.8], dir=[0, 0, 1], diffuse=[0.45, 0.45, 0.45])
    spec.worldbody.add_camera(name="typetele_view", pos=[0.0, 0.0, 1.0])
    model = spec.compile()
    data = mujoco.MjData(model)
    frames = len(shown[0].postures)
    qadr = []
    for s, prefix in zip(shown, prefixes, strict=True):
        from typetele.robots.hands import load_hand

        names = load_hand(s.hand).joint_names
        qadr.append(np.array([model.joint(prefix + n).qposadr[0] for n in names]))

    # everything to keep in the picture: hand bodies in every frame, small objects whole
    points = []
    for f in range(frames):
        for s, adr in zip(shown, qadr, strict=True):
            data.qpos[adr] = s.postures[f]
        mujoco.mj_kinematics(model, data)
        points.extend(data.xpos[1:])
        points.extend(data.site_xpos)
    from typetele.library.shapes import shape_extent

    for part in parts:
        reach = min(shape_extent(part.shape, part.size), 0.12)
        points.extend(np.asarray(part.pos) + reach * d for d in np.vstack([np.eye(3), -np.eye(3)]))
    points = np.array(points)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    distance = 1.08 * radius / math.tan(math.radians(FOVY) / 2)

    axes = palm_axes(shown[0].hand).matrix()
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(shown[0].quat, dtype=float))
    axes_in_scene = rot.reshape(3, 3) @ axes
    out: dict[str, list[npt.NDArray[np.uint8]]] = {}
    option = mujoco.MjvOption()
    option.geomgroup[:] = [1, 1, 1, 0, 0, 0]
    camera = model.camera("typetele_view").id
    model.cam_fovy[camera] = FOVY
    with mujoco.Renderer(model, height, width) as renderer:
        for view in views:
            forward, up = _view_basis(view, axes_in_scene)
            model.cam_pos[camera] = centre - distance * forward
            model.cam_quat[camera] = _camera_quat(forward, up)
            images = []
            for f in range(frames):
                for s, adr in zip(shown, qadr, strict=True):
                    data.qpos[adr] = s.postures[f]
                for k, part in enumerate(moved[f] if moved is not None else parts):
                    mocap = model.body_mocapid[model.body(f"object{k}").id]
                    data.mocap_pos[mocap] = part.pos
                    data.mocap_quat[mocap] = part.quat
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, camera, scene_option=option)
                images.append(renderer.render().copy())
            out[view] = images
    return out


# --------------------------------------------------------------------------- what a type shows


def type_parts(kind: ManipulationType, hand_name: str, role: str | None = None, library_vectors=None) -> list[Part]:
    """The objects a picture of ``kind`` on ``hand_name`` shows, in that hand's palm frame: the first
    hold test's bodies, else the design objects, else the function test's fixture."""
    from typetele.library.physics import body_in_hand, part_in_hand
    from typetele.robots.hands import load_hand

    hand = load_hand(hand_name)
    chosen = kind.roles[role] if role else kind.role_for(hand.spec.side)
    if chosen.holds:  # each body placed whole: its parts move together
        return [p for b in chosen.holds[0].bodies for p in body_in_hand(b, hand).parts]
    stored = [Part(shape=o.shape, size=o.size, pos=o.pos, quat=o.quat) for o in chosen.objects if o.shape != "none"]
    if not stored and kind.function is not None:
        from typetele.library.function_test import function_fixture_parts

        return function_fixture_parts(kind, hand_name, library_vectors)
    return [part_in_hand(p, hand) for p in stored]


def _closed_on(placements, bodies, stretch, contract) -> list[Part]:
    """The parts of ``bodies`` where the hands hold them after the hold test's closing."""
    from typetele.library.hold_test import close_on, settled_bodies
    from typetele.library.physics import build_physics_scene

    scene = build_physics_scene(placements, bodies)
    close_on(scene, stretch, contract)
    return [p for b in settled_bodies(scene, bodies) for p in b.parts]


def pair_shown(kind: ManipulationType, family: str, library_vectors) -> tuple[list[Shown], list[Part]]:
    """Both hands of a bimanual type at their pair poses (stretch, contract) and the shared parts."""
    from typetele.library.hold_test import pair_hands
    from typetele.library.transfer import palm_pose_on

    assert kind.pair is not None
    hands = pair_hands(family)
    shown = []
    for side in ("right", "left"):
        v = library_vectors(kind.id, hands[side], kind.hand_roles[side])
        pos, quat = palm_pose_on(hands[side], kind.pair.palms[side].pos, kind.pair.palms[side].quat)
        shown.append(Shown(hands[side], (v.stretch, v.contract), pos, quat))  # type: ignore[arg-type]
    parts = [p for b in kind.pair.bodies for p in b.parts]
    return shown, parts


def type_images(
    kind: ManipulationType, hand_name: str, library_vectors, role: str | None = None, *, size: int = 320
) -> dict[str, list[npt.NDArray[np.uint8]]]:
    """view -> [stretch image, contract image] of ``kind`` on ``hand_name`` (a pair for bimanual types).

    Test objects are drawn where they start (stretch) and where the closed hand holds them in
    physics (contract).
    """
    from typetele.library.physics import HandPlacement, body_in_hand
    from typetele.robots.hands import load_hand

    hand = load_hand(hand_name)
    if kind.pair is not None and role is None:
        shown, parts = pair_shown(kind, hand.spec.family, library_vectors)
        placements = [HandPlacement(s.hand, s.pos, s.quat) for s in shown]
        held = _closed_on(
            placements, list(kind.pair.bodies), [s.postures[0] for s in shown], [s.postures[1] for s in shown]
        )
        return render_views(shown, parts, moved=[parts, held], width=size, height=size)
    v = library_vectors(kind.id, hand_name, role)
    parts = type_parts(kind, hand_name, role, library_vectors)
    chosen = kind.roles[role] if role else kind.role_for(hand.spec.side)
    moved = None
    if chosen.holds:
        bodies = [body_in_hand(b, hand) for b in chosen.holds[0].bodies]
        moved = [parts, _closed_on([HandPlacement(hand_name)], bodies, [v.stretch], [v.contract])]
    return render_views([Shown(hand_name, (v.stretch, v.contract))], parts, moved=moved, width=size, height=size)


# --------------------------------------------------------------------------- sheets


def _panel_grid(images: dict[str, list[npt.NDArray[np.uint8]]], label_size: int = 13):
    """PIL image: rows = views, columns = stretch | contract, each panel labelled."""
    from PIL import Image, ImageDraw

    views = list(images)
    h, w, _ = images[views[0]][0].shape
    grid = Image.new("RGB", (2 * w, len(views) * (h + LABEL_H)), "white")
    draw = ImageDraw.Draw(grid)
    for r, view in enumerate(views):
        for c, (image, posture) in enumerate(zip(images[view], ("stretch", "contract"), strict=True)):
            x, y = c * w, r * (h + LABEL_H)
            grid.paste(Image.fromarray(image), (x, y + LABEL_H))
            draw.text((x + 6, y + 4), f"{posture} | {VIEW_TITLES[view]}", fill=(70, 70, 70),
                      font=label_font(label_size))
    return grid


TITLE_H = 56


def type_sheet(kind: ManipulationType, hand_name: str, library_vectors, role: str | None = None, *, size: int = 320):
    """PIL image of one type: a title, then stretch | contract from the palm side and the side."""
    from PIL import Image, ImageDraw

    grid = _panel_grid(type_images(kind, hand_name, library_vectors, role, size=size), label_size=14)
    sheet = Image.new("RGB", (grid.width, grid.height + TITLE_H), "white")
    sheet.paste(grid, (0, TITLE_H))
    draw = ImageDraw.Draw(sheet)
    who = role or ("both hands" if kind.pair is not None else "")
    draw.text((10, 6), f"{kind.name}", fill="black", font=label_font(20))
    draw.text((10, 32), f"{kind.id}, {hand_name}{', ' + who if who else ''}", fill=(90, 90, 90), font=label_font(14))
    return sheet


def contact_sheet(kinds, hand_name: str, library_vectors, *, columns: int = 5, tile: int = 220, progress=None):
    """PIL image: every type as a labelled cell (stretch | contract, palm side and side views)."""
    from PIL import Image, ImageDraw

    from typetele.library.taxonomy import CATEGORY_TITLES

    kinds = list(kinds)
    rows = (len(kinds) + columns - 1) // columns
    label = 44
    cell_w, cell_h = 2 * tile, 2 * (tile + LABEL_H) + label
    sheet = Image.new("RGB", (columns * cell_w, rows * cell_h), "white")
    draw = ImageDraw.Draw(sheet)
    iterator = progress(kinds) if progress else kinds
    for i, kind in enumerate(iterator):
        grid = _panel_grid(type_images(kind, hand_name, library_vectors, size=tile), label_size=11)
        x, y = (i % columns) * cell_w, (i // columns) * cell_h
        sheet.paste(grid, (x, y + label))
        draw.rectangle([x, y, x + cell_w - 1, y + cell_h - 1], outline=(200, 200, 200))
        draw.text((x + 6, y + 4), kind.name, fill="black", font=label_font(15))
        draw.text(
            (x + 6, y + 24), f"{CATEGORY_TITLES[kind.category]} | {kind.id}", fill=(110, 110, 110), font=label_font(11)
        )
    return sheet
