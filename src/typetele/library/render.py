"""Pictures of postures: one type side by side (stretch, contract) and a labelled gallery."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from typetele.library.posture_scene import build_posture_scene, object_for_hand
from typetele.library.schema import ManipulationType

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class View:
    """Free-camera parameters in the palm frame (deg, m)."""

    azimuth: float
    elevation: float
    distance: float
    lookat: tuple[float, float, float]


# Views from below the palm and the thumb side, where closures are easiest to read.
VIEWS: dict[str, View] = {
    "leap": View(azimuth=120.0, elevation=35.0, distance=0.38, lookat=(0.03, -0.01, -0.06)),
    "allegro": View(azimuth=160.0, elevation=-10.0, distance=0.42, lookat=(0.0, 0.0, 0.06)),
    "shadow": View(azimuth=90.0, elevation=-10.0, distance=0.45, lookat=(0.0, -0.02, 0.1)),
    "inspire": View(azimuth=180.0, elevation=-10.0, distance=0.42, lookat=(0.0, 0.0, 0.1)),
}


def _ensure_gl() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


def render_postures(
    hand_name: str,
    postures: Sequence[FloatArray],
    kind: ManipulationType | None = None,
    role: str | None = None,
    *,
    width: int = 360,
    height: int = 360,
) -> list[npt.NDArray[np.uint8]]:
    """(height, width, 3) RGB images of ``hand_name`` in each posture, with the type's design objects."""
    _ensure_gl()
    import mujoco

    from typetele.robots.hands import load_hand

    hand = load_hand(hand_name)
    objects = []
    if kind is not None:
        chosen = kind.roles[role] if role else kind.role_for(hand.spec.side)
        objects = [object_for_hand(o, hand) for o in chosen.objects]
    scene = build_posture_scene(hand_name, objects, for_render=True)
    view = VIEWS.get(hand.spec.family, VIEWS["leap"])
    camera = mujoco.MjvCamera()
    camera.azimuth, camera.elevation, camera.distance = view.azimuth, view.elevation, view.distance
    lookat = np.array(view.lookat)
    if hand.spec.side == "left" and hand.spec.family == "leap":
        lookat[1] = -lookat[1]
        camera.azimuth = -view.azimuth  # the mirror image of the right hand's view
    camera.lookat[:] = lookat
    option = mujoco.MjvOption()
    option.geomgroup[:] = [1, 1, 1, 0, 0, 0]
    images = []
    with mujoco.Renderer(scene.model, height, width) as renderer:
        for q in postures:
            scene.pose(q)
            renderer.update_scene(scene.data, camera, scene_option=option)
            images.append(renderer.render().copy())
    return images


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # older Pillow
        return ImageFont.load_default()


def type_sheet(kind: ManipulationType, hand_name: str, library_vectors, role: str | None = None):
    """PIL image: stretch and contract side by side with a title."""
    from PIL import Image, ImageDraw

    vectors = library_vectors(kind.id, hand_name, role)
    stretch, contract = render_postures(hand_name, [vectors.stretch, vectors.contract], kind, role)
    h, w, _ = stretch.shape
    sheet = Image.new("RGB", (2 * w, h + 56), "white")
    sheet.paste(Image.fromarray(stretch), (0, 56))
    sheet.paste(Image.fromarray(contract), (w, 56))
    draw = ImageDraw.Draw(sheet)
    draw.text(
        (10, 6), f"{kind.name}  ({kind.id}, {hand_name}{', ' + role if role else ''})", fill="black", font=_font(18)
    )
    draw.text((10, 32), "stretch", fill=(90, 90, 90), font=_font(15))
    draw.text((w + 10, 32), "contract", fill=(90, 90, 90), font=_font(15))
    return sheet


def contact_sheet(kinds, hand_name: str, library_vectors, *, columns: int = 5, tile: int = 220, progress=None):
    """PIL image: every type as a labelled tile (stretch | contract), grouped by category order."""
    from PIL import Image, ImageDraw

    from typetele.library.taxonomy import CATEGORY_TITLES

    kinds = list(kinds)
    rows = (len(kinds) + columns - 1) // columns
    label = 44
    cell_w, cell_h = 2 * tile, tile + label
    sheet = Image.new("RGB", (columns * cell_w, rows * cell_h), "white")
    draw = ImageDraw.Draw(sheet)
    iterator = progress(kinds) if progress else kinds
    for i, kind in enumerate(iterator):
        vectors = library_vectors(kind.id, hand_name)
        images = render_postures(hand_name, [vectors.stretch, vectors.contract], kind, width=tile, height=tile)
        x, y = (i % columns) * cell_w, (i // columns) * cell_h
        for k, image in enumerate(images):
            sheet.paste(Image.fromarray(image), (x + k * tile, y + label))
        draw.rectangle([x, y, x + cell_w - 1, y + cell_h - 1], outline=(200, 200, 200))
        draw.text((x + 6, y + 4), kind.name, fill="black", font=_font(15))
        draw.text(
            (x + 6, y + 24), f"{CATEGORY_TITLES[kind.category]} | {kind.id}", fill=(110, 110, 110), font=_font(11)
        )
    return sheet
