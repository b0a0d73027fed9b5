"""Training windows from a recorded store: ``data/point_cloud``, ``data/state``, ``data/action``, ``meta/episode_ends``.

As iDP3's ``SequenceSampler``: every frame of an episode starts a window of ``horizon``
frames, padded at the episode's edges by repeating its first frame ``To - 1`` times
before it and its last frame ``Ta - 1`` times after it, so an episode of L frames gives L
windows. A sample holds the window's first To clouds, each reduced to ``num_points``
random points (the same points for every step), the first To states and all H actions.
States and actions are held as the network sees them (``config.rotation``: the wrists'
rotation vectors, or their continuous 6-D form; :mod:`typetele.policy.wrist_rotation`).

The whole store is read into memory once (a 20-episode pick_place store of 4096-point
clouds is about 200 MB). Batches are a function of (seed, step) alone: training resumes
exactly, and DDP ranks take disjoint slices of the same global batch.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from typetele.policy.config import PolicyConfig
from typetele.policy.errors import PolicyError
from typetele.policy.wrist_rotation import ROTVEC_SLICES, encode

F32Array = npt.NDArray[np.float32]
#: a wrist rotation vector that jumps by more than this between two frames has crossed the wrap at pi, rad
WRAP_JUMP_RAD = 2.0


@dataclass(frozen=True)
class Batch:
    """Numpy arrays of one batch: points (B, To, n, 3), state (B, To, S), action (B, H, A)."""

    points: F32Array
    state: F32Array
    action: F32Array


class DemoDataset:
    """The episodes of a store (or those listed in ``episodes``) as training windows.

    Raises:
        PolicyError: the store has no point clouds, too few points, no episodes, or non-finite values.
        DatasetError: the store is not a TypeTele dataset or is damaged (one line naming it).
    """

    def __init__(self, path: Path | str, config: PolicyConfig, *, episodes: Sequence[int] | None = None) -> None:
        from typetele.record.reader import DatasetReader

        self.path = Path(path)
        self.config = config
        reader = DatasetReader(self.path)
        for name in ("point_cloud", "state", "action"):
            if name not in reader.array_names:
                raise PolicyError(f"{self.path}: no data/{name}; a policy needs point_cloud, state and action")
        if reader.num_episodes == 0:
            raise PolicyError(f"{self.path}: no committed episode to train on")
        chosen = list(range(reader.num_episodes)) if episodes is None else [int(e) for e in episodes]
        if not chosen:
            raise PolicyError(f"{self.path}: no episode chosen to train on")
        parts: dict[str, list[np.ndarray]] = {"point_cloud": [], "state": [], "action": []}
        lengths = []
        for index in chosen:
            episode = reader.episode(index)
            lengths.append(len(episode))
            for name, store in parts.items():
                store.append(np.asarray(episode.array(name), dtype=np.float32))
        self.episodes = chosen
        self.points = np.concatenate(parts["point_cloud"])
        recorded_state = np.concatenate(parts["state"])
        recorded_action = np.concatenate(parts["action"])
        self.lengths = np.asarray(lengths, dtype=np.int64)
        self.starts = np.concatenate([[0], np.cumsum(self.lengths)[:-1]]).astype(np.int64)
        for name, array in (("point_cloud", self.points), ("state", recorded_state), ("action", recorded_action)):
            bad = ~np.isfinite(array.reshape(len(array), -1)).all(axis=1)
            if bad.any():
                raise PolicyError(f"{self.path}: data/{name} has non-finite values in {int(bad.sum())} frame(s), "
                                  f"the first at frame {int(np.flatnonzero(bad)[0])} of the chosen episodes")
        if self.points.shape[1] < config.num_points:
            raise PolicyError(f"{self.path}: clouds of {self.points.shape[1]} points, but the policy takes "
                              f"{config.num_points}; valid: a preset or --num-points <= {self.points.shape[1]}")
        self.recorded_wrap_crossings = self._wrap_crossings(recorded_state, recorded_action)
        self.state = encode(recorded_state, config.rotation)
        self.action = encode(recorded_action, config.rotation)
        self.metadata = dict(reader.metadata)
        self.fps = reader.fps
        # window k of episode e starts at frame k - (To - 1): offsets from -(To - 1) to L - To
        episode_of = np.repeat(np.arange(len(chosen)), self.lengths)
        first = np.concatenate([np.arange(n) for n in self.lengths]) - (config.n_obs_steps - 1)
        self.window_episode, self.window_first = episode_of, first.astype(np.int64)

    def __len__(self) -> int:
        return len(self.window_first)

    @property
    def state_dim(self) -> int:
        return int(self.state.shape[1])

    @property
    def action_dim(self) -> int:
        return int(self.action.shape[1])

    def fingerprint(self) -> str:
        """sha256 of the chosen episodes' lengths, states and actions (names the training data in checkpoints)."""
        digest = hashlib.sha256()
        for array in (self.lengths, self.state, self.action):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()

    def wrap_crossings(self) -> int:
        """Frames where a wrist orientation the network sees (state or action) jumps at a wrap within an episode.

        Counts the recorded rotation vectors' jumps across pi under ``rotation="rotvec"``; the 6-D form has none.
        """
        return self.recorded_wrap_crossings if self.config.rotation == "rotvec" else 0

    def _wrap_crossings(self, state: F32Array, action: F32Array) -> int:
        count = 0
        for array in (state, action):
            for part in ROTVEC_SLICES:
                jump = np.linalg.norm(np.diff(array[:, part], axis=0), axis=1) > WRAP_JUMP_RAD
                jump[self.starts[1:] - 1] = False  # the step from one episode to the next
                count += int(jump.sum())
        return count

    def frame_indices(self, windows: npt.NDArray[np.int64], length: int) -> npt.NDArray[np.int64]:
        """(B, length) store rows of each window's first ``length`` frames, edge-padded within its episode."""
        ep = self.window_episode[windows]
        frames = self.window_first[windows][:, None] + np.arange(length)[None, :]
        frames = np.clip(frames, 0, self.lengths[ep][:, None] - 1)
        return self.starts[ep][:, None] + frames

    def batch(self, windows: npt.NDArray[np.int64], point_choice: npt.NDArray[np.int64]) -> Batch:
        """The samples of ``windows`` (B,), each cloud reduced to the points ``point_choice`` (B, n)."""
        cfg = self.config
        obs_rows = self.frame_indices(windows, cfg.n_obs_steps)
        act_rows = self.frame_indices(windows, cfg.horizon)
        points = self.points[obs_rows[:, :, None], point_choice[:, None, :]]
        return Batch(points=np.ascontiguousarray(points, dtype=np.float32), state=self.state[obs_rows],
                     action=self.action[act_rows])


