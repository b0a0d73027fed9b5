"""Finger names shared by human hands and robot hands."""

from __future__ import annotations

from typing import Literal

Finger = Literal["thumb", "index", "middle", "ring", "little"]
FINGERS: tuple[Finger, ...] = ("thumb", "index", "middle", "ring", "little")
Side = Literal["left", "right"]
SIDES: tuple[Side, ...] = ("left", "right")
