"""Names and shapes the capture server and the processing servers share.

Nothing here imports OpenCV: the capture server is meant to stay a light process.
"""

from __future__ import annotations

import re

NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}$")  # servers, operator modules, operators
Rect = tuple[int, int, int, int]  # x, y, w, h in pixels of the frame
