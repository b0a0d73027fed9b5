"""Process settings for threads that run control loops: a short interpreter switch, one BLAS thread.

A live session and a robot station run their control loops, device readers and
streams as threads of one Python process, so each waits for the interpreter lock:

- ``sys.setswitchinterval``: a thread that wants the lock gets it within
  ``GIL_SWITCH_INTERVAL_S`` of asking (Python's default is 5 ms);
- one BLAS thread: numpy's OpenBLAS starts a worker per core and, after each product,
  its workers busy-wait for the next. A process doing small products many times a
  second (poses, IK, point clouds) then loses a core to spinning and gains nothing.
  Measured in a live session recording at 15 fps on two cores: 0.7 of a core spun;
  the glove-to-command p99 was 8.8 ms with it, 5.2 ms without.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

GIL_SWITCH_INTERVAL_S = 0.0005  # s


def tune_for_control_threads() -> Callable[[], None]:
    """Apply both settings to this process; returns the function that puts them back."""
    from threadpoolctl import threadpool_limits

    interval = sys.getswitchinterval()
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    limits = threadpool_limits(limits=1, user_api="blas")

    def restore() -> None:
        limits.restore_original_limits()
        sys.setswitchinterval(interval)

    return restore
