"""Stretch | contract pictures of a type on one hand, rendered on a worker thread and kept.

The console asks :meth:`Thumbnails.get` on every update; the first ask queues a
render and returns ``None`` until it is done. The render is the library's
:func:`~typetele.library.render.type_images` (offscreen, on the worker's own GL
context), or any ``render(type_id, side, size)`` given, such as the live session's
helper process (compiling a posture scene holds the interpreter lock for a second).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

Image = npt.NDArray[np.uint8]


class Thumbnails:
    """A cache of (H, 2W, 3) uint8 images keyed by (type id, side), filled by one worker thread.

    Args:
        library: the type library.
        size: each half's width and height, px.
        hand_for_side: side -> hand model name.
        render: ``render(type_id, side, size) -> image`` used by the worker (default: :meth:`render`).
    """

    def __init__(self, library: Any, *, size: int = 160, hand_for_side: dict[str, str] | None = None,
                 render: Callable[[str, str, int], Image] | None = None) -> None:
        self.library = library
        self._render = render
        self.size = size
        self.hand_for_side = hand_for_side or {"left": "leap_left", "right": "leap_right"}
        self._images: dict[tuple[str, str], Image | None] = {}
        self._queue: queue.Queue[tuple[str, str] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self.errors: dict[tuple[str, str], str] = {}

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="console-thumbnails", daemon=True)
            self._thread.start()

    def stop(self, timeout_s: float = 1.0) -> None:
        """End the worker after its current render (a daemon: a render that hangs does not hold the exit)."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join(timeout_s)
            self._thread = None

    def get(self, type_id: str, side: str) -> Image | None:
        """The picture if rendered, else ``None`` (and a render is queued once)."""
        key = (type_id, side)
        with self._lock:
            if key in self._images:
                return self._images[key]
            self._images[key] = None
        self._queue.put(key)
        return None

    def render(self, type_id: str, side: str) -> Image:
        """Render now, on the calling thread: stretch on the left, contract on the right."""
        from typetele.library.render import type_images

        kind = self.library.get(type_id)
        hand = self.hand_for_side[side]
        role = kind.hand_roles.get(side) if kind.bimanual else None
        views = type_images(kind, hand, self.library.vectors, role, size=self.size)
        stretch, contract = next(iter(views.values()))  # the first view: the palm side
        return np.concatenate([stretch, contract], axis=1)

    def _run(self) -> None:
        while (key := self._queue.get()) is not None:
            try:
                image = self._render(*key, self.size) if self._render is not None else self.render(*key)
            except Exception as exc:  # a type that cannot be drawn shows no picture; the console goes on
                self.errors[key] = f"{type(exc).__name__}: {exc}"
                continue
            with self._lock:
                self._images[key] = image
