"""Plan parameters of the Recipe process modules → requests to Recipe's capture server.

Plans write the book's keywords (``:OPERATOR :CANNY``, ``:CAMERA :PANTILT``, ``:SIZE (240 320)``,
``:METHOD :HOUGH``); Recipe names operators and choices in lower case with ``_``. Fluent-valued
parameters are the caller's output ports and never travel; a fluent that has no value yet where
an image is needed (``false``, the initial value of the book's local fluents) is a clear error.
Nothing here imports middleware.
"""

from __future__ import annotations

import math
from typing import Any

from src_agent.rpl import Fluent

PORTS = frozenset({"image", "roi", "operator", "server", "timeout", "images", "done"})


def word(value: Any) -> str:
    """``:IMAGE-REGION-WITH-MOTION`` → ``image-region-with-motion``."""
    if not isinstance(value, str) or not value.strip(":"):
        raise ValueError(f"expected a keyword, got {value!r:.40}")
    return value.lstrip(":").lower()


def operator_name(value: Any) -> str:
    """``:MATCH-LINES`` → ``match_lines`` (Recipe's operator names)."""
    return word(value).replace("-", "_")


def _plain(value: Any) -> Any:
    if isinstance(value, str) and value.startswith(":"):
        return operator_name(value)
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def _index(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{what} is not an index of Recipe's tables yet (got {value!r:.30})")
    return value


def _numbers(value: Any, n: int, what: str) -> list[float]:
    if (
        not isinstance(value, (tuple, list))
        or len(value) != n
        or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value
        )
    ):
        raise ValueError(f"{what} must be {n} numbers, got {value!r:.60}")
    return [float(v) for v in value]


def _truth(value: Any) -> bool:
    if isinstance(value, str):
        return word(value) in ("true", "t", "yes")
    return bool(value)


def grab_request(params: dict[str, Any]) -> dict[str, Any]:
    """GRAB-IMAGE(:CAMERA :PANTILT :SIZE (240 320) :COLOUR :TRUE) → srv/grab."""
    rows, columns = _numbers(params.get("size", (240, 320)), 2, ":size (rows columns)")
    colour = params.get("colour", params.get("color", True))
    return {
        "camera": word(params.get("camera", ":PANTILT")),
        "height": int(rows),
        "width": int(columns),
        "colour": _truth(colour),
    }


def process_request(params: dict[str, Any]) -> dict[str, Any]:
    """PROCESS-IMAGE(:IMAGE i :ROI r :OPERATOR :CANNY :THRESHOLD 80 ...) → srv/process.

    Parameters other than the ports are the operator's, named with ``_`` for ``-``.
    """
    request: dict[str, Any] = {"operator": operator_name(params.get("operator"))}
    roi = params.get("roi")
    if roi is not None and roi is not False:
        request["roi"] = _index(roi, ":roi")
    else:
        request["image"] = _index(params.get("image"), ":image")
    for key in ("server", "timeout"):
        if key in params:
            request[key] = params[key]
    if "images" in params:
        if not isinstance(params["images"], (tuple, list)):
            raise ValueError(":images is a list of image indices")
        request["images"] = [_index(i, ":images") for i in params["images"]]
    request["params"] = {
        k.replace("-", "_"): _plain(v)
        for k, v in params.items()
        if k not in PORTS and not isinstance(v, Fluent)
    }
    return request


def create_roi_request(params: dict[str, Any]) -> dict[str, Any]:
    """RPL-CREATE-ROI(:IMAGE i :BORDERS ((x0 y0) (x1 y1))) or (:IMAGE i :LINE (x1 y1 x2 y2)
    :MARGIN m): the rectangle as the create_roi operator's, clipped to the frame by Recipe."""
    if "borders" in params:
        borders = params["borders"]
        if not isinstance(borders, (tuple, list)) or len(borders) != 2:
            raise ValueError(f":borders is ((x0 y0) (x1 y1)), got {borders!r:.60}")
        (x0, y0), (x1, y1) = (_numbers(b, 2, "a corner of :borders") for b in borders)
        rect = [min(x0, x1), min(y0, y1), abs(x1 - x0), abs(y1 - y0)]
    elif "line" in params:
        x1, y1, x2, y2 = _numbers(params["line"], 4, ":line (x1 y1 x2 y2)")
        [m] = _numbers([params.get("margin", 10)], 1, ":margin")
        rect = [min(x1, x2) - m, min(y1, y2) - m, abs(x2 - x1) + 2 * m, abs(y2 - y1) + 2 * m]
    else:
        raise ValueError("RPL-CREATE-ROI needs :borders or :line")
    request = {
        "image": _index(params.get("image"), ":image"),
        "operator": "create_roi",
        "params": {"rect": rect},
    }
    if "server" in params:
        request["server"] = params["server"]
    return request


def watch_request(params: dict[str, Any]) -> dict[str, Any]:
    """START-WATCHING-OUT-FOR-VISUAL-EVENTS(:CLASS :IMAGE-REGION-WITH-MOTION :PERIOD 0.25)."""
    request: dict[str, Any] = {
        "action": "start",
        "class": word(params.get("class", ":IMAGE-REGION-WITH-MOTION")),
    }
    for key in ("period", "server", "width", "height"):
        if key in params:
            request[key] = params[key]
    return request


def module_request(params: dict[str, Any]) -> dict[str, Any]:
    """LOAD-/UNLOAD-RECIPE-MODULE(:NAME :EDGES)."""
    request = {"module": operator_name(params.get("name"))}
    if "server" in params:
        request["server"] = params["server"]
    return request
