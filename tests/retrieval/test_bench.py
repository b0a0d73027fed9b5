"""``typetele bench retrieval`` on a small set: its figures and the ablation table (no timing here)."""

from __future__ import annotations

import json

from typetele.bench.retrieval import ABLATION, ablation_lines, run_retrieval_bench


def test_bench_reports_per_kind_and_style_and_the_ablation(offline, tmp_path):
    path = tmp_path / "set.jsonl"
    envs = [
        {"id": "a", "kind": "single", "style": "spoken", "command": "um grab the tennis ball",
         "objects": [{"name": "ball", "suitable": ["power_sphere_grasp", "precision_sphere_grasp"]}]},
        {"id": "b", "kind": "multi", "command": "open the jar",
         "objects": [{"name": "jar", "suitable": ["hold_and_twist"]}]},
    ]
    path.write_text("".join(json.dumps(e) + "\n" for e in envs))
    result = run_retrieval_bench(eval_set=str(path), timing=False)
    figures = result["figures"]
    assert figures["environments"] == 2 and figures["single_spoken_passed"].endswith("/1")
    assert figures["multi_written_passed"].endswith("/1")
    assert set(result["ablation"]) == set(ABLATION)
    for variant in ABLATION:
        assert 0.0 <= figures[f"ablation_{variant}_set_single_pct"] <= 100.0
    lines = ablation_lines(result["ablation"])
    assert len(lines) == 1 + len(ABLATION) and all("-" in line or "." in line for line in lines[1:])
    assert not any(key.startswith("ms_per_command") for key in figures)
