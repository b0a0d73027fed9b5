"""``typetele robot-station``: serve the robot (simulated or a rig) to an operator station over ZeroMQ."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import file_path, folder_path, non_negative, positive, print_json, wrap_errors


def _check_robot(value: str) -> str:
    if value != "sim" and not Path(value).is_file():
        raise typer.BadParameter(f"{value!r} is neither 'sim' nor a rig file (TOML) that exists")
    return value


def _check_task(value: str | None) -> str | None:
    if value is not None:
        from typetele.errors import UnknownNameError
        from typetele.sim.tasks import TASKS

        if value not in TASKS:
            raise typer.BadParameter(str(UnknownNameError("task", value, TASKS)))
    return value


def _write_ready(path: Path, url: str) -> None:
    import os

    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(url + "\n")
    os.replace(tmp, path)  # readers see the whole address or nothing


@wrap_errors
def robot_station(
    robot: str = typer.Option("sim", "--robot", callback=_check_robot,
                              help="sim (the simulated robot in real time) or a rig file (TOML)."),
    bind: str = typer.Option("tcp://127.0.0.1:5555", "--bind",
                             help="Where to take commands, tcp://HOST:PORT (streams on PORT+1; port 0: free ports)."),
    token: str = typer.Option(None, "--token", envvar="TYPETELE_LINK_TOKEN", show_envvar=True,
                              help="Shared secret the operator must present; required off loopback."),
    task: str = typer.Option(None, "--task", callback=_check_task, help="Simulated scene: a task name (default: "
                             "the bare robot)."),
    seed: int = typer.Option(0, "--seed", min=0, help="Places the scene's objects."),
    camera: bool = typer.Option(True, "--camera/--no-camera", help="Stream the RGB-D camera."),
    width: int = typer.Option(640, "--width", min=16, max=4096, help="Simulated camera width, px."),
    height: int = typer.Option(480, "--height", min=16, max=4096, help="Simulated camera height, px."),
    camera_hz: float = typer.Option(15.0, "--camera-hz", callback=positive, help="Camera frames per second."),
    state_hz: float = typer.Option(100.0, "--state-hz", callback=positive, help="Robot state messages per second."),
    watchdog: float = typer.Option(0.2, "--watchdog", callback=positive,
                                   help="Silence from the operator that stops the arms, s."),
    fake_arms: bool = typer.Option(False, "--fake-arms", help="A rig's arms from the Kortex bridge's simulated arm."),
    record: Path = typer.Option(None, "--record", callback=folder_path,
                                help="Record here (DIR/dataset.zarr) when the operator starts an episode."),
    record_fps: float = typer.Option(15.0, "--record-fps", callback=positive, help="Recording rate, frames/s."),
    seconds: float = typer.Option(0.0, "--seconds", callback=non_negative,
                                  help="Stop after this long (0: until Ctrl-C or SIGTERM)."),
    ready_file: Path = typer.Option(None, "--ready-file", callback=file_path,
                                    help="Write the command address here once serving."),
    json_output: bool = typer.Option(False, "--json", help="At the end, print the station's counters as one JSON "
                                     "line."),
) -> None:
    """Run the robot side: drivers, twist guards, watchdogs, the recorder and the state and camera streams.

    The operator connects with `typetele teleop --robot tcp://HOST:PORT`. Losing the
    operator for --watchdog seconds stops every arm; the hands hold.
    """
    import contextlib
    import signal
    import threading

    from typetele.errors import TypeteleError
    from typetele.station.auth import check_bind, check_token
    from typetele.station.robot_station import RobotStation, StationConfig
    from typetele.station.robots import open_station_robot
    from typetele.station.transport import parse_endpoint

    endpoint = parse_endpoint(bind, what="--bind")
    check_bind(endpoint, check_token(token))
    if record is not None and not camera:
        raise TypeteleError("--record needs the camera (drop --no-camera)")
    from typetele.core.realtime import tune_for_control_threads

    tune_for_control_threads()  # for the whole process: a short interpreter switch, one BLAS thread
    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: done.set())
    typer.echo(f"robot station: starting the {'simulated robot' if robot == 'sim' else 'rig ' + robot}", err=True)
    served = open_station_robot(robot, task=task, seed=seed, camera=camera, width=width, height=height,
                                camera_hz=camera_hz, fake_arms=fake_arms)
    station = None
    try:
        config = StationConfig(watchdog_s=watchdog, state_hz=state_hz, camera_hz=camera_hz,
                               name=served.name, record_fps=record_fps)
        station = RobotStation(served.rig, endpoint, token=token, config=config, record_dir=record).start()
        typer.echo(f"robot station: serving the {served.name} on {station.url} (streams on port "
                   f"{station.stream_port}), watchdog {watchdog * 1e3:.0f} ms, "
                   f"{'token required' if token else 'no token (loopback)'}"
                   f"{f', recording into {record}' if record else ''}; Ctrl-C to stop", err=True)
        if ready_file is not None:
            _write_ready(ready_file, station.url)
        with contextlib.suppress(KeyboardInterrupt):
            done.wait(seconds if seconds > 0 else None)
    finally:
        signal.signal(signal.SIGTERM, previous)
        stats = station.stats() if station is not None else None
        if station is not None:
            station.close()
        served.close()
        if ready_file is not None and ready_file.exists() and station is not None \
                and ready_file.read_text().strip() == station.url:
            ready_file.unlink()
    if json_output and stats is not None:
        print_json(stats)
