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


def _landing_error_mm(kind_q: np.ndarray, q: np.ndarray, finger: str, translation: tuple[float, float, float]) -> float:
    """How far ``finger``'s tip in ``kind_q`` is from its place in ``q`` moved by ``translation`` (palm frame), mm."""
    hand = load_hand("leap_right")
    fk = FingertipFK(hand)
    i = hand.fingers.index(finger)
    target = fk.positions(q)[i] + np.asarray(translation)
    return float(np.linalg.norm(fk.positions(kind_q)[i] - target) * 1000)


def test_a_reachable_adjustment_reports_its_small_residual() -> None:
    from typetele.library.adjust import adjust_type_report

    library = TypeLibrary.load([])
    offset = FingertipOffset(finger="index", translation=(0.0, 0.005, 0.0), frame="palm")
    adjusted = adjust_type_report(library, "tip_pinch", [offset], new_id="tip_pinch_wide")
    residuals = adjusted.residuals[("hand", "leap_right", "contract")]
    assert set(residuals) == {"index"} and ("hand", "leap_left", "contract") in adjusted.residuals
    q = library.vectors("tip_pinch", "leap_right").contract
    new_q = library.with_type(adjusted.kind).vectors("tip_pinch_wide", "leap_right").contract
    measured = _landing_error_mm(new_q, q, "index", offset.translation)
    assert residuals["index"] * 1000 == pytest.approx(measured, abs=1e-3)
    assert residuals["index"] < 2e-4 and adjusted.residual >= residuals["index"]


def test_an_adjustment_that_lands_beyond_the_tolerance_is_refused_naming_finger_and_residual() -> None:
    """A 3 mm request on the curved-handle thumb lands about 1.4 mm off: under the old 2 mm gate, over 1 mm."""
    library = TypeLibrary.load([])
    offset = FingertipOffset(finger="thumb", translation=(0.003, 0.0, 0.0), frame="palm")
    with pytest.raises(TypeteleError) as caught:
        adjust_type(library, "curved_handle_grasp", [offset], new_id="curved_wide")
    message = str(caught.value)
    assert "thumb" in message and "1.00 mm" in message and " mm from its target" in message
    # a stated, larger tolerance accepts it and the residual it reports is the real landing error
    from typetele.library.adjust import adjust_type_report

    adjusted = adjust_type_report(library, "curved_handle_grasp", [offset], new_id="curved_wide", tolerance=2.5e-3)
    residual = adjusted.residuals[("hand", "leap_right", "contract")]["thumb"]
    q = library.vectors("curved_handle_grasp", "leap_right").contract
    new_q = library.with_type(adjusted.kind).vectors("curved_wide", "leap_right").contract
    assert 1.0 < residual * 1000 == pytest.approx(_landing_error_mm(new_q, q, "thumb", offset.translation), abs=1e-3)
    assert f"{residual * 1000:.2f} mm" in message


def test_cli_prints_the_residual_and_refuses_beyond_its_tolerance(tmp_path) -> None:
    runner = CliRunner()
    args = ["library", "adjust", "curved_handle_grasp", "--finger", "thumb", "--offset", "0.003,0,0",
            "--frame", "palm", "--new-id", "curved_wide", "--out", str(tmp_path)]
    refused = runner.invoke(app, args)
    assert refused.exit_code == 2
    assert len(refused.output.strip().splitlines()) == 1 and "thumb" in refused.output and "tolerance" in refused.output
    assert not (tmp_path / "curved_wide.json").exists()
    accepted = runner.invoke(app, [*args, "--tolerance", "2.5"])
    assert accepted.exit_code == 0, accepted.output
    lines = [line for line in accepted.output.splitlines() if line.startswith("residual leap_right")]
    assert len(lines) == 1 and "thumb 1." in lines[0] and "tolerance 2.50 mm" in lines[0]
    assert (tmp_path / "curved_wide.json").exists()
