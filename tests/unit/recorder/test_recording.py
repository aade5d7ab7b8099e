"""The MCAP recording written and read back directly: exact bytes, views, rotation, damage."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from modules.recorder import views
from modules.recorder.recording import Recording, RecordingError
from modules.recorder.writer import McapRecorder, part_path, parts_of
from tcx import keys, topics
from tcx.codec import decode, encode
from tcx.messages import Clock, LaserScan, PoseEstimate, Truth


def pose(t: float, x: float = 1.0) -> PoseEstimate:
    return PoseEstimate(t, x, 2.0, 0.5, [0.0] * 9, 0.1, 1, 300, [[x, 2.0, 0.5, 1.0]], True)


def scan(t: float) -> LaserScan:
    ranges = np.linspace(0.5, 8.0, 360, dtype="<f4")
    ranges += np.random.default_rng(int(t * 10)).normal(0.0, 0.01, 360).astype("<f4")  # noise: real sizes
    ranges[7] = np.inf  # a beam that saw nothing
    return LaserScan(t, -np.pi, np.pi / 180, 8.0, ranges.tobytes(), [1.0, 2.0, 0.0])


def record(path, samples, **kw):
    rec = McapRecorder(path, **kw)
    for key, msg, t in samples:
        rec.write(key, msg if isinstance(msg, bytes) else encode(msg), t, 1_700_000_000.0 + t)
    rec.finish()
    return rec


def test_raw_channels_keep_the_exact_bytes_and_views_are_json_of_their_schema(tmp_path):
    samples = [(topics.POSE.key, pose(0.1 * i, x=float(i)), 0.1 * i) for i in range(20)]
    samples += [(topics.SCAN.key, scan(1.0), 1.0), (keys.CLOCK, Clock(1.0, 10.0, 9.5, 0.0), 1.0)]
    path = tmp_path / "run.mcap"
    record(path, samples)
    raw = [e for e in Recording(path).entries(topics.POSE.key)]
    assert [e.data for e in raw] == [encode(m) for _, m, _ in samples[:20]]
    assert [e.log_time for e in raw] == pytest.approx([0.1 * i for i in range(20)])
    assert [e.sequence for e in raw] == list(range(1, 21))
    (view,) = [e for e in Recording(path).entries(views.VIEW_PREFIX + topics.SCAN.key)]
    data = json.loads(view.data)
    assert data["_kind"] == "laser-scan" and len(data["ranges"]) == 360 and data["ranges"][7] is None
    assert data["ranges"][0] == pytest.approx(0.5, abs=0.05) and data["odom"] == [1.0, 2.0, 0.0]
    assert not list(Recording(path).entries(views.VIEW_PREFIX + keys.CLOCK))  # the clock: raw only
    # Standard MCAP: the library's own seeking reader finds schemas and the summary.
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert (
            summary.statistics.message_count == 20 + 20 + 2 + 1
        )  # raw + pose views + scan, clock + scan view
        schema = {c.topic: summary.schemas.get(c.schema_id) for c in summary.channels.values()}
    scan_schema = json.loads(schema[views.VIEW_PREFIX + topics.SCAN.key].data)
    assert scan_schema["properties"]["ranges"]["type"] == "array"
    assert schema[topics.POSE.key] is None  # raw channels: msgpack without a schema


def test_json_schema_names_every_field_of_the_message():
    schema = views.json_schema(PoseEstimate)
    assert set(schema["properties"]) == {"_kind", *PoseEstimate._checkers}
    assert schema["properties"]["ambiguity"] == {"type": "integer"}
    assert schema["properties"]["hypotheses"]["items"]["type"] == "array"
    assert set(schema["required"]) <= set(schema["properties"])


def test_a_sample_that_is_not_its_topics_message_is_recorded_raw_without_a_view(tmp_path):
    path = tmp_path / "run.mcap"
    rec = record(
        path, [(topics.POSE.key, b"\xc1 not msgpack", 0.0), (topics.POSE.key, encode(scan(0.0)), 0.1)]
    )
    assert rec.messages == 2 and rec.views_written == 0
    assert [e.data for e in Recording(path).entries()] == [b"\xc1 not msgpack", encode(scan(0.0))]


def test_a_big_recording_rotates_into_parts_that_read_back_in_order(tmp_path):
    path = tmp_path / "run.mcap"
    rec = record(
        path,
        [(topics.SCAN.key, scan(0.1 * i), 0.1 * i) for i in range(400)],
        rotate_bytes=200_000,
        chunk_bytes=32_000,
        views_on=False,
    )
    assert len(rec.files) >= 3 and rec.files == parts_of(path) and rec.files[1] == part_path(path, 1)
    times = [e.log_time for e in Recording(path).entries()]
    assert times == pytest.approx([0.1 * i for i in range(400)])
    info = Recording(path).info()
    assert info.messages == 400 and info.duration == pytest.approx(39.9) and not info.truncated
    # A recorder started again (by the HLI, after a crash) never overwrites a part: it adds one.
    again = McapRecorder(path)
    again.finish()
    assert again.files == [part_path(path, len(rec.files))]


def test_a_file_cut_off_mid_chunk_reads_back_its_finished_chunks_and_says_so(tmp_path):
    path = tmp_path / "run.mcap"
    rec = McapRecorder(path, chunk_bytes=16_000, views_on=False)
    for i in range(295):
        rec.write(topics.SCAN.key, encode(scan(0.1 * i)), 0.1 * i, 0.0)
    # No finish(): the process was killed. The finished chunks are on disk, the open one is lost;
    # cut into the last chunk too, as a write interrupted by the kill would.
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.truncate(size - 1000)
    recording = Recording(path)
    got = [decode(e.data, LaserScan).t for e in recording.entries()]
    assert 200 < len(got) < 290 and got == pytest.approx([0.1 * i for i in range(len(got))])
    assert recording.truncated and "ends early" in recording.truncated[0]


@pytest.mark.parametrize(
    ("content", "problem"), [(b"", "empty file"), (b"PK\x03\x04 a zip", "not an MCAP file (bad magic)")]
)
def test_a_file_that_is_not_a_recording_is_one_line_naming_it(tmp_path, content, problem):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    with pytest.raises(RecordingError, match="bad.mcap") as err:
        Recording(bad)
    assert str(err.value) == f"{bad}: {problem}"
    with pytest.raises(RecordingError, match="no such file"):
        Recording(tmp_path / "missing.mcap")


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=2000))
def test_damaged_bytes_after_the_magic_never_raise_from_the_reader(tmp_path_factory, noise):
    path = tmp_path_factory.mktemp("fuzz") / "run.mcap"
    record(
        path, [(topics.POSE.key, pose(0.0), 0.0), (keys.WORLD_TRUTH, Truth(0.0, {"pose": [1, 2, 3]}), 0.0)]
    )
    data = path.read_bytes()
    path.write_bytes(data[:8] + noise + data[8 + len(noise) :])
    recording = Recording(path)
    entries = list(recording.entries())  # whatever is readable; the rest is reported
    assert len(entries) <= 4 and (len(entries) == 4 or recording.truncated)


@pytest.mark.parametrize(
    ("pattern", "key", "hit"),
    [
        ("rhino/**", "rhino/clock", True),
        ("rhino/*/status", "rhino/colli/status", True),
        ("rhino/*/status", "rhino/colli/act/goto/status", False),
        ("rhino/**/result", "rhino/colli/act/goto/result", True),
        ("rhino/localization/pose", "rhino/localization/pose", True),
        ("rhino/localization", "rhino/localization/pose", False),
        ("json/rhino/**", "rhino/clock", False),
    ],
)
def test_key_expressions_match_as_zenoh_matches_them(pattern, key, hit):
    assert keys.matches(pattern, key) is hit


def test_recording_info_prints_channels_counts_and_span_and_names_a_bad_file(tmp_path, capsys):
    from rhino_cli.main import main

    path = tmp_path / "run.mcap"
    record(path, [(topics.POSE.key, pose(0.5 * i), 0.5 * i) for i in range(5)])
    assert main(["recording", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["messages"] == 10 and info["duration"] == 2.0 and not info["truncated"]
    assert {c["topic"]: (c["messages"], c["schema"]) for c in info["channels"]} == {
        topics.POSE.key: (5, ""),
        views.VIEW_PREFIX + topics.POSE.key: (5, "pose-estimate"),
    }
    assert main(["recording", "info", str(path)]) == 0
    assert "duration: 2.0 sim s" in capsys.readouterr().out
    (tmp_path / "x.mcap").write_text("{}")
    assert main(["recording", "info", str(tmp_path / "x.mcap")]) == 2
    assert (
        capsys.readouterr().err.strip()
        == f"rhino recording: {tmp_path / 'x.mcap'}: not an MCAP file (bad magic)"
    )
