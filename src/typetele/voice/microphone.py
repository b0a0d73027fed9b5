"""Push-to-talk: press Enter to start recording, Enter again to stop; the utterance is
transcribed and parsed. Needs the optional ``sounddevice`` package (``typetele[voice]``)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.voice.grammar import CommandGrammar, VoiceCommand
from typetele.voice.transcriber import SAMPLE_RATE, Transcriber, TranscriberError

Recorder = Callable[[threading.Event], npt.NDArray[np.float32]]


def sounddevice_recorder(sample_rate: int = SAMPLE_RATE) -> Recorder:
    """A recorder that captures the default microphone until its event is set."""
    try:
        import sounddevice as sd
    except (ImportError, OSError) as exc:
        raise TranscriberError("the microphone needs sounddevice (and PortAudio): pip install sounddevice") from exc

    def record(stop: threading.Event) -> npt.NDArray[np.float32]:
        chunks: list[npt.NDArray[np.float32]] = []

        def callback(data: Any, frames: int, time: Any, status: Any) -> None:
            chunks.append(np.array(data[:, 0], dtype=np.float32))

        with sd.InputStream(samplerate=sample_rate, channels=1, dtype="float32", callback=callback):
            stop.wait()
        return np.concatenate(chunks) if chunks else np.zeros(0, np.float32)

    return record


class PushToTalk:
    """One owner thread per utterance: ``start()`` begins recording, ``stop()`` ends it and
    returns the parsed command (``None`` for silence)."""

    def __init__(
        self, transcriber: Transcriber, grammar: CommandGrammar, recorder: Recorder, sample_rate: int = SAMPLE_RATE
    ) -> None:
        self.transcriber, self.grammar, self.recorder, self.sample_rate = transcriber, grammar, recorder, sample_rate
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._audio: npt.NDArray[np.float32] | None = None

    def start(self) -> None:
        if self._thread is not None:
            raise TranscriberError("already recording")
        self._stop.clear()
        self._audio = None
        self._thread = threading.Thread(target=self._run, name="push-to-talk", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        self._audio = self.recorder(self._stop)

    def stop(self, timeout_s: float = 5.0) -> VoiceCommand | None:
        if self._thread is None:
            raise TranscriberError("not recording")
        self._stop.set()
        self._thread.join(timeout_s)
        self._thread = None
        audio = self._audio
        if audio is None or audio.size == 0:
            return None
        text = self.transcriber.transcribe(audio, self.sample_rate)
        return self.grammar.parse(text) if text.strip() else None


def run_loop(ptt: PushToTalk, on_command: Callable[[VoiceCommand], None], read_line: Callable[[], str] = input) -> None:
    """Enter toggles recording; "q" then Enter quits. Each command goes to ``on_command``."""
    while True:
        if read_line().strip().lower() == "q":
            return
        ptt.start()
        read_line()
        command = ptt.stop()
        if command is not None:
            on_command(command)
            if command.action == "stop":
                return
