"""``typetele hw ...``: real hardware. ``doctor`` checks devices; ``emulate`` runs device emulators."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import print_json, wrap_errors

app = typer.Typer(no_args_is_help=True)
emulate_app = typer.Typer(no_args_is_help=True)
app.add_typer(emulate_app, name="emulate", help="Emulated devices to test a set-up without the hardware.")


def _ids(text: str, option: str) -> list[int]:
    from typetele.errors import TypeteleError

    try:
        ids = [int(part) for part in text.split(",") if part.strip()]
    except ValueError as exc:
        raise TypeteleError(f"{option} takes motor IDs separated by commas (e.g. 3,7), got {text!r}") from exc
    if any(not 0 <= i <= 252 for i in ids):
        raise TypeteleError(f"{option}: motor IDs are 0-252, got {text!r}")
    return ids


def _errors(text: str) -> dict[int, int]:
    """``"3"``, ``"3:overload"``, ``"3:overload,5:overheating"`` -> ID -> Hardware Error Status bits."""
    from typetele.devices.leap.control_table import HARDWARE_ERROR_BITS
    from typetele.errors import UnknownNameError

    by_name = {name: 1 << bit for bit, name in HARDWARE_ERROR_BITS.items()}
    out: dict[int, int] = {}
    for part in (p.strip() for p in text.split(",") if p.strip()):
        dxl_id, _, name = part.partition(":")
        name = name or "overload"
        if name not in by_name:
            raise UnknownNameError("hardware error", name, by_name)
        (motor,) = _ids(dxl_id, "--error")
        out[motor] = out.get(motor, 0) | by_name[name]
    return out


@emulate_app.command("leap")
@wrap_errors
def emulate_leap(
    port_file: Path = typer.Option(..., "--port-file", help="Write the emulator's serial port (a pty) here."),
    missing: str = typer.Option("", "--missing", help="Motor IDs that do not answer, e.g. 7 or 7,9."),
    error: str = typer.Option("", "--error", help="Motors with a latched hardware error: ID[:NAME],... (NAME: "
                              "overload, overheating, electrical_shock, motor_encoder, input_voltage)."),
    return_delay: int = typer.Option(0, "--return-delay", min=0, max=254,
                                     help="Return Delay Time register of every motor (2 us units; factory 250)."),
    seconds: float = typer.Option(0.0, "--seconds", help="Stop after this long (0: until Ctrl-C or SIGTERM)."),
) -> None:
    """An emulated LEAP hand (16 Dynamixel motors, Protocol 2.0, 4 Mbaud) on a pseudo-terminal."""
    import os
    import signal
    import threading

    from typetele.devices.leap.emulator import EmulatedLeapHand

    hand = EmulatedLeapHand(missing=_ids(missing, "--missing"), hardware_errors=_errors(error),
                            return_delay=return_delay)
    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: done.set())
    with hand:
        assert hand.port is not None
        tmp = port_file.with_name(port_file.name + ".tmp")
        tmp.write_text(hand.port + "\n")
        os.replace(tmp, port_file)  # readers see the whole path or nothing
        typer.echo(f"emulated LEAP hand on {hand.port}: motors {', '.join(str(m.id) for m in hand.motors)}; "
                   "Ctrl-C to stop", err=True)
        try:
            done.wait(seconds if seconds > 0 else None)
        except KeyboardInterrupt:
            pass
        finally:
            signal.signal(signal.SIGTERM, previous)
            try:
                if port_file.read_text().strip() == hand.port:
                    port_file.unlink()
            except OSError:
                pass


@app.command("doctor")
@wrap_errors
def doctor(
    leap: list[str] = typer.Option(None, "--leap", help="A LEAP hand's serial port (repeat for more)."),
    rig: Path = typer.Option(None, "--rig", help="A rig file (TOML): check every device in it."),
    reboot: bool = typer.Option(False, "--reboot", help="REBOOT motors that report a hardware error."),
    read_seconds: float = typer.Option(1.0, "--read-seconds", help="How long to measure the read rate, s."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line: {\"devices\": [...]}."),
) -> None:
    """Check devices: motors found, error bits, latency timer, return delay, read rate; arm and camera reachable.

    Exits with 1 when a device is not ok.
    """
    from typetele.devices.doctor import doctor_leap, doctor_rig
    from typetele.errors import TypeteleError

    if not leap and rig is None:
        raise TypeteleError("hw doctor needs --leap PORT or --rig FILE")
    report: dict = {"devices": []}
    if rig is not None:
        from typetele.devices.rig_file import load_rig

        report = doctor_rig(load_rig(rig), reboot=reboot, read_seconds=read_seconds)
    if leap:
        report["devices"] += doctor_leap(list(leap), reboot=reboot, read_seconds=read_seconds)["devices"]
    for device in report["devices"]:
        mark = "ok " if device["ok"] else "BAD"
        rate = f"{device['read_hz']:.0f} Hz" if device.get("read_hz") else "-"
        typer.echo(f"[{mark}] {device['kind']:<12} {device['port']}  read {rate}", err=json_output)
        extra = []
        if device["kind"] == "leap":
            extra.append(f"motors found {len(device['motors_found'])}, latency timer {device['latency_timer']}")
            if device["rebooted"]:
                extra.append(f"rebooted motor(s) {', '.join(map(str, device['rebooted']))}")
        for line in [*extra, *device["errors"], *device.get("warnings", [])]:
            typer.echo(f"      {line}", err=json_output)
    if json_output:
        print_json(report)
    if not all(device["ok"] for device in report["devices"]):
        raise typer.Exit(code=1)
