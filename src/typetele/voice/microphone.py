"""Push-to-talk: press Enter to start recording, Enter again to stop; the utterance is
transcribed and parsed. Needs the optional ``sounddevice`` package (``typetele[voice]``)
and PortAudio (``apt-get install libportaudio2``)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from typetele.voice.grammar import CommandGrammar, VoiceCommand
from typetele.voice.transcriber import SAMPLE_RATE, Transcriber, TranscriberError

Recorder = Callable[[threading.Event], npt.NDArray[np.float32]]


def _sounddevice() -> Any:
    try:
        import sounddevice as sd
    except (ImportError, OSError) as exc:
        raise TranscriberError(
            "the microphone needs the sounddevice package and the PortAudio library: "
            "pip install 'typetele[voice]' and apt-get install libportaudio2") from exc
    return sd


def check_microphone() -> str:
    """The name of the default input device; raises :class:`TranscriberError` naming what is missing."""
    sd = _sounddevice()
    try:
        device = sd.query_devices(kind="input")
    except Exception as exc:  # PortAudioError, or ValueError when there is no default input device
        raise TranscriberError(f"no microphone: sounddevice finds no input device ({exc}); plug one in or "
                               "choose it as the default input") from exc
    if not device or int(device.get("max_input_channels", 0)) < 1:
        raise TranscriberError("no microphone: the default audio device has no input channels")
    return str(device.get("name", "default input"))


def sounddevice_recorder(sample_rate: int = SAMPLE_RATE) -> Recorder:
    """A recorder that captures the default microphone until its event is set."""
    sd = _sounddevice()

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

    def stop_text(self, timeout_s: float = 5.0) -> str:
        """End the utterance and return its transcript (``""`` for silence)."""
        if self._thread is None:
            raise TranscriberError("not recording")
        self._stop.set()
        self._thread.join(timeout_s)
        self._thread = None
        audio = self._audio
        if audio is None or audio.size == 0:
            return ""
        return self.transcriber.transcribe(audio, self.sample_rate).strip()

    def stop(self, timeout_s: float = 5.0) -> VoiceCommand | None:
        text = self.stop_text(timeout_s)
        return self.grammar.parse(text) if text else None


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


class PushToTalkThread:
    """Push-to-talk on its own thread: each utterance's transcript goes to ``on_text`` (e.g. a session's commands).

    Enter starts an utterance, Enter again ends it; ``say`` prompts the operator and
    reports what was heard. The thread blocks reading lines, so :meth:`stop` only asks
    it to end: it is a daemon and ends with the process if it is waiting for a line.
    """

    def __init__(self, ptt: PushToTalk, on_text: Callable[[str], None], *, read_line: Callable[[], str] = input,
                 say: Callable[[str], None] = print) -> None:
        self.ptt, self.on_text, self.read_line, self.say = ptt, on_text, read_line, say
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def start(self) -> None:
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="push-to-talk-loop", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self.say("voice: press Enter to talk")
                self.read_line()
                if self._stop.is_set():
                    return
                self.ptt.start()
                self.say("voice: listening... press Enter when done")
                self.read_line()
                text = self.ptt.stop_text()
                self.say(f"voice heard: {text!r}" if text else "voice: heard nothing")
                if text:
                    self.on_text(text)
        except EOFError:
            return  # no more input (stdin closed)
        except Exception as exc:  # reported by the owner; the session goes on without voice
            self.error = exc
            self.say(f"voice stopped: {exc}")
