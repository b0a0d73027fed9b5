"""``typetele calibrate`` and ``typetele map``: the operator's calibration and the live mapping.

Plain functions; :mod:`typetele.cli.main` registers them on the root app.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import typer

from typetele.cli.common import (
    check_options,
    file_path,
    non_negative,
    one_of,
    port_number,
    positive,
    print_json,
    user_errors,
)
from typetele.errors import TypeteleError, UnknownNameError

SOURCES = ("rokoko", "synthetic", "replay")
MAPPERS = ("typetele", "dex-retargeting")
SIDE_CHOICES = {"both": ("left", "right"), "left": ("left",), "right": ("right",)}


_hands_option = one_of(*SIDE_CHOICES)


def _sides(hands: str) -> tuple[str, ...]:
    if hands not in SIDE_CHOICES:
        raise UnknownNameError("--hands value", hands, SIDE_CHOICES)
    return SIDE_CHOICES[hands]


def open_source(
    source: str,
    *,
    file: Path | None,
    host: str,
    port: int,
    actor: str | None,
    script: Any,
    tremor_mm: float = 0.0,
    loop: bool = False,
) -> Any:
    """The :class:`~typetele.devices.HandInput` named by ``--source`` (not started)."""
    if source == "rokoko":
        from typetele.devices.rokoko import RokokoReceiver

        return RokokoReceiver(host=host, port=port, actor=actor)
    if source == "synthetic":
        from typetele.devices.synthetic_hand import SyntheticHand, SyntheticHandInput

        return SyntheticHandInput(
            script,
            left=SyntheticHand(side="left", tremor_m=tremor_mm / 1000, seed=1),
            right=SyntheticHand(side="right", tremor_m=tremor_mm / 1000, seed=2),
        )
    if source == "replay":
        from typetele.devices.replay import ReplayInput

        if file is None:
            raise TypeteleError("--source replay needs --file STREAM.jsonl (a recorded hand stream)")
        return ReplayInput(file, loop=loop)
    raise UnknownNameError("--source", source, SOURCES)


def calibrate(
    out: Path = typer.Option(..., "--out", help="Calibration file to write (JSON)."),
    source: str = typer.Option("rokoko", help=f"Hand input: {', '.join(SOURCES)}."),
    file: Path | None = typer.Option(None, help="Recorded hand stream for --source replay."),
    operator: str = typer.Option("operator", help="Who is calibrated (stored in the file)."),
    hands: str = typer.Option("both", help="Hands to calibrate: both, left, right."),
    settle: float = typer.Option(2.0, help="Seconds to take each pose before recording."),
    window: float = typer.Option(1.0, help="Seconds recorded per pose (moving frames are left out)."),
    host: str = typer.Option(
        "127.0.0.1", "--host", help="Rokoko: address to listen on (0.0.0.0: every interface, for Studio on another PC)."
    ),
    port: int = typer.Option(14043, help="Rokoko: UDP port of Studio's custom streaming."),
    actor: str | None = typer.Option(
        None, "--actor", metavar="NAME", help="Rokoko: actor name (default: the first whose meta says it has gloves)."
    ),
    record: Path | None = typer.Option(None, help="Also save the captured stream here (to replay later)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the result."),
) -> None:
    """Record the operator's stretched and contracted hands and save the calibration."""
    check_options(("--out", out, file_path), ("--source", source, one_of(*SOURCES)), ("--hands", hands, _hands_option),
                  ("--settle", settle, non_negative), ("--window", window, positive), ("--port", port, port_number),
                  ("--record", record, file_path))
    with user_errors():
        _calibrate(out, source, file, operator, hands, settle, window, host, port, actor, record, json_output)


def _calibrate(
    out: Path,
    source: str,
    file: Path | None,
    operator: str,
    hands: str,
    settle: float,
    window: float,
    host: str,
    port: int,
    actor: str | None,
    record: Path | None,
    json_output: bool,
) -> None:
    import numpy as np

    from typetele.devices.replay import read_stream, write_stream
    from typetele.devices.synthetic_hand import calibration_script
    from typetele.mapping.calibration import CalibrationSchedule, calibrate_frames, record_calibration
    from typetele.robots.fingers import FINGERS

    sides = _sides(hands)
    schedule = CalibrationSchedule(settle_s=settle, window_s=window)
    if source == "replay":
        if file is None:
            raise TypeteleError("--source replay needs --file STREAM.jsonl (a recorded hand stream)")
        frames = read_stream(file)
    else:
        device = open_source(
            source, file=file, host=host, port=port, actor=actor, script=calibration_script(settle, window)
        )
        device.start()
        try:
            frames = record_calibration(device, schedule=schedule, prompt=lambda text: typer.echo(f"  {text}"))
        finally:
            device.stop()
        if record is not None:
            write_stream(record, frames)
            typer.echo(f"stream saved to {record} ({len(frames)} frames)")
    calibration = calibrate_frames(frames, operator=operator, schedule=schedule, sides=sides)
    calibration.save(out)
    spans: dict[str, dict[str, float]] = {}
    for side, hand in calibration.hands.items():
        mm = np.linalg.norm(hand.contract - hand.stretch, axis=1) * 1000
        spans[side] = {f: round(float(v), 1) for f, v in zip(FINGERS, mm, strict=True)}
        typer.echo(f"{side:>5} stretch-to-contract (mm): " + "  ".join(f"{f} {v:.0f}" for f, v in spans[side].items()))
    typer.echo(f"calibration of {operator!r} saved to {out}")
    if json_output:
        print_json({"out": str(out), "operator": operator, "frames": len(frames), "span_mm": spans})


