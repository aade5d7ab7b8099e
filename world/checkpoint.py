"""The world's checkpoint: the emulated robot and office, kept in the run directory.

The world stands in for physics, and physics does not start over when supervisord dies.
The world node saves its whole state (the pickled `World` — bodies, doors, people, items,
battery, noise generators, scenario events — and its pacing) when it stops, whenever it is
about to tell the modules of a change (a press, an item moved, a door arrived) and once a
wall second; a world started again by the keeper (`RHINO_GENERATION` > 1) resumes from it,
so the robot is where it was and the SRC's journal still tells the truth. `rhino up`
deletes it: a new system starts from its scenario.

The file is written atomically (temporary file, then rename) with mode 0600 in the 0700 run
directory: unpickling runs code, so only the system's own user can write it.
"""

from __future__ import annotations

import logging
import os
import pickle
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)
CHECKPOINT = "world.checkpoint"


class Checkpoint:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.saved = 0

    def save(self, state: dict[str, Any]) -> None:
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(state, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, self.path)
        self.saved += 1

    def load(self) -> dict[str, Any] | None:
        """The saved state, or None (none saved, or unreadable: then the world starts afresh and says so)."""
        try:
            with open(self.path, "rb") as fh:
                state = pickle.load(fh)
        except FileNotFoundError:
            return None
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError) as exc:
            log.error("world checkpoint %s unreadable (%s): starting from the scenario", self.path.name, exc)
            return None
        return state if isinstance(state, dict) and "world" in state else None
