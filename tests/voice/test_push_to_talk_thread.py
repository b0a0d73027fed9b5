"""Push-to-talk on its own thread feeding a session's command queue, and which Whisper model is the default.

There is no microphone here: the recorder and the transcriber are test doubles (the
real transcriber on real speech is in ``test_transcriber.py`` and the CLI tests).
"""

from __future__ import annotations

import queue
import threading

import numpy as np
import pytest

from typetele.library import TypeLibrary
from typetele.teleop.commands import CommandParser, CommandQueue
from typetele.voice.grammar import CommandGrammar
from typetele.voice.microphone import PushToTalk, PushToTalkThread
from typetele.voice.transcriber import ENV_MODEL, default_model, packaged_model


class SaidTranscriber:
    """Returns the next of the given transcripts for each utterance."""

    def __init__(self, *texts: str) -> None:
        self.texts = list(texts)

    def transcribe(self, audio, sample_rate=16000):
        assert audio.size > 0
        return self.texts.pop(0)


def _recorder(stop: threading.Event):
    stop.wait(5)
    return np.ones(800, np.float32)


@pytest.fixture(scope="module")
def library():
    return TypeLibrary.load()


def test_each_utterance_goes_into_the_command_queue(library):
    commands = CommandQueue(CommandParser(CommandGrammar(library)))
    lines: queue.Queue[str] = queue.Queue()
    said: list[str] = []
    ptt = PushToTalk(SaidTranscriber("switch right to tip pinch", "", "start recording"), CommandGrammar(library),
                     _recorder)
    voice = PushToTalkThread(ptt, lambda text: commands.push_text(text, source="voice"), read_line=lines.get,
                             say=said.append)
    voice.start()
    for _ in range(6):  # three utterances: Enter to start, Enter to end
        lines.put("")
    for _ in range(100):
        if len(commands._queue) == 2 and any("heard nothing" in s for s in said):
            break
        threading.Event().wait(0.05)
    drained = commands.drain()
    assert [(c.kind, c.source, c.type_id) for c in drained] == [("switch", "voice", "tip_pinch"),
                                                                ("record_start", "voice", None)]
    assert "voice heard: 'switch right to tip pinch'" in said
    voice.stop()
    lines.put("")


def test_a_transcriber_failure_stops_voice_not_the_session(library):
    class Broken:
        def transcribe(self, audio, sample_rate=16000):
            raise RuntimeError("model file truncated")

    lines: queue.Queue[str] = queue.Queue()
    said: list[str] = []
    voice = PushToTalkThread(PushToTalk(Broken(), CommandGrammar(library), _recorder), lambda t: None,
                             read_line=lines.get, say=said.append)
    voice.start()
    lines.put("")
    lines.put("")
    voice._thread.join(10)
    assert isinstance(voice.error, RuntimeError) and any("voice stopped: model file truncated" in s for s in said)


def test_the_default_model_is_the_environment_then_a_packaged_one(monkeypatch, tmp_path):
    monkeypatch.setenv(ENV_MODEL, str(tmp_path))
    assert default_model() == str(tmp_path)
    monkeypatch.delenv(ENV_MODEL)
    packaged = packaged_model()
    assert default_model() == (str(packaged) if packaged is not None else "tiny.en")
    if packaged is not None:
        assert (packaged / "model.bin").is_file()
