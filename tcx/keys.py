"""Key expressions of the bus, in one place (DESIGN.md §3).

`rhino/<module>/<topic>` data, `rhino/<module>/srv/<name>` request/reply,
`rhino/<module>/act/<name>/<part>` actions, `rhino/alive/<module>` liveliness,
`rhino/<module>/status` heartbeat, `rhino/clock` sim time, `rhino/hw/...` world ↔ servers.
"""

ROOT = "rhino"
CLOCK = "rhino/clock"
ALIVE_ALL = "rhino/alive/*"
STATUS_ALL = "rhino/*/status"
PROGRESS_ALL = "rhino/*/progress"
ALL = "rhino/**"  # everything on the bus (the recorder's and replay's default)
ALIVE_CHANNEL = "rhino/alive"  # the recorder's channel of liveliness tokens appearing and vanishing

# The world's side of the emulated hardware (only world and the hardware servers use these).
HW_ALL = "rhino/hw/**"  # every hardware (world / robot host) key
HW_BASE_CMD = "rhino/hw/base/cmd"
HW_ODOMETRY = "rhino/hw/base/odometry"
HW_BUMPERS = "rhino/hw/base/bumpers"
HW_BATTERY = "rhino/hw/base/battery"
HW_LASER = "rhino/hw/laser"
HW_SONAR = "rhino/hw/sonar"
HW_CAMERA_GRAB = "rhino/hw/camera/grab"
HW_PANTILT_CMD = "rhino/hw/pantilt/cmd"
HW_PANTILT_STATE = "rhino/hw/pantilt/state"
HW_BUTTON_LIGHT = "rhino/hw/buttons/light"
HW_BUTTON_PRESS = "rhino/hw/buttons/press"
HW_SPEECH = "rhino/hw/speech"
WORLD_TRUTH = "rhino/world/truth"  # never read by src_agent or perception modules
WORLD_EVENTS = "rhino/world/events"


def data(module: str, topic: str) -> str:
    return f"{ROOT}/{module}/{topic}"


def srv(module: str, name: str) -> str:
    return f"{ROOT}/{module}/srv/{name}"


# An action's parts: queryables (the goal, its cancel, and get_result, which answers a goal's
# result to a client that missed its publication) and published data (feedback, result).
ACT_QUERIES = ("goal", "cancel", "get_result")
ACT_PARTS = (*ACT_QUERIES, "feedback", "result")


def act(module: str, name: str, part: str) -> str:
    if part not in ACT_PARTS:
        raise ValueError(f"unknown action part {part!r}")
    return f"{ROOT}/{module}/act/{name}/{part}"


def alive(module: str) -> str:
    return f"{ROOT}/alive/{module}"


def progress(module: str) -> str:
    return f"{ROOT}/{module}/progress"


def status(module: str) -> str:
    return f"{ROOT}/{module}/status"


def module_of(key: str) -> str:
    """The module a key belongs to ('rhino/colli/act/goto/goal' -> 'colli')."""
    parts = key.split("/")
    return parts[2] if len(parts) > 2 and parts[1] == "alive" else (parts[1] if len(parts) > 1 else "")


def matches(pattern: str, key: str) -> bool:
    """Whether a concrete `key` is one of zenoh key expression `pattern`'s keys: `*` stands for
    one chunk, `**` for any number of chunks (`rhino/*/status`, `rhino/hw/**`)."""
    return _matches(pattern.split("/"), key.split("/"))


def _matches(pat: list[str], key: list[str]) -> bool:
    if not pat:
        return not key
    head, rest = pat[0], pat[1:]
    if head == "**":
        return any(_matches(rest, key[i:]) for i in range(len(key) + 1))
    if not key:
        return False
    return (head == "*" or head == key[0]) and _matches(rest, key[1:])
