"""Robot models: the hand registry, the Kinova Gen3 arm, and where their files come from."""

from __future__ import annotations

from typetele.robots.fingers import FINGERS, SIDES, Finger, Side
from typetele.robots.hands import HANDS, HandModel, HandSpec, hand_spec, load_hand

__all__ = ["FINGERS", "HANDS", "SIDES", "Finger", "HandModel", "HandSpec", "Side", "hand_spec", "load_hand"]
