"""Closed-loop rollouts of a trained policy in the simulator, judged by the task's success check.

The loop is the teleoperation session's, with the policy in the operator's place: the
same arm controllers (Cartesian twists towards a wrist target, stale-input watchdog)
and hand controllers (rate-limited joint targets) run at the session's rate on
simulated time, and at the recording rate (the store's fps) the rollout observes as
the recorder did (the camera's world-frame cloud cropped, voxel- and randomly sampled
with the store's settings; the measured wrist poses and joints) and posts the next
action of the current chunk. When a chunk is used up, the policy infers the next one
from the last ``n_obs_steps`` observations (the first observation repeated at the
start). Each action is the controllers' target until the next frame (``execution="hold"``, the default), or
the targets move from it towards the chunk's next action over the frame (``"interpolate"``). A rollout ends
when the success has held 0.2 s or the time limit passes.

A non-finite action stops the robot (emergency stop: zero twists, hands holding their
posture) and raises :class:`PolicyError`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from typetele.policy.errors import PolicyError
from typetele.policy.wrist_rotation import decode, encode

F32Array = npt.NDArray[np.float32]
SIDES = ("left", "right")
#: how a rollout turns the policy's actions (one per recorded frame) into controller targets; see SimPolicyRig.run
EXECUTIONS = ("hold", "interpolate")


def check_execution(execution: str) -> None:
    """Refuse an ``execution`` not in :data:`EXECUTIONS`."""
    if execution not in EXECUTIONS:
        raise PolicyError(f"unknown execution {execution!r}; valid: {', '.join(EXECUTIONS)}")


@dataclass(frozen=True)
class RolloutResult:
    """How one rollout went (times in simulated seconds, except the wall and inference times).

    Attributes:
        success: the task's success held for 0.2 s at some moment; first at ``success_s``.
        duration_s: how long the rollout ran.
        inferences: chunks the policy inferred; ``inference_s``: their mean wall time, s.
        video: the mp4 written, if any.
    """

    task: str
    seed: int
    success: bool
    success_s: float | None
    duration_s: float
    wall_s: float
    frames: int
    inferences: int
    inference_s: float
    video: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class ActionSource(Protocol):
    """What drives a rollout: an action (44,) per recorded frame from that frame's observation."""

    inference_s: list[float]

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, cloud: npt.ArrayLike, state: npt.ArrayLike) -> F32Array: ...

    def peek(self) -> F32Array | None:
        """The next frame's action when it is already known (the rest of a chunk), else ``None``."""
        ...


class ChunkRunner:
    """The policy side of a rollout, independent of the robot: observations in, one action per frame out.

    Args:
        model: a :class:`~typetele.policy.model.DiffusionPolicy` in eval mode.
        device: where the model is.
        seed: seeds the denoising noise and the point subsets.
        traced: denoise through a TorchScript trace of the UNet (:class:`~typetele.policy.unet.TracedDenoiser`;
            the same sums, less time a chunk); False calls the UNet as it is.
    """

    def __init__(self, model: Any, *, device: str = "cpu", seed: int = 0, traced: bool = True) -> None:
        import torch

        from typetele.policy.unet import TracedDenoiser

        self.model, self.device = model, device
        self.config = model.config
        self.denoiser = TracedDenoiser(model.unet) if traced else None
        self.generator = torch.Generator().manual_seed(seed)
        self._obs: deque[tuple[F32Array, F32Array]] = deque(maxlen=self.config.n_obs_steps)
        self._chunk: deque[F32Array] = deque()
        self.inference_s: list[float] = []

    def reset(self, seed: int | None = None) -> None:
        self._obs.clear()
        self._chunk.clear()
        if seed is not None:
            self.generator.manual_seed(seed)

    def act(self, cloud: npt.ArrayLike, state: npt.ArrayLike) -> F32Array:
        """The action (44,) for this frame, given this frame's cloud (N, 3) m and recorded state (44,).

        The state is turned into the network's form (``config.rotation``) and each predicted action back into
        the recorded layout; an action whose wrist columns name no rotation comes back as NaN.
        """
        import torch

        observation = (np.asarray(cloud, dtype=np.float32), encode(state, self.config.rotation))
        if not self._obs:
            self._obs.extend([observation] * self.config.n_obs_steps)
        else:
            self._obs.append(observation)
        if not self._chunk:
            start = time.perf_counter()
            points = torch.from_numpy(np.stack([o[0] for o in self._obs])[None]).to(self.device)
            states = torch.from_numpy(np.stack([o[1] for o in self._obs])[None]).to(self.device)
            actions = self.model.predict(points, states, generator=self.generator, denoiser=self.denoiser)["action"][0]
            self._chunk.extend(decode(actions.float().cpu().numpy(), self.config.rotation))
            self.inference_s.append(time.perf_counter() - start)
        return self._chunk.popleft()

    def peek(self) -> F32Array | None:
        return self._chunk[0] if self._chunk else None


