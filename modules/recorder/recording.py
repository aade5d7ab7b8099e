"""Reading a recording back: its parts in order, streamed, tolerant of a cut-off last chunk.

`rhino replay`, `rhino report` and the tests read recordings through this module. The files are
read from start to end (MCAP's stream reader), so a file whose writer was killed (no summary,
no footer, a last chunk cut off) still yields every message of its finished chunks, and the
caller is told it was truncated (a file is complete when its footer is read). Anything that
is not MCAP is a `RecordingError` with one line naming the file and the problem.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import EndOfFile
from mcap.records import Channel, Footer, Header, Message, Schema, Statistics
from mcap.stream_reader import StreamReader

from modules.recorder.writer import NS, parts_of
from tcx import keys


class RecordingError(ValueError):
    """A file that is missing or is not a readable MCAP recording (one line: file and problem)."""


@dataclass(frozen=True)
class Entry:
    """One recorded message: the channel's topic (a bus key, `json/<key>` or `rhino/alive`)."""

    topic: str
    encoding: str  # msgpack | json
    log_time: float  # sim s
    publish_time: float  # wall s (epoch)
    data: bytes
    sequence: int


@dataclass
class Info:
    """What `mcap info` tells of a recording."""

    files: list[Path]
    counts: Counter[str] = field(default_factory=Counter)  # topic -> messages
    encodings: dict[str, str] = field(default_factory=dict)  # topic -> message encoding
    schemas: dict[str, str] = field(default_factory=dict)  # topic -> schema name ("" raw)
    start: float | None = None
    end: float | None = None
    truncated: list[str] = field(default_factory=list)  # "<file>: <problem>" per cut-off part

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    @property
    def duration(self) -> float:
        return 0.0 if self.start is None or self.end is None else self.end - self.start


class Recording:
    """A recording given by its first part (`run.mcap`; `run.1.mcap`, ... follow)."""

    def __init__(self, path: str | Path) -> None:
        self.base = Path(path)
        self.files = parts_of(self.base)
        if not self.files:
            raise RecordingError(f"{self.base}: no such file")
        self.truncated: list[str] = []
        for f in self.files:
            with open(f, "rb") as stream:
                magic = stream.read(8)
            if magic != b"\x89MCAP0\r\n":
                problem = "empty file" if not magic else "not an MCAP file (bad magic)"
                raise RecordingError(f"{f}: {problem}")

    def _records(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """Every message of every part in file order; a part that ends before its footer, or
        whose bytes stop making sense, is noted in `truncated` and the next part is read."""
        self.truncated = []
        for path in self.files:
            with open(path, "rb") as stream:
                schemas: dict[int, Schema] = {}
                channels: dict[int, Channel] = {}
                records = StreamReader(stream).records
                yielded, first, ended = 0, True, False
                while not ended:
                    try:
                        record = next(records)
                    except (StopIteration, EndOfFile):
                        self.truncated.append(f"{path}: ends early (its recorder did not finish it)")
                        break
                    except Exception as exc:  # a damaged chunk: mcap, zstd and struct errors alike
                        self.truncated.append(f"{path}: unreadable from here ({type(exc).__name__}: {exc})")
                        break
                    if first and not isinstance(record, Header):
                        self.truncated.append(f"{path}: damaged (its header is unreadable)")
                        break
                    first = False
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        channel = channels.get(record.channel_id)
                        if channel is None:
                            self.truncated.append(f"{path}: damaged (a message of an unknown channel)")
                            break
                        yielded += 1
                        yield schemas.get(channel.schema_id), channel, record
                    elif isinstance(record, Statistics) and record.message_count > yielded:
                        lost = record.message_count - yielded
                        self.truncated.append(
                            f"{path}: damaged ({lost} of {record.message_count} messages unreadable)"
                        )
                    ended = isinstance(record, Footer)

    def entries(
        self,
        pattern: str | None = None,
        start: float | None = None,
        end: float | None = None,
        raw_only: bool = False,
    ) -> Iterator[Entry]:
        """The messages in file order (the order they were recorded in), optionally only of the
        topics matching key expression `pattern` and of sim times in [start, end]."""
        for _schema, channel, message in self._records():
            if raw_only and channel.message_encoding != "msgpack":
                continue
            if pattern is not None and not keys.matches(pattern, channel.topic):
                continue
            t = message.log_time / NS
            if (start is not None and t < start) or (end is not None and t > end):
                continue
            wall = message.publish_time / NS
            yield Entry(channel.topic, channel.message_encoding, t, wall, message.data, message.sequence)

    def info(self) -> Info:
        """Channels, message counts and the sim-time span, read through every part."""
        info = Info(self.files)
        for schema, channel, message in self._records():
            info.counts[channel.topic] += 1
            info.encodings[channel.topic] = channel.message_encoding
            info.schemas[channel.topic] = schema.name if schema is not None else ""
            t = message.log_time / NS
            info.start = t if info.start is None else min(info.start, t)
            info.end = t if info.end is None else max(info.end, t)
        info.truncated = list(self.truncated)
        return info
