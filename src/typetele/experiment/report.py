"""The experiment's table: success rate, T_all and T_single per task and system, as JSON, markdown and a chart.

The paper's definitions, for ``n`` trials of a task with one system:

* ``success_rate``: successful trials / ``n``;
* ``t_all_s``: the time spent on all ``n`` trials, failures included (a success ends at
  the moment the task is done, a failure when the operator gives up at the script's end), s;
* ``t_single_s``: the mean duration of the successful trials, s (``None`` without one);
* ``corrections``: the type corrections ("switch ...") the operator said, summed over the trials;
* ``errors``: trials that broke (an exception, a dead device) instead of running; they
  count as trials without success and have no failure kind.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from typetele.experiment.trial import TrialResult

#: The paper's Table 1: task -> system -> (success %, T_all s, T_single s); ``None`` where it has "-".
PAPER_TABLE: dict[str, dict[str, tuple[float, float | None, float | None]]] = {
    "pick_place": {"retargeting": (95.2, 579.6, 8.28), "type_guided": (100.0, 536.9, 7.67)},
    "collect_store": {"retargeting": (60.6, 1231.6, 37.32), "type_guided": (95.2, 616.8, 29.37)},
    "handover": {"retargeting": (80.0, 459.5, 18.38), "type_guided": (95.2, 244.4, 11.64)},
    "pour_pan": {"retargeting": (14.2, 1149.4, 16.42), "type_guided": (83.0, 174.9, 14.57)},
    "scissors": {"retargeting": (0.0, None, None), "type_guided": (91.1, 161.1, 5.37)},
    "spray": {"retargeting": (0.0, None, None), "type_guided": (86.9, 167.4, 7.28)},
    "kettle": {"retargeting": (0.0, None, None), "type_guided": (85.0, 369.4, 18.47)},
    "large_box": {"retargeting": (0.0, None, None), "type_guided": (95.2, 398.6, 18.98)},
    "two_objects": {"retargeting": (0.0, None, None), "type_guided": (69.6, 488.3, 21.23)},
}
SYSTEM_ORDER = ("type_guided", "retargeting")
SYSTEM_LABELS = {"type_guided": "TypeTele (type-guided)", "retargeting": "Retargeting (dex-retargeting)"}


def summarize(trials: Iterable[TrialResult], task_order: Sequence[str]) -> list[dict[str, Any]]:
    """One row per (task, system) in ``task_order`` then :data:`SYSTEM_ORDER`, with the issue's fields."""
    groups: dict[tuple[str, str], list[TrialResult]] = {}
    for trial in trials:
        groups.setdefault((trial.task, trial.system), []).append(trial)
    rows = []
    for task in task_order:
        for system in SYSTEM_ORDER:
            group = groups.get((task, system))
            if not group:
                continue
            wins = [t.duration_s for t in group if t.success]
            failures: dict[str, int] = {}
            for t in group:
                if t.failure is not None:
                    failures[t.failure.kind] = failures.get(t.failure.kind, 0) + 1
            rows.append({
                "task": task,
                "system": system,
                "success_rate": round(len(wins) / len(group), 4),
                "t_all_s": round(sum(t.duration_s for t in group), 2),
                "t_single_s": round(sum(wins) / len(wins), 2) if wins else None,
                "trials": len(group),
                "corrections": sum(t.corrections for t in group),
                "errors": sum(t.error is not None for t in group),
                "failures": failures,
            })
    return rows


def _cell(value: float | None, fmt: str) -> str:
    return "–" if value is None else format(value, fmt)


def markdown_table(rows: Sequence[dict[str, Any]], *, titles: dict[str, str] | None = None) -> str:
    """The table as markdown, with the paper's success rate beside ours."""
    lines = ["| task | system | success | paper's success | T_all (s) | T_single (s) | trials | corrections | errors "
             "| failures |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for row in rows:
        paper = PAPER_TABLE.get(row["task"], {}).get(row["system"])
        failures = ", ".join(f"{k} {v}" for k, v in sorted(row["failures"].items())) or "–"
        name = (titles or {}).get(row["task"], row["task"])
        lines.append(f"| {name} | {row['system']} | {100 * row['success_rate']:.1f}% | "
                     f"{_cell(paper[0] if paper else None, '.1f')}% | {_cell(row['t_all_s'], '.1f')} | "
                     f"{_cell(row['t_single_s'], '.2f')} | {row['trials']} | {row['corrections']} | {row['errors']} | "
                     f"{failures} |")
    return "\n".join(lines)


def bar_chart(rows: Sequence[dict[str, Any]], path: Path, *, titles: dict[str, str] | None = None) -> Path:
    """A PNG of success rate (the paper's rates marked), T_all and T_single per task, both systems.

    A 0% bar is drawn as an outlined stub labelled "0%", so that it reads as measured, not missing.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    tasks = list(dict.fromkeys(r["task"] for r in rows))
    by = {(r["task"], r["system"]): r for r in rows}
    x = np.arange(len(tasks))
    width = 0.38
    colours = {"type_guided": "#1f5fa8", "retargeting": "#c8782a"}
    fig, (top, middle, bottom) = plt.subplots(3, 1, figsize=(max(8.0, 1.1 * len(tasks) + 2), 10.0), sharex=True)
    for k, system in enumerate(SYSTEM_ORDER):
        offset = (k - 0.5) * width
        here = [(i, by[(t, system)]) for i, t in enumerate(tasks) if (t, system) in by]
        if not here:
            continue
        xs = np.array([x[i] + offset for i, _ in here])
        success = np.array([100 * r["success_rate"] for _, r in here])
        top.bar(xs, np.maximum(success, 1.5), width, label=SYSTEM_LABELS[system],
                color=[colours[system] if v > 0 else "white" for v in success], edgecolor=colours[system])
        for xi, v in zip(xs, success, strict=True):
            top.text(xi, max(v, 1.5) + 1.5, f"{v:.0f}%", ha="center", va="bottom", fontsize=7)
        middle.bar(xs, [r["t_all_s"] for _, r in here], width, color=colours[system])
        single = [r["t_single_s"] for _, r in here]
        bottom.bar(xs, [v or 0.0 for v in single], width, color=colours[system])
        for xi, v in zip(xs, single, strict=True):
            if v is None:
                bottom.text(xi, 0.2, "–", ha="center", va="bottom", fontsize=8)
        paper = [PAPER_TABLE.get(tasks[i], {}).get(system, (np.nan,))[0] for i, _ in here]
        top.scatter(xs, paper, marker="_", s=300, color="black", zorder=3, label="paper" if k == 0 else None)
    top.set_ylabel("success rate (%)")
    top.set_ylim(0, 128)
    top.set_yticks(range(0, 101, 20))
    top.legend(loc="upper center", ncol=3, fontsize=8, frameon=False)
    trials = rows[0]["trials"] if rows else 0
    top.set_title(f"Teleoperation in simulation: {trials} trials per task and system")
    middle.set_ylabel(f"T_all (s, all {trials} trials)")
    bottom.set_ylabel("T_single (s, successes only)")
    bottom.set_xticks(x, [(titles or {}).get(t, t) for t in tasks], rotation=25, ha="right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
