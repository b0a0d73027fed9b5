"""Voice control: speech to text (faster-whisper) and the operator's command grammar."""

from __future__ import annotations

from typetele.voice.grammar import CommandGrammar, VoiceCommand

__all__ = ["CommandGrammar", "VoiceCommand"]
