"""Start a module of this package as a child interpreter that talks over two private pipes.

The child is ``python -m MODULE READ_FD WRITE_FD``: a fresh interpreter (nothing of the
parent's threads or ``__main__`` is copied) that imports this very ``typetele`` and has
an interpreter lock of its own, so whatever it does never stalls the parent's threads.
Its stdin is closed; its stdout and stderr stay the parent's.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from multiprocessing.connection import Connection


def spawn_child(module: str) -> tuple[subprocess.Popen[bytes], Connection, Connection]:
    """Start ``module``; the process, the connection to send it requests and the one to read its answers."""
    package_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # above typetele/
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)}
    to_child_r, to_child_w = os.pipe()
    to_parent_r, to_parent_w = os.pipe()
    try:
        process = subprocess.Popen([sys.executable, "-m", module, str(to_child_r), str(to_parent_w)],
                                   pass_fds=(to_child_r, to_parent_w), stdin=subprocess.DEVNULL,
                                   start_new_session=True, env=env)
    except BaseException:
        for fd in (to_child_w, to_parent_r):
            os.close(fd)
        raise
    finally:
        os.close(to_child_r)
        os.close(to_parent_w)
    return process, Connection(to_child_w, readable=False), Connection(to_parent_r, writable=False)


def yield_cpu(niceness: int) -> None:
    """In the child: raise its niceness by ``niceness``, so it yields the CPU to the parent when both want it.

    A child's work is background work (a model, pictures, a web page), while the parent
    runs the control loop; an unprivileged process cannot lower a niceness again.
    """
    with contextlib.suppress(OSError):
        os.nice(niceness)


def child_connections() -> tuple[Connection, Connection]:
    """In the child: the connections to read requests from and to send answers on (from ``sys.argv``)."""
    return Connection(int(sys.argv[1]), writable=False), Connection(int(sys.argv[2]), readable=False)


def end_child(process: subprocess.Popen[bytes], timeout_s: float) -> None:
    """Wait ``timeout_s`` for the child to end; terminate it, then kill it, when it does not."""
    try:
        process.wait(timeout_s)
        return
    except subprocess.TimeoutExpired:
        pass
    process.terminate()
    try:
        process.wait(timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout_s)
