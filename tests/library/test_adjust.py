"""Type adjustment: the chosen fingertip moves by the offset, the rest stay, the result validates."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.errors import TypeteleError
from typetele.kinematics import FingertipFK
from typetele.library import TypeLibrary
from typetele.library.adjust import FingertipOffset, adjust_posture, adjust_type
from typetele.robots import load_hand


def test_adjusting_one_fingertip_moves_it_by_the_offset_and_keeps_the_others() -> None:
    library = TypeLibrary.load([])
    hand = load_hand("leap_right")
    fk = FingertipFK(hand)
    q = library.vectors("tip_pinch", "leap_right").contract
    before = fk.positions(q)
    q_new, residual = adjust_posture(
        "leap_right", q, [FingertipOffset(finger="index", translation=(0, 0.01, 0), frame="palm")]
    )
    after = fk.positions(q_new)
    assert residual < 1e-3
    np.testing.assert_allclose(after[1] - before[1], [0, 0.01, 0], atol=1e-3)
    others = [i for i in range(len(hand.fingers)) if i != 1]
    np.testing.assert_allclose(after[others], before[others], atol=1e-3)
    # warm start keeps the rest of the posture close to the original
    assert np.abs(q_new - q).max() < 0.6


def test_adjusted_type_mirrors_onto_the_left_hand_and_validates(tmp_path) -> None:
    library = TypeLibrary.load([])
    offset = FingertipOffset(finger="thumb", translation=(0.0, 0.004, 0.006), frame="tip")
    kind = adjust_type(library, "power_sphere_grasp", [offset], new_id="power_sphere_big", which="contract")
    assert kind.id == "power_sphere_big" and set(kind.hands) >= {"leap_left", "leap_right"}
    extended = library.with_type(kind)
    extended.validate_models()
    right = extended.vectors("power_sphere_big", "leap_right").contract
    left = extended.vectors("power_sphere_big", "leap_left").contract
    np.testing.assert_allclose(left, right, atol=1e-3)


def test_unreachable_adjustment_is_refused() -> None:
    q = TypeLibrary.load([]).vectors("tip_pinch", "leap_right").contract
    with pytest.raises(TypeteleError, match="out of reach"):
        adjust_posture("leap_right", q, [FingertipOffset(finger="index", translation=(0.3, 0, 0), frame="palm")])


def test_cli_writes_a_user_type(tmp_path) -> None:
    result = CliRunner().invoke(
        app,
        [
            "library",
            "adjust",
            "tip_pinch",
            "--finger",
            "index",
            "--offset",
            "0,0.005,0",
            "--frame",
            "palm",
            "--new-id",
            "tip_pinch_wide",
            "--out",
            str(tmp_path),
        ],
    )
    assert result.exit_code == 0, result.output
    library = TypeLibrary.load([tmp_path])
    assert "tip_pinch_wide" in library
    library.validate_models(["leap_right"])
