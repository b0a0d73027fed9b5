import json

import numpy as np
import pytest

from typetele.devices import HandFrame, SyntheticHand, SyntheticHandInput, write_stream
from typetele.devices.synthetic_hand import calibration_script
from typetele.mapping import (
    Calibration,
    CalibrationError,
    CalibrationSchedule,
    HandCalibration,
    calibrate_frames,
    record_calibration,
    still_mean,
)


def test_save_and_load_round_trip(tmp_path, calibration):
    path = calibration.save(tmp_path / "ops" / "tester.json")
    back = Calibration.load(path)
    assert back.operator == "tester" and back.sides == ("left", "right")
    for side in ("left", "right"):
        np.testing.assert_allclose(back.hands[side].stretch, calibration.hands[side].stretch, atol=1e-6)
        np.testing.assert_allclose(back.hands[side].contract, calibration.hands[side].contract, atol=1e-6)


def test_degenerate_finger_is_refused_naming_it():
    hand = SyntheticHand()
    contract = hand.fingertips(1.0)
    contract[2] = hand.fingertips(0.0)[2] + 0.002  # middle finger barely moved
    with pytest.raises(CalibrationError, match=r"right hand, middle: .* 3\.5 mm apart|right hand, middle: .*mm apart"):
        Calibration(operator="x", hands={"right": HandCalibration(stretch=hand.fingertips(0.0), contract=contract)})


def test_nan_is_refused_naming_finger_and_pose():
    hand = SyntheticHand()
    stretch = hand.fingertips(0.0)
    stretch[4, 1] = np.nan
    with pytest.raises(CalibrationError, match="left hand, little: the stretch position is not a number"):
        Calibration(operator="x", hands={"left": HandCalibration(stretch=stretch, contract=hand.fingertips(1.0))})


def test_bad_files_name_the_field(tmp_path, calibration):
    data = calibration.as_dict()
    del data["hands"]["right"]["contract"]["ring"]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError, match=r"bad.json: field 'hands.right.contract'"):
        Calibration.load(path)
    with pytest.raises(CalibrationError, match="typetele calibrate"):
        Calibration.load(tmp_path / "missing.json")
    data = calibration.as_dict()
    data["hands"]["left"]["contract"] = data["hands"]["left"]["stretch"]
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError, match=r"bad\.json: left hand, thumb"):
        Calibration.load(path)


def test_still_mean_rejects_moving_frames():
    rng = np.random.default_rng(0)
    base = SyntheticHand().fingertips(0.0)
    times = np.arange(50) * 0.01
    tips = np.repeat(base[None], 50, axis=0) + rng.normal(0, 1e-5, (50, 5, 3))
    tips[20:25] += np.linspace(0, 0.05, 5)[:, None, None]  # a jerk in the middle
    mean = still_mean(tips, times)
    np.testing.assert_allclose(mean, base, atol=2e-4)
    moving = np.repeat(base[None], 50, axis=0) + (times * 0.5)[:, None, None]  # 0.5 m/s drift
    with pytest.raises(CalibrationError, match="the hand moved"):
        still_mean(moving, times)


def synthetic_frames(schedule: CalibrationSchedule, rate_hz: float = 100.0, **hand_kw) -> list[HandFrame]:
    source = SyntheticHandInput(
        calibration_script(schedule.settle_s, schedule.window_s),
        left=SyntheticHand(side="left", **hand_kw),
        right=SyntheticHand(side="right", **hand_kw),
    )
    n = int(schedule.total_s * rate_hz) + 1
    return [source.frame_at(i / rate_hz) for i in range(n)]


def test_calibrate_from_a_recorded_stream_with_tremor(tmp_path):
    schedule = CalibrationSchedule(settle_s=0.5, window_s=0.5)
    frames = synthetic_frames(schedule, tremor_m=0.0002, seed=4)
    from typetele.devices import read_stream

    frames = read_stream(write_stream(tmp_path / "cal.jsonl", frames))
    cal = calibrate_frames(frames, operator="ana", schedule=schedule)
    hand = SyntheticHand(side="right")
    np.testing.assert_allclose(cal.hands["right"].stretch, hand.fingertips(0.0), atol=3e-4)
    np.testing.assert_allclose(cal.hands["right"].contract, hand.fingertips(1.0), atol=3e-4)


def test_a_stream_without_a_contracted_pose_is_refused():
    schedule = CalibrationSchedule(settle_s=0.2, window_s=0.2)
    still = SyntheticHandInput(lambda t: (np.zeros(5), np.zeros(5)))
    frames = [still.frame_at(i / 100) for i in range(int(schedule.total_s * 100) + 1)]
    with pytest.raises(CalibrationError, match=r"left hand, thumb: stretch and contract fingertips are only 0\.0 mm"):
        calibrate_frames(frames, schedule=schedule)


def test_live_procedure_prompts_and_records_on_a_fake_clock():
    clock = [0.0]
    schedule = CalibrationSchedule(settle_s=0.3, window_s=0.2)
    source = SyntheticHandInput(calibration_script(0.3, 0.2), clock=lambda: clock[0])
    source.start()
    prompts: list[str] = []

    def sleep(dt: float) -> None:
        clock[0] += dt

    frames = record_calibration(source, schedule=schedule, prompt=prompts.append, clock=lambda: clock[0], sleep=sleep)
    assert any("STRETCHED" in p for p in prompts) and any("CONTRACT" in p for p in prompts)
    cal = calibrate_frames(frames, schedule=schedule)
    np.testing.assert_allclose(cal.hands["left"].contract, SyntheticHand(side="left").fingertips(1.0), atol=1e-9)