class SimPolicyRig:
    """A simulated task scene observed and driven as in the recordings (see the module docstring).

    Args:
        task: the task's name.
        observation: the checkpoint's observation settings (``config.json``'s ``observation``).
        fps: the recording rate, frames per simulated second.
    """

    def __init__(self, task: str, observation: dict[str, Any], fps: float) -> None:
        from typetele.control.safety import EmergencyStop
        from typetele.record.pointcloud import CropBox
        from typetele.sim.tasks import make_task
        from typetele.teleop.rig import SimRig
        from typetele.teleop.session import SessionConfig

        self.task_name = task
        self.sim = SimRig(make_task(task), width=int(observation["width"]), height=int(observation["height"]),
                          fast_render=bool(observation.get("fast_render", True)))
        self.observation = observation
        self.crop = CropBox(lo=observation["crop_lo"], hi=observation["crop_hi"])
        self.fps = fps
        self.session_config = SessionConfig.simulated(record_fps=fps)
        self.estop = EmergencyStop()

    def close(self) -> None:
        self.sim.close()

    def observe(self, sampler: Any) -> tuple[F32Array, F32Array, npt.NDArray[np.uint8]]:
        """(cloud (N, 3), state (44,), rgb) now."""
        from typetele.record.frame import pack_state

        rig = self.sim.rig
        frame = rig.camera.read()  # type: ignore[union-attr]
        cloud = sampler(frame.point_cloud(frame="world", stride=int(self.observation.get("depth_stride", 1))))
        state = pack_state(rig.world_T_palm("left"), rig.world_T_palm("right"), rig.hands["left"].read_joints(),
                           rig.hands["right"].read_joints())
        return cloud, state, frame.rgb

    def run(self, runner: ActionSource, seed: int, *, limit_s: float | None = None, hold_s: float = 0.2,
            video: Path | None = None, on_frame: Callable[[float], None] | None = None,
            execution: str = "hold") -> RolloutResult:
        """One rollout on ``seed``; ``limit_s`` defaults to 1.5 x the task's time limit (as the demonstrations).

        ``execution``: ``hold`` keeps each frame's action as the target until the next frame; ``interpolate``
        moves the targets from each action towards the next one of the chunk over the frame, as the operator's
        targets moved between the recorded frames (the last action of a chunk is held).
        """
        check_execution(execution)
        from typetele.control.arm_controller import ArmController
        from typetele.control.hand_controller import HandController
        from typetele.record.frame import unpack_poses
        from typetele.record.pointcloud import PointCloudSampler
        from typetele.sim.success import SuccessMonitor
        from typetele.teleop.wrist import WristMapping

        sim, cfg = self.sim, self.session_config
        rig = sim.rig
        wall = time.perf_counter()
        sim.reset(seed)
        runner.reset(seed)
        self.estop.release()
        sampler = PointCloudSampler(crop=self.crop, voxel_size=float(self.observation["voxel_size"]),
                                    num_points=int(self.observation["cloud_points"]), seed=seed)
        first_inference = len(runner.inference_s)
        arms = {s: ArmController(rig.arms[s], cfg.arm, clock=rig.clock, estop=self.estop) for s in rig.arms}
        hands = {s: HandController(rig.hands[s], rig.hand_limits[s], max_joint_speed=cfg.max_hand_joint_speed,
                                   estop=self.estop) for s in rig.hands}
        wrists = WristMapping(rig.world_T_base, cfg.world_T_input)
        monitor = SuccessMonitor(sim.success, hold_s=hold_s)
        limit = limit_s or 1.5 * float(sim.task.time_limit)  # type: ignore[attr-defined]
        period, frame_period = 1.0 / cfg.rate_hz, 1.0 / self.fps
        t0, frames, ticks = sim.time, 0, 0
        frame_start, segment = t0, None
        pictures: list[npt.NDArray[np.uint8]] = []
        try:
            while sim.time - t0 < limit - 1e-9:
                now = sim.time
                if now - t0 + 1e-9 >= frames * frame_period:
                    cloud, state, rgb = self.observe(sampler)
                    action = runner.act(cloud, state)
                    frames += 1
                    if video is not None:
                        pictures.append(_video_frame(rgb, cloud))
                    if not np.all(np.isfinite(action)):
                        self.estop.engage("the policy produced a non-finite action")
                        for arm in arms.values():
                            arm.tick(now)
                        for hand in hands.values():
                            hand.tick(period)
                        raise PolicyError(f"rollout of {self.task_name} seed {seed}: the policy produced a "
                                          f"non-finite action at t = {now - t0:.2f} s; the robot was stopped")
                    frame_start = now
                    following = runner.peek() if execution == "interpolate" else None
                    # a non-finite next action is never blended: this frame holds, the next stops the robot
                    segment = (None if following is None or not np.all(np.isfinite(following))
                               else (unpack_poses(action), unpack_poses(following)))  # once a frame, not a tick
                    if segment is None:
                        left, right, q_left, q_right = unpack_poses(action)
                        for side, pose, q in (("left", left, q_left), ("right", right, q_right)):
                            arms[side].set_target(wrists.target(side, pose), stamp=now)
                            hands[side].set_target(q)
                if segment is not None:
                    fraction = min(1.0, (now - frame_start) / frame_period)
                    for side, pose, q in zip(SIDES, *blend(*segment, fraction), strict=True):
                        arms[side].set_target(wrists.target(side, pose), stamp=now)
                        hands[side].set_target(q)
                for arm in arms.values():
                    arm.tick(now)
                for hand in hands.values():
                    hand.tick(period)
                sim.advance(period)
                ticks += 1
                if ticks % 5 == 0:
                    monitor.update(sim.time - t0)
                    if on_frame is not None:
                        on_frame(sim.time - t0)
                    if monitor.achieved:
                        break
        finally:
            for arm in arms.values():
                arm.driver.send_twist(np.zeros(3), np.zeros(3))
        written = None
        if video is not None and pictures:
            from typetele.record.video import write_mp4

            write_mp4(pictures, video, self.fps)
            written = str(video)
        inference = runner.inference_s[first_inference:]
        return RolloutResult(task=self.task_name, seed=seed, success=monitor.achieved,
                             success_s=None if monitor.achieved_at is None else round(monitor.achieved_at, 3),
                             duration_s=round(sim.time - t0, 3), wall_s=round(time.perf_counter() - wall, 2),
                             frames=frames, inferences=len(inference),
                             inference_s=round(float(np.mean(inference)) if inference else 0.0, 4), video=written)


