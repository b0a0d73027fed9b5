"""``typetele teleop``: a person teleoperates the robot (simulated by default); ``typetele voice``: speech to commands.

Plain functions; :mod:`typetele.cli.main` registers them on the root app.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from typetele.cli.common import err_console, print_json, user_errors


def teleop(
    robot: str = typer.Option("sim", "--robot", help="The robot: sim (the simulated bimanual Kinova + LEAP), or a "
                              "robot station, tcp://HOST:PORT (`typetele robot-station`)."),
    token: str | None = typer.Option(None, "--token", envvar="TYPETELE_LINK_TOKEN", show_envvar=True,
                                     help="The robot station's token (with --robot tcp://...)."),
    hand: str = typer.Option("synthetic", "--hand", help="Hand input: rokoko, synthetic or replay:FILE."),
    wrist: str = typer.Option("scripted", "--wrist", help="Wrist input: quest, scripted or replay:FILE."),
    calibration: Path | None = typer.Option(None, "--calibration", help="The operator's calibration file."),
    task: str | None = typer.Option(None, "--task", help="What to do: retrieves the plan, starts at its first step."),
    type_left: str | None = typer.Option(None, "--type-left", help="Type id the left hand starts on."),
    type_right: str | None = typer.Option(None, "--type-right", help="Type id the right hand starts on."),
    commands: Path | None = typer.Option(None, "--commands", help="File of 'SECONDS TEXT' lines said at those times."),
    voice: bool = typer.Option(False, "--voice", help="Push-to-talk from the microphone (Enter to talk)."),
    record: Path | None = typer.Option(None, "--record", help="Folder of the dataset (DIR/dataset.zarr)."),
    duration: float | None = typer.Option(None, "--duration", help="End after this many seconds (default: until "
                                                                     "stopped)."),
    console: bool = typer.Option(True, "--console/--no-console", help="Serve the operator console in the browser."),
    console_port: int = typer.Option(8080, "--console-port", help="Console port on 127.0.0.1 (0: a free one)."),
    viewer: bool = typer.Option(False, "--viewer", help="Open MuJoCo's interactive window (needs a display)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of what the session did."),
    scene: str | None = typer.Option(None, "--scene", help="Simulated scene: a task name, or none (default: the "
                                                           "task named by --task, else pick_place)."),
    seed: int = typer.Option(0, "--seed", help="Places the scene's objects."),
    fps: float = typer.Option(15.0, "--fps", help="Recording rate, frames per second."),
    width: int = typer.Option(640, "--width", help="Camera image width, px."),
    height: int = typer.Option(480, "--height", help="Camera image height, px."),
    rokoko_port: int = typer.Option(14043, "--rokoko-port", help="UDP port of Rokoko Studio's custom streaming."),
    quest_port: int = typer.Option(8765, "--quest-port", help="Port of the Quest's WebXR page."),
    backend: str = typer.Option("offline", "--backend", help="Retrieval backend: offline or openai."),
) -> None:
    """Teleoperate: glove (or synthetic hand) and wrist input drive the arms and hands through type-guided mapping."""
    with user_errors():
        if not viewer:  # offscreen rendering (camera, pictures); MuJoCo's window needs the desktop's GL
            os.environ.setdefault("MUJOCO_GL", "egl")
        from typetele.teleop.live import LiveConfig, prepare, run_live

        config = LiveConfig(robot=robot, token=token, hand=hand, wrist=wrist, calibration=calibration, task=task,
                            type_left=type_left, type_right=type_right, commands=commands, voice=voice,
                            record=record, duration_s=duration, console=console, console_port=console_port,
                            viewer=viewer, scene=scene, seed=seed, record_fps=fps, width=width, height=height,
                            rokoko_port=rokoko_port, quest_port=quest_port, backend=backend)
        prepared = prepare(config)

        def started(session: object, console: object) -> None:
            if console is not None:
                typer.echo(f"console: {console.url}")  # type: ignore[attr-defined]

        summary = run_live(prepared, on_start=started,
                           log=lambda text: err_console.print(text, highlight=False, markup=False, soft_wrap=True))
        latency = summary.hand_latency_ms
        err_console.print(
            f"session ended ({summary.end_reason}) after {summary.duration_s:.1f} s: {summary.frames_mapped} hand "
            f"samples mapped ({summary.hand_rate_hz:.0f} Hz, sample to command p99 {latency.get('p99', float('nan'))}"
            f" ms), {len(summary.type_changes)} type changes, {summary.episodes_recorded} episode(s) recorded"
            + (f" to {summary.dataset}" if summary.dataset else "")
            + (f"; link p99 {summary.link.get('link_latency_p99_ms') or float('nan'):.3f} ms, "
               f"{summary.link.get('link_drops')} drops" if summary.link else ""), highlight=False, markup=False)
        if json_output:
            print_json(summary.as_json())


def voice(
    file: Path | None = typer.Option(None, "--file", help="Transcribe this audio file (WAV, ...) instead of the "
                                                          "microphone."),
    model: str | None = typer.Option(None, "--model", help="Whisper model: a CTranslate2 directory or a cached "
                                                           "name (default: $TYPETELE_WHISPER_MODEL or a packaged "
                                                           "model)."),
    json_output: bool = typer.Option(False, "--json", help="Print each result as one JSON line."),
) -> None:
    """Transcribe speech (push-to-talk from the microphone, or a file) and show the command each transcript makes."""
    with user_errors():
        from typetele.library import TypeLibrary
        from typetele.teleop.commands import CommandParser
        from typetele.voice.grammar import CommandGrammar
        from typetele.voice.transcriber import FasterWhisperTranscriber, TranscriberError

        if file is not None and not file.is_file():
            raise TranscriberError(f"--file: the audio file {str(file)!r} does not exist")
        if file is None:
            from typetele.voice.microphone import check_microphone

            check_microphone()
        transcriber = FasterWhisperTranscriber(model).load()
        parser = CommandParser(CommandGrammar(TypeLibrary.load()))

        def show(text: str) -> None:
            from typetele.errors import TypeteleError

            try:
                command = parser.parse(text, source="voice")
                made = {"kind": command.kind, "side": command.side, "type_id": command.type_id}
                shown = " ".join(str(v) for v in made.values() if v is not None)
            except TypeteleError as exc:
                made, shown = {"kind": None, "error": str(exc)}, f"not a command ({exc})"
            typer.echo(f"{text!r} -> {shown}")
            if json_output:
                print_json({"transcript": text, "command": made})

        if file is not None:
            show(transcriber.transcribe(file))
            return
        from typetele.voice.microphone import PushToTalk, sounddevice_recorder

        ptt = PushToTalk(transcriber, parser.grammar, sounddevice_recorder())
        typer.echo("push-to-talk: Enter starts, Enter ends an utterance; q then Enter quits")
        while True:
            if input().strip().lower() == "q":
                return
            ptt.start()
            typer.echo("listening...")
            input()
            text = ptt.stop_text()
            if text:
                show(text)
            else:
                typer.echo("(heard nothing)")
