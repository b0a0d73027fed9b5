"""A second Python process for the slow work of a live session: retrieval, type ranking, thumbnails.

Loading the sentence-embedding model (torch) or compiling a posture scene holds
Python's interpreter lock for up to a second or two at a time; in the session's own
process that would freeze the control loop. :class:`HelperProcess` runs that work in
a child interpreter (``python -m typetele.teleop.helper_process``, so nothing of the
parent's threads or ``__main__`` is copied), and the session process never imports
torch. Requests go as pickles over two private pipes, one at a time (the caller's
thread waits without the lock). The child runs at a niceness of ``HELPER_NICENESS`` above
the session's, so its work takes the CPU only when the control loop leaves it; a child that dies is reported as a
:class:`HelperError` and the session goes on without what it would have given (the
console then ranks by category and shows no pictures; a new task is refused).
"""

from __future__ import annotations

import os
import threading
from typing import Any

from typetele.core.child_process import child_connections, end_child, yield_cpu
from typetele.errors import TypeteleError

HELPER_NICENESS = 10  # its work (a model, thumbnails rendered in software) waits while the control loop wants the CPU


class HelperError(TypeteleError):
    """The helper process failed a request, or is not running."""


def _serve(requests: Any, answers: Any) -> None:
    """The child's loop: answer ``(kind, args)`` requests until ``None`` or the pipe closes."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    yield_cpu(HELPER_NICENESS)
    from typetele.library import TypeLibrary

    library = TypeLibrary.load()
    tools: dict[str, Any] = {}

    def retriever() -> Any:
        if "retriever" not in tools:
            from typetele.retrieval.backends import make_retriever

            tools["retriever"] = make_retriever(tools.get("backend", "offline"), library).load()
        return tools["retriever"]

    def ranker() -> Any:
        if "ranker" not in tools:
            from typetele.viewer.ranking import TypeRanker

            index = getattr(retriever(), "index", None)
            tools["ranker"] = TypeRanker(library, index=index if index is not None else False)
        return tools["ranker"]

    def thumbnails() -> Any:
        if "thumbnails" not in tools:
            from typetele.viewer.thumbnails import Thumbnails

            tools["thumbnails"] = Thumbnails(library)
        return tools["thumbnails"]

    while True:
        try:
            request = requests.recv()
        except (EOFError, OSError):
            return
        if request is None:
            return
        kind, args = request
        try:
            if kind == "backend":
                tools["backend"] = args[0]
                answer: Any = True
            elif kind == "plan":
                answer = retriever().retrieve(args[0]).as_dict()
            elif kind == "rank":
                answer = ranker().rank(args[0], args[1], limit=args[2])
            elif kind == "thumbnail":
                thumbs = thumbnails()
                thumbs.size = args[2]
                answer = thumbs.render(args[0], args[1])
            elif kind == "ping":
                answer = "pong"
            else:
                raise HelperError(f"unknown request {kind!r}")
            answers.send(("ok", answer))
        except Exception as exc:
            answers.send(("error", f"{type(exc).__name__}: {exc}"))


class HelperProcess:
    """The child process and its pipe (see the module docstring); thread-safe :meth:`call`.

    Args:
        backend: retrieval backend the child uses for plans.
    """

    def __init__(self, *, backend: str = "offline") -> None:
        self.backend = backend
        self._lock = threading.Lock()
        self._send: Any = None
        self._recv: Any = None
        self._process: Any = None

    @property
    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def start(self) -> None:
        """Start the child interpreter on two pipes of its own (its stdout and stderr stay the terminal's)."""
        if self._process is not None:
            return
        from typetele.core.child_process import spawn_child

        self._process, self._send, self._recv = spawn_child("typetele.teleop.helper_process")
        if self.backend != "offline":
            self.call("backend", self.backend)

    def stop(self, timeout_s: float = 5.0) -> None:
        """Ask the child to end (terminate it when it is busy, or does not end within ``timeout_s``).

        A thread waiting for an answer then gets a :class:`HelperError`."""
        process, self._process = self._process, None
        if process is None:
            return
        if self._lock.acquire(timeout=0.2):  # idle: ask it to end
            try:
                self._send.send(None)
            except (OSError, ValueError):
                pass
            finally:
                self._lock.release()
        else:  # busy with a long request (a model load), or stuck: end it now
            process.terminate()
        end_child(process, timeout_s)
        self._send.close()
        self._recv.close()

    def call(self, kind: str, *args: Any, timeout_s: float | None = None) -> Any:
        """Send one request and wait for its answer (``timeout_s``: give up after that long)."""
        if not self.running:
            raise HelperError("the helper process is not running")
        with self._lock:
            try:
                self._send.send((kind, args))
                if timeout_s is not None and not self._recv.poll(timeout_s):
                    raise HelperError(f"the helper process took over {timeout_s:.0f} s for {kind!r}")
                status, answer = self._recv.recv()
            except (EOFError, OSError, BrokenPipeError, ValueError) as exc:
                raise HelperError(f"the helper process died ({type(exc).__name__})") from exc
        if status != "ok":
            raise HelperError(f"{kind} failed in the helper process: {answer}")
        return answer

    # ------------------------------------------------------------------ the requests
    def plan(self, command: str, library: Any) -> Any:
        """The retrieved :class:`~typetele.retrieval.plan.Plan` of ``command``."""
        from typetele.retrieval.plan import plan_from_dict

        return plan_from_dict(self.call("plan", command), library)

    def rank(self, description: str, planned: str | None, limit: int | None = None) -> list[str]:
        """See :meth:`typetele.viewer.ranking.TypeRanker.rank`."""
        return list(self.call("rank", description, planned, limit))

    def thumbnail(self, type_id: str, side: str, size: int = 160) -> Any:
        """See :meth:`typetele.viewer.thumbnails.Thumbnails.render`."""
        return self.call("thumbnail", type_id, side, size)


if __name__ == "__main__":  # the child: python -m typetele.teleop.helper_process READ_FD WRITE_FD
    _serve(*child_connections())