class StepSampler:
    """Which windows and points make the global batch of step ``k``: shuffled epochs, a pure function of (seed, k).

    Args:
        windows: how many windows there are.
        global_batch: samples per step over all processes.
        cloud_points, num_points: points per stored cloud, and per sample.
        seed: the training seed.
    """

    def __init__(self, windows: int, global_batch: int, cloud_points: int, num_points: int, seed: int) -> None:
        self.windows, self.global_batch = windows, global_batch
        self.cloud_points, self.num_points, self.seed = cloud_points, num_points, seed
        self._perms: dict[int, npt.NDArray[np.int64]] = {}

    def _perm(self, epoch: int) -> npt.NDArray[np.int64]:
        if epoch not in self._perms:
            if len(self._perms) > 4:
                self._perms.clear()
            self._perms[epoch] = np.random.default_rng([self.seed, 0, epoch]).permutation(self.windows)
        return self._perms[epoch]

    def windows_for(self, step: int) -> npt.NDArray[np.int64]:
        """(global_batch,) window indices of step ``step``."""
        position = step * self.global_batch + np.arange(self.global_batch, dtype=np.int64)
        epochs, offsets = np.divmod(position, self.windows)
        return np.array([self._perm(int(e))[o] for e, o in zip(epochs, offsets, strict=True)], dtype=np.int64)

    def points_for(self, step: int) -> npt.NDArray[np.int64]:
        """(global_batch, num_points) point indices of step ``step``: a random subset per sample."""
        rng = np.random.default_rng([self.seed, 1, step])
        if self.num_points == self.cloud_points:
            return np.broadcast_to(np.arange(self.cloud_points), (self.global_batch, self.cloud_points))
        keys = rng.random((self.global_batch, self.cloud_points))
        return np.argpartition(keys, self.num_points - 1, axis=1)[:, : self.num_points]


def split_episodes(count: int, fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """(train, held-out) episode indices: ``round(fraction * count)`` held out (at least 1 when fraction > 0,
    and never all), chosen with ``seed``."""
    if fraction <= 0 or count < 2:
        return list(range(count)), []
    held = min(count - 1, max(1, round(fraction * count)))
    chosen = set(np.random.default_rng([seed, 2]).choice(count, size=held, replace=False).tolist())
    return [i for i in range(count) if i not in chosen], sorted(chosen)