def blend(start: tuple, end: tuple, fraction: float) -> tuple[tuple, tuple]:
    """Targets ``fraction`` (0..1) of the way from ``start`` to ``end``, each the
    :func:`~typetele.record.frame.unpack_poses` of an action (44,) (left and right wrist, left and right joints).

    Returns:
        (left wrist, right wrist) poses (positions lerped, orientations slerped) and (left, right) (16,) joints.
    """
    from typetele.core.rotations import quat_slerp
    from typetele.devices.robot import Pose

    poses = tuple(Pose(pa.pos + fraction * (pb.pos - pa.pos), quat_slerp(pa.quat, pb.quat, fraction))
                  for pa, pb in zip(start[:2], end[:2], strict=True))
    joints = tuple(qa + fraction * (qb - qa) for qa, qb in zip(start[2:], end[2:], strict=True))
    return poses, joints


def _video_frame(rgb: npt.NDArray[np.uint8], cloud: F32Array) -> npt.NDArray[np.uint8]:
    """The camera image beside a picture of the cloud the policy saw."""
    from typetele.record.cloud_view import CloudView

    height, width = rgb.shape[:2]
    return np.concatenate([rgb, CloudView().render(cloud, height, width)], axis=1)


def run_rollouts(checkpoint: Path | str, task: str, seeds: Sequence[int], *, video_dir: Path | str | None = None,
                 limit_s: float | None = None, device: str | None = None,
                 log: Callable[[str], None] | None = None, execution: str = "hold") -> dict[str, Any]:
    """Roll the checkpoint's policy out on ``task`` for each seed; a summary with one entry per rollout.

    ``execution``: how actions become targets (:meth:`SimPolicyRig.run`).

    Returns:
        ``{"task", "checkpoint", "execution", "successes", "rollouts", "inference_hz", "results": [...]}``.
    """
    import torch

    from typetele.policy.checkpoint import load_policy
    from typetele.sim.tasks import make_task

    say = log or (lambda text: None)
    make_task(task)  # an unknown task is refused before the model loads
    check_execution(execution)
    if not seeds:
        raise PolicyError("no seeds to roll out on; valid: one or more seeds, e.g. --seeds 100-109")
    device = device or ("cuda" if torch.cuda.is_available() else "cpu")
    model, info = load_policy(checkpoint, device=device)
    trained_on = info.meta.get("task")
    if trained_on and trained_on != task:
        say(f"warning: {checkpoint} was trained on {trained_on!r} demonstrations, rolled out on {task!r}")
    from threadpoolctl import threadpool_limits

    rig = SimPolicyRig(task, info.meta["observation"], float(info.meta["fps"]))
    runner = ChunkRunner(model, device=device)
    results: list[RolloutResult] = []
    # numpy's BLAS threads busy-wait after each of the simulation's small products and take the cores from
    # torch's inference (182 ms a chunk with them, 97 ms without, on two cores); the products are too small to
    # gain from them
    limits = threadpool_limits(limits=1, user_api="blas")
    try:
        for seed in seeds:
            video = None if video_dir is None else Path(video_dir) / f"{task}_seed{seed:04d}.mp4"
            result = rig.run(runner, seed, limit_s=limit_s, video=video, execution=execution)
            results.append(result)
            say(f"{task} seed {seed}: {'success' if result.success else 'failed'} after {result.duration_s:.1f} s "
                f"simulated ({result.wall_s:.1f} s wall, {result.inferences} inferences of "
                f"{1000 * result.inference_s:.0f} ms)")
    finally:
        limits.restore_original_limits()
        rig.close()
    times = runner.inference_s
    return {"task": task, "checkpoint": str(checkpoint), "execution": execution,
            "successes": sum(r.success for r in results),
            "rollouts": len(results), "inference_hz": round(1.0 / float(np.mean(times)), 2) if times else None,
            "results": [r.as_dict() for r in results]}
