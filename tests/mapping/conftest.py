"""Types and calibrations built in memory for the mapping tests."""

from __future__ import annotations

from typing import Any

import pytest

from typetele.devices.synthetic_hand import SyntheticHand
from typetele.library import TypeLibrary, parse_type
from typetele.mapping.calibration import Calibration, HandCalibration
from typetele.robots import load_hand

HANDS = ("leap_left", "leap_right")


def posture(hand: str, stretch_frac: float, contract_frac: float) -> dict[str, dict[str, float]]:
    model = load_hand(hand)
    lo, hi = model.joint_limits[:, 0], model.joint_limits[:, 1]
    s, c = lo + stretch_frac * (hi - lo), lo + contract_frac * (hi - lo)
    return {"stretch": model.mapping(s), "contract": model.mapping(c)}


def make_type(
    type_id: str,
    *,
    stretch_frac: float = 0.3,
    contract_frac: float = 0.8,
    finger_roles: dict[str, str] | None = None,
) -> Any:
    return parse_type(
        {
            "id": type_id,
            "name": type_id.replace("_", " ").title(),
            "category": "general_grasp",
            "description": "test type",
            "attributes": {
                "hand_posture": "test",
                "object_categories": ["test"],
                "contact_parts": ["fingertips"],
                "part_geometry": ["sphere"],
                "grasp_direction": "top",
                "purpose": ["testing"],
            },
            "roles": {
                "hand": {
                    "finger_roles": finger_roles or {},
                    "postures": {h: posture(h, stretch_frac, contract_frac) for h in HANDS},
                }
            },
        }
    )


@pytest.fixture(scope="session")
def type_factory() -> Any:
    """``make_type(type_id, stretch_frac=..., contract_frac=..., finger_roles=...)``."""
    return make_type


@pytest.fixture(scope="session")
def library() -> TypeLibrary:
    return TypeLibrary(
        [
            make_type("power_grasp"),
            make_type(
                "tip_pinch", stretch_frac=0.2, contract_frac=0.6, finger_roles={"middle": "fixed", "ring": "little"}
            ),
            make_type("hook_grasp", stretch_frac=0.5, contract_frac=0.1),
        ]
    )


@pytest.fixture(scope="session")
def hands() -> dict[str, SyntheticHand]:
    return {"left": SyntheticHand(side="left"), "right": SyntheticHand(side="right", seed=1)}


@pytest.fixture(scope="session")
def calibration(hands: dict[str, SyntheticHand]) -> Calibration:
    return Calibration(
        operator="tester",
        hands={s: HandCalibration(stretch=h.fingertips(0.0), contract=h.fingertips(1.0)) for s, h in hands.items()},
    )
