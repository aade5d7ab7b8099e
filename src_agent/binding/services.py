"""Requests the SRC makes of other modules outside its plans (on the bus loop).

* `register_doors`: register with the door estimator for every door (again until it answers:
  it may not be up yet) and hand the beliefs it already holds to `on_beliefs(key, data)` as if
  they had been published — the same path the door topic takes into the fluent table.
* `fetch_unacked_mail`: the mail a (re)started email server still holds, each to `on_mail`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from tcx import keys, topics
from tcx.bus import Bus
from tcx.messages import Reply

REGISTER_RETRY = 1.0  # wall s before asking a door estimator that did not answer again


def register_doors(bus: Bus, client: str, on_beliefs: Callable[[str, dict[str, Any]], None]) -> None:
    def done(reply: Reply | None) -> None:
        if reply is None or not reply.ok:
            bus.loop.call_later(REGISTER_RETRY, lambda: register_doors(bus, client, on_beliefs))
            return
        for door, belief in (reply.data.get("doors") or {}).items():
            on_beliefs(topics.DOOR.of(door).key, {"door": door, **belief})

    bus.call_async(keys.srv("door_estimator", "register"), {"client": client, "doors": "all"}, done)


def fetch_unacked_mail(bus: Bus, on_mail: Callable[[dict[str, Any]], None]) -> None:
    def got(reply: Reply | None) -> None:
        for mail in (reply.data or {}).get("mails", []) if reply is not None and reply.ok else []:
            on_mail(mail)

    bus.call_async(keys.srv("email_server", "unacked"), {}, got, timeout=5.0)
