"""Kills a store's writer at a chosen filesystem write: a helper process for the kill-point tests.

Run as a script. Each stdin line ``KILL_AT MODE SCENARIO PATH`` forks a child that
opens a writer on PATH (``create``: a new store; ``append``: an existing one, which
it repairs first) and records one 2-frame episode, counting every write it makes (zarr's
``LocalStore.set``/``set_if_not_exists``/``delete`` and ``os.rename``). At write
number KILL_AT (1-based) the child SIGKILLs itself: before the write (``MODE`` =
``before``) or, for a file write, after leaving the half-written ``*.partial``
temporary file zarr's atomic write would leave (``torn``). ``KILL_AT`` 0 runs to the
end. One JSON line per request answers: how the child ended and the writes it saw.

The imports happen once, here, so each child only forks (zarr resets its IO thread
after a fork); this parent never opens a store.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import uuid
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from zarr.storage import LocalStore

from conftest import H, N, W, make_frame
from typetele.record import EpisodeWriter

FRAMES = 2


def _install_hooks(kill_at: int, mode: str, report: int) -> list[str]:
    writes: list[str] = []

    def hit(label: str, torn: Path | None = None, payload: bytes = b"") -> None:
        writes.append(label)
        if len(writes) != kill_at:
            return
        if mode == "torn" and torn is not None:
            torn.parent.mkdir(parents=True, exist_ok=True)
            torn.with_suffix(f".{uuid.uuid4().hex}.partial").write_bytes(payload[: len(payload) // 2])
        os.write(report, (json.dumps({"killed_at": label}) + "\n").encode())
        os.kill(os.getpid(), signal.SIGKILL)

    set_, set_new, delete = LocalStore.set, LocalStore.set_if_not_exists, LocalStore.delete

    async def hooked_set(self, key, value):  # type: ignore[no-untyped-def]
        hit(f"set {key}", Path(self.root) / key, value.to_bytes())
        return await set_(self, key, value)

    async def hooked_set_new(self, key, value):  # type: ignore[no-untyped-def]
        hit(f"set_if_not_exists {key}", Path(self.root) / key, value.to_bytes())
        return await set_new(self, key, value)

    async def hooked_delete(self, key):  # type: ignore[no-untyped-def]
        hit(f"delete {key}")
        return await delete(self, key)

    rename = os.rename

    def hooked_rename(src, dst, *args, **kwargs):  # type: ignore[no-untyped-def]
        hit(f"rename {Path(src).name} -> {Path(dst).name}")
        return rename(src, dst, *args, **kwargs)

    LocalStore.set, LocalStore.set_if_not_exists, LocalStore.delete = hooked_set, hooked_set_new, hooked_delete
    os.rename = hooked_rename
    return writes


def _child(kill_at: int, mode: str, scenario: str, path: str, report: int) -> None:
    writes = _install_hooks(kill_at, mode, report)
    writer = EpisodeWriter(path, num_points=N, rgb_shape=(H, W), rgb_codec="lossless")
    episode = writer.num_episodes
    writer.start_episode()
    for i in range(FRAMES):
        # the scenario as a type id: new to the store, so its type_ids are rewritten mid-episode
        writer.add_frame(make_frame(i, episode=episode, types=("tip_pinch", scenario)))
    writer.end_episode()
    os.write(report, (json.dumps({"writes": writes}) + "\n").encode())


def main() -> None:
    for line in sys.stdin:
        kill_at, mode, scenario, path = line.split(maxsplit=3)
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(read_end)
            try:
                _child(int(kill_at), mode, scenario, path.strip(), write_end)
            except BaseException as exc:  # report it: the test names what failed
                os.write(write_end, (json.dumps({"error": f"{type(exc).__name__}: {exc}"}) + "\n").encode())
            finally:
                os._exit(0)
        os.close(write_end)
        _, status = os.waitpid(pid, 0)
        with os.fdopen(read_end) as pipe:
            answer = json.loads(pipe.read() or "{}")
        answer["signal"] = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
        print(json.dumps(answer), flush=True)


if __name__ == "__main__":
    main()
