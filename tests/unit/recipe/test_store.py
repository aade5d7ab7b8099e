"""The shared-memory image store and the image/ROI tables."""

from __future__ import annotations

import os

import pytest

from modules.recipe.store import PREFIX, SHM_DIR, SlotReader, SlotStore, StoreFull, remove_stale_segments
from modules.recipe.tables import Tables


@pytest.fixture()
def store():
    s = SlotStore(f"{PREFIX}{os.getpid()}-test", 4, 1000)
    yield s
    s.close()


def test_a_frame_is_copied_once_and_read_in_place(store):
    slot, old = store.allocate()
    assert old is None
    data = bytes(range(200)) * 3
    store.write(slot, data)
    assert store.bytes_copied == 600 and store.frames_copied == 1
    reader = SlotReader(store.segment.name, 1000)  # what a processing server maps
    view = reader.frame(slot, 10, 20, 3)
    assert view.tobytes() == data
    store.write(slot, b"\x09" * 600)  # the same memory: the reader sees the new pixels without a copy
    assert int(view[0, 0, 0]) == 9
    del view
    reader.close()


def test_slots_are_recycled_least_recently_used_first_but_never_while_pinned(store):
    tables = Tables(store)
    ids = []
    for _ in range(4):
        slot = tables.reserve()
        ids.append(tables.add(slot, 10, 10, 1, 0.0, 0.0, 0.0, "camera").id)
    tables.add_roi(ids[2], 1, 1, 3, 3)
    tables.image(ids[0])  # used again: now the most recent but one
    tables.image(ids[3])
    store.pin(tables.images[ids[1]].slot)  # the least recent, but a request is using it
    slot = tables.reserve()  # recycles the least recent unpinned: image 3 (and its ROI)
    assert slot == 2 and ids[2] not in tables.images and not tables.rois
    with pytest.raises(ValueError, match="recycled"):
        tables.image(ids[2])
    for s in range(4):
        store.pin(s)
    with pytest.raises(StoreFull):
        store.allocate()


def test_rois_must_lie_inside_their_image(store):
    tables = Tables(store)
    img = tables.add(tables.reserve(), 240, 320, 3, 0.0, 0.0, 0.0, "camera")
    assert tables.add_roi(img.id, 0, 0, 320, 240).rect == (0, 0, 320, 240)
    for bad in ((300, 0, 30, 10), (0, 0, 0, 5), (-1, 0, 5, 5), (1.5, 0, 5, 5)):
        with pytest.raises(ValueError):
            tables.add_roi(img.id, *bad)
    with pytest.raises(ValueError, match="integer"):
        tables.image("1")


def test_frames_are_checked_against_the_slots(store):
    reader = SlotReader(store.segment.name, 1000)
    with pytest.raises(ValueError, match="out of range"):
        reader.frame(4, 10, 10, 1)
    with pytest.raises(ValueError, match="bad frame shape"):
        reader.frame(0, 30, 30, 3)
    reader.close()
    with pytest.raises(ValueError, match="no shared-memory segment"):
        SlotReader("rhino-recipe-none", 1000)


def test_segments_of_dead_capture_servers_are_removed():
    dead = SHM_DIR / f"{PREFIX}999999999"
    dead.write_bytes(b"x")
    mine = SlotStore(f"{PREFIX}{os.getpid()}-alive", 1, 10)
    try:
        removed = remove_stale_segments()
        assert dead.name in removed and not dead.exists()
        assert (SHM_DIR / mine.segment.name).exists()
    finally:
        mine.close()
    assert not (SHM_DIR / mine.segment.name).exists()
