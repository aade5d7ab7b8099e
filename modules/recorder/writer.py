"""`McapRecorder`: bus samples into MCAP files, one channel per key, rotated by size.

Each key gets a raw channel (message encoding `msgpack`, the exact bytes that were published:
what `rhino replay` sends again) and, for the topics of `views.VIEWED`, a JSON channel
(`json/<key>`, encoding `json`, a `jsonschema` schema) for people and tools. Log time is sim
time, publish time wall time, both in nanoseconds. Chunks are zstd-compressed; each finished
chunk is written through to the file at once, and `flush` finishes the open one (the recorder
calls it every two wall seconds), so a recorder killed with SIGKILL leaves a file whose chunks
read back, losing at most the last seconds. A file that grows
beyond `rotate_bytes` is finished and the recording goes on in the next part
(`run.mcap`, `run.1.mcap`, `run.2.mcap`, ...); a recorder never overwrites a part that exists
(one restarted by the HLI starts a new part).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from modules.recorder import views
from tcx import keys

PROFILE = "rhino"
NS = 1_000_000_000


def part_path(base: Path, n: int) -> Path:
    """The n-th part of a recording (`run.mcap`, then `run.1.mcap`, ...)."""
    return base if n == 0 else base.with_name(f"{base.stem}.{n}{base.suffix}")


def parts_of(base: Path) -> list[Path]:
    """The parts of the recording `base` that exist, in order."""
    found: list[Path] = []
    while part_path(base, len(found)).exists():
        found.append(part_path(base, len(found)))
    return found


@dataclass
class _Channels:
    """The channel ids of one open file (a new part registers them anew)."""

    raw: dict[str, int] = field(default_factory=dict)
    view: dict[str, int] = field(default_factory=dict)
    schemas: dict[str, int] = field(default_factory=dict)
    seq: dict[int, int] = field(default_factory=dict)


class McapRecorder:
    """Writes samples; `finish()` closes the current part with its summary and index."""

    def __init__(
        self,
        base: Path,
        *,
        rotate_bytes: int = 512 * 1024 * 1024,
        chunk_bytes: int = 256 * 1024,
        views_on: bool = True,
    ) -> None:
        self.base = base
        self.rotate_bytes = rotate_bytes
        self.chunk_bytes = chunk_bytes
        self.views_on = views_on
        self.messages = 0
        self.views_written = 0
        self.files: list[Path] = []
        self._part = 0
        self._stream: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._ch = _Channels()
        self._written = 0  # file position at the last flush
        self._open()

    @property
    def path(self) -> Path:
        """The part being written."""
        return self.files[-1]

    def _open(self) -> None:
        self.base.parent.mkdir(parents=True, exist_ok=True)
        while part_path(self.base, self._part).exists():
            self._part += 1
        path = part_path(self.base, self._part)
        self._stream = open(path, "xb")  # closed in `_close`
        self._writer = Writer(self._stream, chunk_size=self.chunk_bytes, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="rhino-recorder")
        self._ch = _Channels()
        self._written = 0
        self.files.append(path)

    def _close(self) -> None:
        if self._writer is not None and self._stream is not None:
            self._writer.finish()
            self._stream.close()
        self._writer, self._stream = None, None

    def _schema(self, name: str, schema: dict[str, Any]) -> int:
        sid = self._ch.schemas.get(name)
        if sid is None:
            assert self._writer is not None
            sid = self._writer.register_schema(name, "jsonschema", json.dumps(schema).encode())
            self._ch.schemas[name] = sid
        return sid

    def _raw_channel(self, key: str) -> int:
        cid = self._ch.raw.get(key)
        if cid is None:
            assert self._writer is not None
            cid = self._writer.register_channel(key, "msgpack", 0, {"module": keys.module_of(key)})
            self._ch.raw[key] = cid
        return cid

    def _view_channel(self, key: str, topic: Any) -> int:
        cid = self._ch.view.get(key)
        if cid is None:
            assert self._writer is not None
            sid = self._schema(topic.schema.KIND, views.json_schema(topic.schema))
            cid = self._writer.register_channel(views.VIEW_PREFIX + key, "json", sid, {"key": key})
            self._ch.view[key] = cid
        return cid

    def _add(self, cid: int, data: bytes, log_s: float, wall_s: float) -> None:
        assert self._writer is not None
        seq = self._ch.seq.get(cid, 0) + 1
        self._ch.seq[cid] = seq
        self._writer.add_message(cid, max(0, int(log_s * NS)), data, max(0, int(wall_s * NS)), seq)

    def write(self, key: str, data: bytes, log_s: float, wall_s: float) -> None:
        """Record one sample published on `key` (sim time `log_s`, wall time `wall_s`)."""
        self._add(self._raw_channel(key), data, log_s, wall_s)
        self.messages += 1
        if self.views_on:
            topic = views.view_topic(key)
            if topic is not None:
                view = views.encode_view(data, topic)
                if view is not None:
                    self._add(self._view_channel(key, topic), view, log_s, wall_s)
                    self.views_written += 1
        self._maybe_rotate()

    def alive(self, module: str, up: bool, log_s: float, wall_s: float) -> None:
        """Record a liveliness token appearing (`up`) or vanishing."""
        cid = self._ch.view.get(views.ALIVE_CHANNEL)
        if cid is None:
            assert self._writer is not None
            sid = self._schema("liveliness", views.ALIVE_SCHEMA)
            cid = self._writer.register_channel(views.ALIVE_CHANNEL, "json", sid, {})
            self._ch.view[views.ALIVE_CHANNEL] = cid
        self._add(cid, json.dumps({"module": module, "alive": up}).encode(), log_s, wall_s)

    def _maybe_rotate(self) -> None:
        assert self._stream is not None
        position = self._stream.tell()
        if position == self._written:
            return  # the sample went into the open chunk, which lives in memory
        self._stream.flush()  # a chunk was finished: on disk at once (readable after a SIGKILL)
        self._written = position
        if position >= self.rotate_bytes:
            self._close()
            self._part += 1
            self._open()

    def flush(self) -> None:
        """Finish the open chunk and write it through to the file."""
        if self._writer is not None and self._stream is not None:
            self._writer.flush()
            self._written = self._stream.tell()

    def finish(self) -> None:
        """Close the current part with its summary (channels, statistics, chunk index)."""
        self._close()