def map_hands(
    type_id: str = typer.Option(..., "--type", help="Manipulation type id (see `typetele library list`)."),
    calibration: Path = typer.Option(..., "--calibration", help="Calibration file from `typetele calibrate`."),
    source: str = typer.Option("rokoko", help=f"Hand input: {', '.join(SOURCES)}."),
    file: Path | None = typer.Option(None, help="Recorded hand stream for --source replay."),
    mapper: str = typer.Option("typetele", help=f"Mapper: {', '.join(MAPPERS)}."),
    library: list[Path] = typer.Option([], "--library", help="Extra type library folder (repeatable)."),
    duration: float = typer.Option(10.0, help="Seconds to run (0: until Ctrl-C)."),
    rate: float = typer.Option(5.0, help="Lines shown per second."),
    host: str = typer.Option(
        "127.0.0.1", "--host", help="Rokoko: address to listen on (0.0.0.0: every interface, for Studio on another PC)."
    ),
    port: int = typer.Option(14043, help="Rokoko: UDP port of Studio's custom streaming."),
    actor: str | None = typer.Option(
        None, "--actor", metavar="NAME", help="Rokoko: actor name (default: the first whose meta says it has gloves)."
    ),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the last targets."),
) -> None:
    """Map the hand input through a type and show live ratios and joint targets."""
    check_options(("--source", source, one_of(*SOURCES)), ("--mapper", mapper, one_of(*MAPPERS)),
                  ("--duration", duration, non_negative), ("--rate", rate, positive), ("--port", port, port_number))
    with user_errors():
        _map(type_id, calibration, source, file, mapper, library, duration, rate, host, port, actor, json_output)


def build_mapper(mapper: str, type_id: str, calibration: Path, library: list[Path]) -> Any:
    """The :class:`~typetele.mapping.base.HandMapper` named by ``--mapper``, set to ``type_id``."""
    from typetele.library import TypeLibrary
    from typetele.mapping.calibration import Calibration

    types = TypeLibrary.load(user_dirs=library or None)
    types.get(type_id)  # an unknown id fails here, with close matches
    cal = Calibration.load(calibration)
    hands = {s: f"leap_{s}" for s in cal.sides}
    if mapper == "typetele":
        from typetele.mapping.interpolation import InterpolationMapper

        return InterpolationMapper(types, cal, hands=hands, type_id=type_id)
    if mapper == "dex-retargeting":
        from typetele.mapping.retargeting import VectorRetargetingMapper

        out = VectorRetargetingMapper(hands=hands)
        out.set_type(type_id)
        return out
    raise UnknownNameError("--mapper", mapper, MAPPERS)


def _map(
    type_id: str,
    calibration: Path,
    source: str,
    file: Path | None,
    mapper_name: str,
    library: list[Path],
    duration: float,
    rate: float,
    host: str,
    port: int,
    actor: str | None,
    json_output: bool,
) -> None:
    import numpy as np

    from typetele.devices.synthetic_hand import sweep_script

    mapper = build_mapper(mapper_name, type_id, calibration, library)
    device = open_source(source, file=file, host=host, port=port, actor=actor, script=sweep_script(), loop=True)
    last: dict[str, Any] | None = None
    device.start()
    start = time.monotonic()
    try:
        while duration <= 0 or time.monotonic() - start < duration:
            frame = device.latest()
            status = device.status()
            if frame is None or status.stale:
                typer.echo(f"waiting for {source} hand input (frames {status.frames}, dropped {status.dropped})")
            else:
                targets = mapper.map(frame)
                last = {"type": type_id, "mapper": mapper.name}
                for side in mapper.sides:
                    q = targets.hand(side)
                    names = mapper.joint_names(side)
                    entry: dict[str, Any] = {"joints": dict(zip(names, np.round(q, 4).tolist(), strict=True))}
                    line = f"{side:>5} q=[{' '.join(f'{v:+.2f}' for v in q)}]"
                    if targets.ratios is not None:
                        r = targets.ratios[0 if side == "left" else 1]
                        entry["ratios"] = np.round(r, 4).tolist()
                        line = f"{side:>5} r=[{' '.join(f'{v:.2f}' for v in r)}]" + line[5:]
                    last[side] = entry
                    typer.echo(line)
            time.sleep(1.0 / rate)
    except KeyboardInterrupt:
        pass
    finally:
        device.stop()
    if json_output:
        if last is None:
            raise TypeteleError(f"no hand input arrived from {source} in {duration:.1f} s")
        print_json(last)
