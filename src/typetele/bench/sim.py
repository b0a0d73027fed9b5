"""Figures of the simulated robot: real-time factor, RGB-D render time, control-thread jitter."""

from __future__ import annotations

import time

import numpy as np


def real_time_factor(seconds: float = 4.0) -> float:
    """Simulated seconds per wall second of the full bimanual scene (tasks' objects absent, no rendering)."""
    from typetele.sim.world import World

    world = World.create()
    rng = np.random.default_rng(0)
    steps = int(seconds / world.model.opt.timestep)
    for side in ("left", "right"):
        world.arms[side].send_twist(np.array([0.05, 0.0, -0.03]), np.zeros(3))
        world.hands[side].command(rng.uniform(0.0, 0.6, 16))
    start = time.perf_counter()
    world.step(steps)
    return seconds / (time.perf_counter() - start)


def render_ms(frames: int = 10, *, quality: bool = False) -> dict[str, float]:
    """Median and min ms of one 640x480 RGB-D frame (RGB + metric depth) of the full scene.

    ``quality=False`` is the camera's default fast mode (one draw, simplified meshes).
    """
    from typetele.sim.camera import SimCamera
    from typetele.sim.world import World

    world = World.create()
    camera = SimCamera(world.model, world.data, quality=quality)
    camera.read()  # warm-up (context, textures)
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        camera.read()
        times.append(time.perf_counter() - start)
    camera.close()
    return {"render_ms_median": 1e3 * float(np.median(times)), "render_ms_min": 1e3 * float(np.min(times))}


def control_jitter(seconds: float = 3.0, rate_hz: float = 100.0) -> dict[str, float]:
    """Period jitter of the arm control thread driving a simulated arm while the main thread steps physics."""
    from typetele.control.arm_controller import ArmControlConfig, ArmController
    from typetele.devices.robot import Pose
    from typetele.sim.world import World

    world = World.create()
    arm = world.arms["right"]
    controller = ArmController(arm, ArmControlConfig(rate_hz=rate_hz))
    start_pose = arm.read_pose()
    controller.start()
    end = time.perf_counter() + seconds
    try:
        while time.perf_counter() < end:  # a main loop at its own, irregular rate
            phase = time.perf_counter() % 2.0
            controller.set_target(Pose(start_pose.pos + np.array([0.1 * np.sin(np.pi * phase), 0, 0]), start_pose.quat))
            world.step(5)
            time.sleep(0.002)
    finally:
        controller.stop()
    stats = controller.loop.jitter()
    return {"rate_hz": rate_hz, "ticks": controller.loop.ticks, "period_ms_mean": 1e3 * stats["mean"],
            "jitter_ms_p50": 1e3 * stats["p50"], "jitter_ms_p99": 1e3 * stats["p99"],
            "jitter_ms_max": 1e3 * stats["max"]}


def run_sim_bench(*, sim_seconds: float = 4.0, frames: int = 10, jitter_seconds: float = 3.0) -> dict[str, float]:
    """All figures in one dict."""
    result: dict[str, float] = {"real_time_factor": real_time_factor(sim_seconds)}
    result.update(render_ms(frames))
    result.update(control_jitter(jitter_seconds))
    return result
