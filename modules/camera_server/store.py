"""A bounded store of grabbed images, addressed by id (the book's image table)."""

from __future__ import annotations

from collections import OrderedDict
from typing import Any


class ImageStore:
    def __init__(self, capacity: int = 32) -> None:
        self.capacity = capacity
        self._images: OrderedDict[int, dict[str, Any]] = OrderedDict()
        self._next = 1

    def add(self, image: dict[str, Any]) -> int:
        image_id = self._next
        self._next += 1
        self._images[image_id] = {**image, "id": image_id}
        while len(self._images) > self.capacity:
            self._images.popitem(last=False)
        return image_id

    def get(self, image_id: int) -> dict[str, Any]:
        try:
            return self._images[image_id]
        except KeyError:
            raise ValueError(f"no image {image_id} (kept: the last {self.capacity})") from None

    def __len__(self) -> int:
        return len(self._images)
