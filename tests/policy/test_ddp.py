"""``torchrun`` with two CPU processes on gloo takes the same steps as one process with the doubled batch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

import typetele

SRC = str(Path(typetele.__file__).resolve().parents[1])


def _run(args: list[str]) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""), "OMP_NUM_THREADS": "1"}
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_two_gloo_processes_match_one_process_with_the_doubled_batch(synthetic_store: Path, tmp_path: Path) -> None:
    common = ["policy", "train", "--data", str(synthetic_store), "--preset", "ci", "--steps", "5", "--threads", "1",
              "--no-progress", "--json"]
    ddp = _run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", "-m",
                "typetele.cli.main", *common, "--batch-size", "4", "--out", str(tmp_path / "ddp")])
    assert ddp.returncode == 0, ddp.stderr[-3000:]
    single = _run([sys.executable, "-m", "typetele.cli.main", *common, "--batch-size", "8",
                   "--out", str(tmp_path / "single")])
    assert single.returncode == 0, single.stderr[-3000:]
    assert '"world_size": 2' in ddp.stdout and '"global_batch": 8' in ddp.stdout
    for name in ("model.safetensors", "policy.safetensors"):
        a, b = load_file(str(tmp_path / "ddp" / name)), load_file(str(tmp_path / "single" / name))
        assert a.keys() == b.keys()
        for key in a:
            torch.testing.assert_close(a[key], b[key], atol=2e-5, rtol=1e-4, msg=f"{name}: {key}")
    losses = [json.loads(r.stdout.strip().splitlines()[-1]) for r in (ddp, single)]
    assert losses[0]["final_loss"] == pytest.approx(losses[1]["final_loss"], rel=1e-4)  # the mean over both ranks
