"""The speech server process: `srv/say` {text, act?} → sound channel (published as text)."""

from __future__ import annotations

from typing import Any

from tcx import keys, topics
from tcx.messages import Utterance
from tcx.module import Module

MAX_TEXT = 2000


class SpeechServer(Module):
    """Speaks text: the world's people hear it; listeners on the bus read it."""

    NAME = "speech_server"

    def setup(self) -> None:
        self.spoken = 0
        self.bus.serve(keys.srv(self.NAME, "say"), self._say)

    def _say(self, args: dict[str, Any]) -> dict[str, Any]:
        text = args["text"]
        act = args.get("act")
        if not isinstance(text, str) or not text.strip():
            raise ValueError("text must be a non-empty string")
        if len(text) > MAX_TEXT:
            raise ValueError(f"text longer than {MAX_TEXT} characters")
        if act is not None and not isinstance(act, dict):
            raise ValueError("act must be a map, e.g. {act: load, item: red-letter}")
        utterance = Utterance(self.clock.now(), text, act)
        self.bus.send(topics.HW_SPEECH, utterance)
        self.bus.send(topics.UTTERANCE, utterance)
        self.spoken += 1
        return {"t": utterance.t, "seq": self.spoken}

    def info(self) -> dict[str, Any]:
        return {"spoken": self.spoken}
