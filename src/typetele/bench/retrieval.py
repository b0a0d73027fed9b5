"""``typetele bench retrieval``: success rate per kind of environment and time per command."""

from __future__ import annotations

import time
from typing import Any

WARMUP_COMMAND = "pick up the red block and put it on the shelf"


def run_retrieval_bench(eval_set: str | None = None, backend: str = "offline") -> dict[str, Any]:
    """Run every environment of ``eval_set`` (default: the built-in set) once through ``backend``.

    Load time (model and library embedding) is reported apart; the per-command time is the
    mean wall time of ``retrieve`` over the set after one warm-up command not in the set.
    """
    from typetele.errors import TypeteleError
    from typetele.library import TypeLibrary
    from typetele.retrieval.backends import make_retriever
    from typetele.retrieval.evaluation import Verdict, judge, kinds_present, load_environments, summarise

    library = TypeLibrary.load()
    envs = load_environments(eval_set, library)
    start = time.perf_counter()
    retriever = make_retriever(backend, library)
    retriever.load()
    load_s = time.perf_counter() - start
    retriever.retrieve(WARMUP_COMMAND)
    verdicts = []
    failures: list[dict[str, Any]] = []
    times: list[float] = []
    for env in envs:
        t0 = time.perf_counter()
        try:
            plan = retriever.retrieve(env.command, objects=list(env.scene) or None)
        except TypeteleError as exc:  # a command the retriever cannot plan counts as a failed environment
            times.append(time.perf_counter() - t0)
            verdicts.append((env, Verdict(False, (f"retrieval failed: {exc}",))))
            failures.append(
                {"id": env.id, "command": env.command, "plan": None, "reasons": [f"retrieval failed: {exc}"]}
            )
            continue
        times.append(time.perf_counter() - t0)
        verdict = judge(plan, env)
        verdicts.append((env, verdict))
        if not verdict.success:
            failures.append(
                {"id": env.id, "command": env.command, "plan": plan.as_dict(), "reasons": list(verdict.reasons)}
            )
    summary = summarise(verdicts)
    figures: dict[str, Any] = {"backend": backend, "environments": len(envs)}
    for kind in kinds_present(envs):
        r = summary[kind]
        figures[f"{kind}_success_pct"] = round(100 * r.rate, 2)
        figures[f"{kind}_passed"] = f"{r.passed}/{r.total}"
    times_ms = sorted(t * 1000 for t in times)
    figures["ms_per_command_mean"] = round(sum(times_ms) / len(times_ms), 2)
    figures["ms_per_command_p95"] = round(times_ms[min(len(times_ms) - 1, int(0.95 * len(times_ms)))], 2)
    figures["load_s"] = round(load_s, 2)
    return {"figures": figures, "failures": failures}
