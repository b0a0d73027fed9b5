"""Latest-value slots and the threads that fill them from devices.

Each device (glove, VR controller, camera) is read by its own :class:`DeviceThread`
into a :class:`Slot`; the session's main loop only reads slots, so a slow or hung
device never blocks it (the paper's supplement, "multi-threaded device communication").
A device that can say when a new sample is there (``wait``: a glove's receiver wakes
on each datagram) is read the moment it arrives; any other is polled at ``rate_hz``.
With ``threaded=False`` the owner calls :meth:`DeviceThread.poll` itself: the same
path, deterministic on simulated time.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from typetele.errors import TypeteleError

T = TypeVar("T")
Clock = Callable[[], float]
WAIT_SLICE_S = 0.05  # a thread waiting on its device looks at its stop flag at least this often, s


@dataclass(frozen=True)
class Sample(Generic[T]):
    """A value in a slot: what the device gave, when the slot received it (s, owner's clock), its number."""

    value: T
    received: float
    seq: int


class Slot(Generic[T]):
    """Thread-safe holder of the newest value; readers never wait for writers for long."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._sample: Sample[T] | None = None

    def put(self, value: T, received: float) -> None:
        with self._lock:
            seq = 1 if self._sample is None else self._sample.seq + 1
            self._sample = Sample(value, received, seq)

    def get(self) -> Sample[T] | None:
        """The newest sample, or ``None`` before the first."""
        with self._lock:
            return self._sample

    def clear(self) -> None:
        with self._lock:
            self._sample = None


@dataclass(frozen=True)
class DeviceHealth:
    """How a device is doing.

    Attributes:
        name: the device's name in the session.
        state: ``"waiting"`` (nothing yet), ``"ok"``, ``"stale"`` (nothing new for
            longer than its timeout) or ``"dead"`` (its read raised; see ``error``).
        samples: new samples delivered so far.
        age_s: s since the newest new sample (``None`` before the first).
        error: what the read raised, for a dead device.
    """

    name: str
    state: str
    samples: int
    age_s: float | None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.state == "ok"


class DeviceThread(Generic[T]):
    """Reads ``read()`` into a :class:`Slot` on its own thread (or on demand): as samples arrive, or at ``rate_hz``.

    A read returning ``None`` or the same value as last time (``is`` identity, or an
    equal ``key``) is not a new sample. A read that raises marks the device dead;
    its thread ends and :meth:`health` reports the error.

    Args:
        name: for reports and the thread's name.
        read: non-blocking or blocking read of the device's newest value.
        rate_hz: polling rate of the thread, Hz (with ``wait``: how often it reads at least, and
            at least every ``WAIT_SLICE_S``).
        timeout_s: no new sample for longer than this is ``"stale"``, s.
        key: what identifies a sample (default: its ``timestamp`` attribute if any).
        clock: the owner's clock, s (the slot's receive times are on it).
        sleep: how the thread waits between polls (wall time; injectable).
        wait: ``wait(timeout_s) -> bool``, blocking until the device may have a new sample
            (True) or ``timeout_s`` passed (False); when given, the thread reads right after
            each wake instead of sleeping a polling period, so a sample waits for no poll.
            A ``wait`` that raises marks the device dead, as a read does.

    Attributes:
        on_sample: called (on the polling thread) right after each new sample went into
            the slot; a live loop sets it to wake up as soon as a sample arrives.
    """

    def __init__(
        self,
        name: str,
        read: Callable[[], T | None],
        *,
        rate_hz: float = 200.0,
        timeout_s: float = 0.25,
        key: Callable[[T], object] | None = None,
        clock: Clock = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        wait: Callable[[float], bool] | None = None,
    ) -> None:
        if rate_hz <= 0 or timeout_s <= 0:
            raise TypeteleError(f"device {name!r}: rate_hz and timeout_s must be > 0, got {rate_hz}, {timeout_s}")
        self.name = name
        self.read = read
        self.period = 1.0 / rate_hz
        self.timeout_s = timeout_s
        self.key = key or (lambda value: getattr(value, "timestamp", id(value)))
        self.clock = clock
        self.sleep = sleep
        self.wait = wait
        self.slot: Slot[T] = Slot()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_key: object = None
        self._last_new: float | None = None
        self.error: BaseException | None = None
        self.on_sample: Callable[[], None] | None = None

    # ------------------------------------------------------------ polling
    def poll(self) -> bool:
        """Read once; True when a new sample went into the slot. A dead device is not read again."""
        if self.error is not None:
            return False
        try:
            value = self.read()
        except Exception as exc:  # a device failure is reported, never raised into the loop
            self.error = exc
            return False
        if value is None:
            return False
        key = self.key(value)
        if self._last_key is not None and key == self._last_key:
            return False
        self._last_key = key
        now = self.clock()
        self._last_new = now
        self.slot.put(value, now)
        if self.on_sample is not None:
            self.on_sample()
        return True

    def _run(self) -> None:
        while not self._stop.is_set() and self.error is None:
            self.poll()
            if self.wait is None:
                self.sleep(self.period)
                continue
            try:
                self.wait(min(self.period, WAIT_SLICE_S))
            except Exception as exc:  # as a failed read: reported, never raised
                self.error = exc

    # ------------------------------------------------------------ lifecycle
    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Poll on a daemon thread until :meth:`stop`."""
        if self.running:
            raise TypeteleError(f"device thread {self.name!r} is already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"device-{self.name}", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 1.0) -> bool:
        """Ask the thread to end and join it; False when it is stuck in a read (it is left as a daemon)."""
        self._stop.set()
        if self._thread is None:
            return True
        self._thread.join(timeout)
        stuck = self._thread.is_alive()
        self._thread = None
        return not stuck

    # ------------------------------------------------------------ health
    def health(self, now: float | None = None) -> DeviceHealth:
        now = self.clock() if now is None else now
        sample = self.slot.get()
        samples = 0 if sample is None else sample.seq
        age = None if self._last_new is None else now - self._last_new
        if self.error is not None:
            return DeviceHealth(self.name, "dead", samples, age, f"{type(self.error).__name__}: {self.error}")
        if age is None:
            return DeviceHealth(self.name, "waiting", samples, None)
        return DeviceHealth(self.name, "stale" if age > self.timeout_s else "ok", samples, age)
