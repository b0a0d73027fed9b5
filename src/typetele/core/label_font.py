"""The font the project's pictures label themselves with (Pillow's default, scalable where Pillow can)."""

from __future__ import annotations


def label_font(size: int):
    """Pillow's default font at ``size`` px (its fixed bitmap font on a Pillow too old to scale it)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # older Pillow
        return ImageFont.load_default()
