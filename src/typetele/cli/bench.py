"""``typetele bench ...``: benchmarks. Each prints measured numbers; ``--json`` ends with one JSON line."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import folder_path, make_app, positive, print_json, wrap_errors
from typetele.cli.policy_cmds import EXECUTION_HELP, known_execution

app = make_app()


def _report(result: dict, json_output: bool, *, number_format: str = "") -> None:
    """One aligned line per figure, then (with ``--json``) the figures as one JSON line."""
    for key, value in result.items():
        shown = format(value, number_format) if number_format and isinstance(value, (int, float)) else value
        typer.echo(f"{key:>32}: {shown}")
    if json_output:
        print_json(result)


@app.command("foundation")
@wrap_errors
def foundation(
    repeats: int = typer.Option(20000, min=1, help="FK calls to time."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Import time, library load time and fingertip FK time of both LEAP hands."""
    from typetele.bench.foundation import run_foundation_bench

    result = run_foundation_bench(repeats=repeats)
    _report(result, json_output)


@app.command("mapping")
@wrap_errors
def mapping(
    frames: int = typer.Option(1000, min=1, help="Bimanual frames streamed through both mappers."),
    type_id: str | None = typer.Option(None, "--type", help="Type to map (default: the first with LEAP postures)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """The type-guided mapper against the dex-retargeting baseline on one synthetic stream."""
    from typetele.bench.mapping import run_mapping_bench

    result = run_mapping_bench(frames=frames, type_id=type_id)
    for key, value in {**result["details"], **result["figures"]}.items():
        typer.echo(f"{key:>32}: {value}")
    if json_output:
        print_json(result["figures"])


@app.command("retrieval")
@wrap_errors
def retrieval(
    eval_set: str = typer.Option(
        None, "--set", help="A set: a JSON Lines file or builtin/dev/heldout; default: heldout, dev and builtin."
    ),
    backend: str = typer.Option("offline", "--backend", help="offline or openai."),
    ablation: bool = typer.Option(True, "--ablation/--no-ablation", help="Also run the reranker variants."),
    timing: bool = typer.Option(True, "--timing/--no-timing", help="Time commands idle and with a busy core."),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Show every failed environment and why."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Success of type retrieval per kind and style of command (held-out and dev sets), the ablation, and
    ms per command on an idle machine and with one core kept busy."""
    from typetele.bench.retrieval import ablation_lines, run_retrieval_bench

    result = run_retrieval_bench(eval_set=eval_set, backend=backend, ablation=ablation, timing=timing)
    if verbose:
        for failure in result["failures"]:
            typer.echo(f"FAIL {failure['set']} {failure['id']}: {failure['command']}")
            for step in (failure["plan"] or {"steps": []})["steps"]:
                typer.echo(f"    left={step['left']} right={step['right']}  {step['description']}")
            for reason in failure["reasons"]:
                typer.echo(f"    ! {reason}")
    for key, value in result["figures"].items():
        if not key.startswith("ablation_"):
            typer.echo(f"{key:>32}: {value}")
    if result["ablation"]:
        typer.echo("ablation (success %):")
        for line in ablation_lines(result["ablation"]):
            typer.echo(line)
    if json_output:
        print_json(result["figures"])


@app.command("sim")
@wrap_errors
def sim(
    sim_seconds: float = typer.Option(4.0, callback=positive, help="Simulated seconds of the bimanual scene to time."),
    frames: int = typer.Option(10, min=1, help="RGB-D frames to render."),
    jitter_seconds: float = typer.Option(3.0, callback=positive, help="Seconds of the arm control thread to measure."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Real-time factor of the bimanual scene, RGB-D render time and control-thread jitter."""
    from typetele.bench.sim import run_sim_bench

    result = run_sim_bench(sim_seconds=sim_seconds, frames=frames, jitter_seconds=jitter_seconds)
    _report(result, json_output, number_format=".4g")


@app.command("recording")
@wrap_errors
def recording(
    seconds: float = typer.Option(60.0, callback=positive, help="Length of the recorded episode, s (simulated)."),
    fps: float = typer.Option(15.0, callback=positive, help="Recording rate, frames per second."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """MB on disk of one episode (640x480 RGB, 4096-point clouds) and frames/s of the sampler and writer."""
    from typetele.bench.recording import run_recording_bench

    result = run_recording_bench(seconds=seconds, fps=fps)
    _report(result, json_output)


@app.command("latency")
@wrap_errors
def latency(
    frames: int = typer.Option(5000, min=1, help="Hand-input samples through the session."),
    switch_every: int = typer.Option(250, min=1, help="Step the plan (a type switch with blending) every N frames."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Software latency from a hand-input sample to the hand command (mapping + controller), p50/p99."""
    from typetele.bench.latency import run_latency_bench

    result = run_latency_bench(frames=frames, switch_every=switch_every)
    _report(result, json_output, number_format=".4g")


@app.command("faults")
@wrap_errors
def faults(
    floods: int = typer.Option(10000, min=1, help="Non-finite targets per flood (with a workspace box, then without)."),
    seed: int = typer.Option(0, help="Seed of the flood's mix of NaN, inf and zero-quaternion targets."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Arm faults in simulation: NaN/inf floods (non-finite commands that reached a driver, goal 0) and the
    time and travel until a dead or stalled control thread's arm is stopped."""
    from typetele.bench.faults import run_faults_bench

    _report(run_faults_bench(floods=floods, seed=seed), json_output)


@app.command("live")
@wrap_errors
def live(
    seconds: float = typer.Option(20.0, help="Seconds measured per mode (after a warm-up)."),
    modes: str = typer.Option("none,console,browser", help="Comma-separated: none, console, browser."),
    hand: str = typer.Option("synthetic", help="synthetic (in process) or rokoko (Studio datagrams over UDP "
                             "from a sender process)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """A live session in real time: glove sample to hand command, loop tick and jitter, the console's rate and cost."""
    from typetele.bench.live import run_live_bench

    result = run_live_bench(seconds=seconds, modes=tuple(m.strip() for m in modes.split(",") if m.strip()),
                            hand=hand, log=lambda text: typer.echo(text, err=True))
    _report(result, json_output)


@app.command("teleop")
@wrap_errors
def teleop(
    tasks: str = typer.Option("all", "--tasks", help="Comma-separated task names, or 'all' (the paper's nine)."),
    trials: int = typer.Option(20, "--trials", min=1, help="Trials per task and system."),
    seed: int = typer.Option(1000, "--seed", min=0, help="First trial's seed; trial k uses seed + k (tuning: 0-99)."),
    systems: str = typer.Option("type_guided,retargeting", "--systems", help="Comma-separated systems to run."),
    workers: int | None = typer.Option(None, "--workers", min=1, help="Processes (default: one per CPU core)."),
    out: Path = typer.Option(
        Path("out/bench_teleop"), "--out", callback=folder_path, help="Folder for the table, chart and frames."
    ),
    frames: bool = typer.Option(True, "--frames/--no-frames", help="Render a frame of each failure kind."),
    operator: str = typer.Option("practised", "--operator", help="The operator model: practised or scripted."),
    corrections: bool = typer.Option(True, "--corrections/--no-corrections",
                                     help="Let the operator correct the retrieved plan's types (off: as retrieved)."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line: {\"results\": [...]}."),
) -> None:
    """The paper's teleoperation experiment (Table 1) in simulation: type-guided against retargeting."""
    from typetele.experiment.runner import ExperimentConfig, run_experiment
    from typetele.sim.tasks import TASKS

    names = list(TASKS) if tasks.strip() == "all" else [t.strip() for t in tasks.split(",") if t.strip()]
    chosen_systems = [s.strip() for s in systems.split(",") if s.strip()]
    if not names or not chosen_systems:
        from typetele.errors import TypeteleError

        empty = "--tasks" if not names else "--systems"
        raise TypeteleError(f"{empty} names nothing; valid: comma-separated names (--tasks also takes 'all')")
    config = ExperimentConfig(tasks=names, trials=trials, seed=seed, systems=chosen_systems, workers=workers, out=out,
                              failure_frames=frames, operator=operator, corrections=corrections)
    report = run_experiment(config, log=lambda text: typer.echo(text, err=True))
    from typetele.experiment.report import markdown_table

    typer.echo(markdown_table(report["results"], titles={t: TASKS[t].title for t in names}))
    typer.echo(f"\n{len(report['trials'])} trials in {report['wall_s']:.0f} s wall on {report['workers']} process(es)")
    for name, path in report["files"].items():
        typer.echo(f"{name}: {', '.join(path) if isinstance(path, list) else path}")
    if json_output:
        keys = ("task", "system", "success_rate", "t_all_s", "t_single_s", "trials", "corrections", "errors")
        print_json({"results": [{k: r[k] for k in keys} for r in report["results"]]})


@app.command("leap")
@wrap_errors
def leap(
    cycles: int = typer.Option(1000, help="Bus cycles (16 goals written + 16 motors read) to time flat out."),
    rate_hz: float = typer.Option(100.0, "--rate", help="Rate of the driver's bus thread to hold, Hz."),
    seconds: float = typer.Option(2.0, help="How long to run the bus thread, s."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """LEAP hand loop rate against the emulated hand (another process, on a pty): read+write of 16 motors."""
    from typetele.bench.leap import run_leap_bench

    result = run_leap_bench(cycles=cycles, threaded_seconds=seconds, rate_hz=rate_hz)
    _report(result, json_output)


@app.command("link")
@wrap_errors
def link(
    commands: int = typer.Option(2000, min=10, help="Commands (zero twists and hand targets) to time."),
    rate_hz: float = typer.Option(200.0, "--rate", callback=positive, help="Commands per second."),
    kills: int = typer.Option(3, min=1, max=50, help="Operator processes to kill mid-motion."),
    watchdog: float = typer.Option(0.2, "--watchdog", callback=positive, help="The station's watchdog, s."),
    encrypted: bool = typer.Option(False, "--encrypted", help="With a token: CURVE-encrypted, as off loopback."),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line of the figures."),
) -> None:
    """Operator-to-robot latency p50/p99 on loopback (two processes) and link loss (SIGKILL) to arms at rest."""
    from typetele.bench.link import run_link_bench
    from typetele.core.realtime import tune_for_control_threads

    tune_for_control_threads()
    result = run_link_bench(commands=commands, rate_hz=rate_hz, kills=kills, watchdog_s=watchdog, encrypted=encrypted)
    _report(result, json_output, number_format=".3f")


@app.command("policy")
@wrap_errors
def policy(
    tasks: str = typer.Option("all", "--tasks", help="Comma-separated task names, or 'all' (the paper's nine)."),
    systems: str = typer.Option("type_guided,retargeting", "--systems", help="Comma-separated systems to run."),
    demos: int = typer.Option(20, "--demos", min=1, help="Successful demonstrations per task and system."),
    rollouts: int = typer.Option(10, "--rollouts", min=1, help="Rollouts per policy (on seeds no demo used)."),
    preset: str = typer.Option("cpu", "--preset", help="Policy preset: ci, cpu or paper."),
    seed: int = typer.Option(0, "--seed", min=0, help="First demonstration seed."),
    out: Path = typer.Option(
        Path("out/bench_policy"), "--out", callback=folder_path, help="Folder for stores, policies and videos."
    ),
    max_attempts: int | None = typer.Option(None, "--max-attempts", min=1,
                                            help="Seeds tried per task and system (default: 3 x --demos)."),
    steps: int | None = typer.Option(None, "--steps", min=1, help="Training steps (default: the preset's)."),
    width: int = typer.Option(640, "--width", min=2, help="Camera image width, px."),
    height: int = typer.Option(480, "--height", min=2, help="Camera image height, px."),
    threads: int | None = typer.Option(None, "--threads", min=1, help="CPU threads for torch (default: all)."),
    rollout_seconds: float | None = typer.Option(None, "--rollout-seconds", callback=positive,
                                                 help="Longest rollout, simulated s (default: 1.5 x the limit)."),
    videos: bool = typer.Option(True, "--videos/--no-videos", help="Write a video of every rollout."),
    execution: str = typer.Option("hold", "--execution", callback=known_execution, help=EXECUTION_HELP),
    json_output: bool = typer.Option(False, "--json", help="End with one JSON line: {\"results\": [...]}."),
) -> None:
    """The paper's Table 2 in simulation: iDP3 policies from each system's demonstrations, rolled out."""
    from typetele.policy.bench import RESULT_KEYS, PolicyBenchConfig, markdown_table, run_policy_bench
    from typetele.sim.tasks import TASKS

    names = list(TASKS) if tasks.strip() == "all" else [t.strip() for t in tasks.split(",") if t.strip()]
    chosen = [s.strip() for s in systems.split(",") if s.strip()]
    config = PolicyBenchConfig(tasks=names, systems=chosen, demos=demos, rollouts=rollouts, preset=preset, seed=seed,
                               out=out, max_attempts=max_attempts, steps=steps, width=width, height=height,
                               threads=threads, rollout_s=rollout_seconds, videos=videos,
                               execution=execution)
    report = run_policy_bench(config, log=lambda text: typer.echo(text, err=True))
    typer.echo(markdown_table(report["results"], report["details"]))
    typer.echo(f"\nrollout seeds {report['rollout_seeds'][0]}..{report['rollout_seeds'][-1]}; "
               f"{report['wall_s']:.0f} s wall; files in {out}")
    if json_output:
        print_json({"results": [{k: r[k] for k in RESULT_KEYS} for r in report["results"]]})
