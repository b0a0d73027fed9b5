"""``typetele bench retrieval``: success per kind and style of command, the ablation, and time per command.

Without ``--set`` the packaged sets are run: ``dev`` (tuned on) and ``heldout`` (frozen before
any tuning; the headline figures), and the paper-like ``builtin`` set. The ablation runs the
same sets with each reranker variant (``classifier``, ``lexical``: no embedding input,
``embedding``: no training) and with the classifier on random vectors in place of the sentence
model. Time per command is measured twice after loading: on an idle machine, and while a
busy-loop process keeps one core busy; each with the CPU time the command itself took and
the machine's load average, since other processes on a shared machine count as waiting.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

WARMUP_COMMAND = "pick up the red block and put it on the shelf"
DEFAULT_SETS = ("heldout", "dev", "builtin")
ABLATION = ("classifier", "lexical", "embedding", "random_vectors")


def evaluate(retriever: Any, envs: Sequence[Any]) -> tuple[dict[str, Any], list[dict[str, Any]], list[float]]:
    """``(summary per kind and style, failures, seconds per command)`` of ``retriever`` on ``envs``."""
    from typetele.errors import TypeteleError
    from typetele.retrieval.evaluation import Verdict, judge, summarise

    verdicts, failures, times = [], [], []
    for env in envs:
        t0 = time.perf_counter()
        try:
            plan = retriever.retrieve(env.command, objects=list(env.scene) or None)
        except TypeteleError as exc:  # a command the retriever cannot plan counts as a failed environment
            plan, verdict = None, Verdict(False, (f"retrieval failed: {exc}",))
        else:
            verdict = judge(plan, env)
        times.append(time.perf_counter() - t0)
        verdicts.append((env, verdict))
        if not verdict.success:
            failures.append(
                {
                    "id": env.id,
                    "command": env.command,
                    "plan": plan.as_dict() if plan else None,
                    "reasons": list(verdict.reasons),
                }
            )
    return summarise(verdicts), failures, times


def _rates(summary: dict[str, Any], prefix: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, result in summary.items():
        if result.total:
            out[f"{prefix}{key}_success_pct"] = round(100 * result.rate, 2)
            out[f"{prefix}{key}_passed"] = f"{result.passed}/{result.total}"
    return out


def _ms(times: Sequence[float]) -> tuple[float, float]:
    ms = np.array(times) * 1000.0
    return round(float(np.median(ms)), 2), round(float(np.percentile(ms, 95)), 2)


def time_commands(retriever: Any, commands: Sequence[str], busy: bool) -> tuple[float, float, float]:
    """``(median, p95, median CPU)`` ms per command over ``commands`` (embedding cache cleared first), with
    a busy-loop process on one core if ``busy``. The CPU time (this thread's) tells the work itself from
    waiting for a core on a machine that other processes keep busy."""
    clear = getattr(getattr(retriever, "embedder", None), "clear_cache", None)
    if clear is not None:
        clear()
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
    try:
        if hog is not None:
            time.sleep(0.5)  # let it take its core
        times, cpu = [], []
        for command in commands:
            t0, c0 = time.perf_counter(), time.thread_time()
            retriever.retrieve(command)
            times.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
    finally:
        if hog is not None:
            hog.terminate()
            hog.wait(timeout=5)
    return (*_ms(times), _ms(cpu)[0])


def _label(name: str) -> str:
    """The name a set's figures go by: a packaged set's name, or a file's stem ("my_set" of "a/my_set.jsonl")."""
    return Path(name).stem if name.endswith(".jsonl") else name


def _variant(name: str, library: Any) -> Any:
    from typetele.retrieval.embedding import RandomEmbedder
    from typetele.retrieval.offline import OfflineRetriever

    if name == "random_vectors":
        return OfflineRetriever(library, embedder=RandomEmbedder(), reranker="classifier").load()
    return OfflineRetriever(library, reranker=name).load()


def run_retrieval_bench(
    eval_set: str | None = None, backend: str = "offline", ablation: bool = True, timing: bool = True
) -> dict[str, Any]:
    """Run the sets (``eval_set``, or the packaged ones) through ``backend``; see the module docstring.

    Returns ``{"figures": {...}, "failures": [...], "ablation": {variant: {set: {kind: pct}}}}``.
    """
    from typetele.library import TypeLibrary
    from typetele.retrieval.backends import make_retriever
    from typetele.retrieval.evaluation import load_environments

    library = TypeLibrary.load()
    names = [eval_set] if eval_set else list(DEFAULT_SETS)
    sets = {_label(name): load_environments(name, library) for name in names}
    start = time.perf_counter()
    retriever = make_retriever(backend, library)
    retriever.load()
    load_s = time.perf_counter() - start
    retriever.retrieve(WARMUP_COMMAND)
    figures: dict[str, Any] = {"backend": backend, "environments": sum(len(e) for e in sets.values())}
    failures: list[dict[str, Any]] = []
    headline = _label(names[0])
    for name, envs in sets.items():
        summary, failed, _ = evaluate(retriever, envs)
        figures[f"{name}_environments"] = len(envs)
        figures.update(_rates(summary, f"{name}_"))
        if name == headline:
            figures.update(_rates(summary, ""))  # the held-out figures (or the one set asked for) unprefixed
        failures += [{**f, "set": name} for f in failed]
    table: dict[str, dict[str, dict[str, float]]] = {}
    if ablation and backend == "offline":
        for variant in ABLATION:
            retriever_v = _variant(variant, library)
            table[variant] = {}
            for name, envs in sets.items():
                summary, _, _ = evaluate(retriever_v, envs)
                table[variant][name] = {k: round(100 * r.rate, 1) for k, r in summary.items() if r.total}
                for kind in ("single", "multi"):
                    if summary[kind].total:
                        figures[f"ablation_{variant}_{name}_{kind}_pct"] = table[variant][name][kind]
    if timing:
        commands = [e.command for envs in sets.values() for e in envs]
        for condition, busy in (("idle", False), ("busy", True)):
            median, p95, cpu = time_commands(retriever, commands, busy=busy)
            figures[f"ms_per_command_median_{condition}"] = median
            figures[f"ms_per_command_p95_{condition}"] = p95
            figures[f"cpu_ms_per_command_median_{condition}"] = cpu
        figures["timed_commands"] = len(commands)
        figures["load_average_1min"] = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    figures["load_s"] = round(load_s, 2)
    return {"figures": figures, "failures": failures, "ablation": table}


def ablation_lines(table: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    """The ablation as an aligned text table: one row per variant and set, success % per kind."""
    columns = ("single", "multi", "single_written", "single_spoken", "multi_written", "multi_spoken")
    lines = [f"{'variant':>16} {'set':>8} " + " ".join(f"{c:>14}" for c in columns)]
    for variant, per_set in table.items():
        for name, rates in per_set.items():
            cells = " ".join(f"{rates[c]:>14.1f}" if c in rates else f"{'-':>14}" for c in columns)
            lines.append(f"{variant:>16} {name:>8} {cells}")
    return lines
