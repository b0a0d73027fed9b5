"""Training on a recorded store: safetensors checkpoints, exact resumption, interrupted saves, divergence."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from typetele.policy import PolicyError
from typetele.policy import checkpoint as ckpt
from typetele.policy.config import preset
from typetele.policy.train import lr_factor, train_policy

from .conftest import make_synthetic_store

SHORT = preset("ci").replace(steps=12, checkpoint_every=6, log_every=2, num_points=64, warmup_steps=2)


def _tensors_equal(a: Path, b: Path) -> None:
    ta, tb = load_file(str(a)), load_file(str(b))
    assert ta.keys() == tb.keys()
    for key in ta:
        torch.testing.assert_close(ta[key], tb[key], atol=0, rtol=0, msg=key)


def test_lr_warms_up_then_follows_a_cosine_to_zero() -> None:
    assert lr_factor(0, 10, 100) == 0.0 and lr_factor(5, 10, 100) == 0.5 and lr_factor(10, 10, 100) == 1.0
    assert lr_factor(55, 10, 100) == pytest.approx(0.5) and lr_factor(100, 10, 100) == pytest.approx(0.0)


def test_checkpoints_are_safetensors_and_json_and_load_for_inference(synthetic_store: Path, tmp_path: Path) -> None:
    out = tmp_path / "policy"
    summary = train_policy(synthetic_store, out, SHORT)
    assert summary["steps"] == 12 and summary["start_step"] == 0
    names = {p.name for p in out.iterdir()}
    assert {"config.json", "policy.safetensors", "model.safetensors", "optimizer.safetensors", "trainer.json",
            "log.jsonl", "loss.png"} <= names
    for path in out.iterdir():  # nothing pickled: no pickle protocol header, no .pt/.pkl
        assert path.read_bytes()[:2] != b"\x80\x04" and path.suffix not in (".pt", ".pth", ".pkl", ".ckpt")
    assert (out / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    info = json.loads((out / "config.json").read_text())
    assert info["format"] == "typetele.policy" and info["policy"]["preset"] == "ci" and info["step"] == 12
    assert info["observation"]["cloud_points"] == 128 and info["fps"] == 15.0 and info["task"] == "pick_place"
    tensors = load_file(str(out / "policy.safetensors"))
    assert "action_normalizer.scale" in tensors  # the normaliser lives inside the model
    model, loaded = ckpt.load_policy(out)
    assert loaded.config == SHORT and loaded.state_dim == 50 and info["policy"]["rotation"] == "6d"
    points, state = torch.rand(1, 2, 128, 3), torch.rand(1, 2, 50)  # the wrists as 6-D rotation columns
    a = model.predict(points, state, generator=torch.Generator().manual_seed(0))["action"]
    b = model.predict(points, state, generator=torch.Generator().manual_seed(0))["action"]
    assert a.shape == (1, 15, 50) and torch.equal(a, b)
    rows = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [1, 2, 4, 6, 8, 10, 12] and all(np.isfinite(r["loss"]) for r in rows)


def test_a_killed_run_resumes_to_the_same_weights(synthetic_store: Path, tmp_path: Path) -> None:
    straight = tmp_path / "straight"
    train_policy(synthetic_store, straight, SHORT)

    class Killed(Exception):
        pass

    def kill_at_9(done: int, total: int, loss: float) -> None:
        if done == 9:  # after the checkpoint of step 6, before the next
            raise Killed

    resumed = tmp_path / "resumed"
    with pytest.raises(Killed):
        train_policy(synthetic_store, resumed, SHORT, progress=kill_at_9)
    assert json.loads((resumed / "trainer.json").read_text())["step"] == 6
    summary = train_policy(synthetic_store, resumed, SHORT)
    assert summary["start_step"] == 6
    for name in ("policy.safetensors", "model.safetensors", "optimizer.safetensors"):
        _tensors_equal(straight / name, resumed / name)
    rows = [json.loads(line)["step"] for line in (resumed / "log.jsonl").read_text().splitlines()]
    assert rows == [1, 2, 4, 6, 7, 8, 10, 12]  # the killed run's lines past its checkpoint are gone
    with pytest.raises(PolicyError, match=r"other settings.*num_points"):
        train_policy(synthetic_store, resumed, SHORT.replace(num_points=32))
    other = make_synthetic_store(tmp_path / "other.zarr", (30, 30))
    with pytest.raises(PolicyError, match="trained on other data"):
        train_policy(other, resumed, SHORT)


def test_an_interrupted_save_leaves_the_previous_checkpoint_or_finishes(synthetic_store: Path, tmp_path: Path) -> None:
    out = tmp_path / "policy"
    train_policy(synthetic_store, out, SHORT)
    before = (out / "policy.safetensors").read_bytes()

    def crash(path: Path) -> None:
        path.write_bytes(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        ckpt.commit_files(out, {ckpt.POLICY_FILE: lambda p: p.write_bytes(b"new"), ckpt.MODEL_FILE: crash})
    ckpt.resolve(out)  # opening drops the unjournaled temporary files
    assert (out / "policy.safetensors").read_bytes() == before and not list(out.glob("*.tmp"))
    ckpt.load_policy(out)
    # a kill after the journal: the next open completes the renames
    (out / "config.json.tmp").write_text((out / "config.json").read_text().replace('"step": 12', '"step": 13'))
    (out / ckpt.JOURNAL).write_text(json.dumps({"files": ["config.json"]}))
    ckpt.resolve(out)
    assert json.loads((out / "config.json").read_text())["step"] == 13 and not (out / ckpt.JOURNAL).exists()


def test_a_checkpoint_from_before_the_rotation_setting_loads_with_rotation_vectors(synthetic_store: Path,
                                                                                   tmp_path: Path) -> None:
    out = tmp_path / "policy"
    train_policy(synthetic_store, out, SHORT.replace(steps=2, rotation="rotvec"))
    info = json.loads((out / "config.json").read_text())
    del info["policy"]["rotation"]  # as checkpoints were written before it existed
    (out / "config.json").write_text(json.dumps(info))
    model, loaded = ckpt.load_policy(out)
    assert loaded.config.rotation == "rotvec" and loaded.state_dim == loaded.action_dim == 44
    assert model.predict(torch.rand(1, 2, 128, 3), torch.rand(1, 2, 44))["action"].shape == (1, 15, 44)


def test_damaged_or_foreign_checkpoints_get_one_clear_line(synthetic_store: Path, tmp_path: Path) -> None:
    out = tmp_path / "policy"
    train_policy(synthetic_store, out, SHORT.replace(steps=4))
    (out / "policy.safetensors").write_bytes(b"\x00" * 40)
    with pytest.raises(PolicyError, match=r"policy.safetensors: not a readable safetensors file"):
        ckpt.load_policy(out)
    (out / "config.json").write_text('{"format": "something else"}')
    with pytest.raises(PolicyError, match="not a TypeTele policy config"):
        ckpt.load_policy(out)
    with pytest.raises(PolicyError, match=r"no config\.json"):
        ckpt.load_policy(tmp_path)


def test_training_that_diverges_stops_with_a_clear_message(tmp_path: Path) -> None:
    store = make_synthetic_store(tmp_path / "huge.zarr", (20,), rgb=False)
    import zarr

    root = zarr.open_group(str(store), mode="r+")
    root["data/state"][:] = np.float32(3e38)  # finite, but every feature overflows
    with pytest.raises(PolicyError, match="training diverged: loss nan at step 1"):
        train_policy(store, tmp_path / "policy", SHORT)


def test_policy_train_takes_the_wrist_rotation_form(synthetic_store: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from typetele.cli.main import app
    from typetele.cli.policy_cmds import ROTATION_NAMES
    from typetele.policy.wrist_rotation import ROTATIONS

    assert set(ROTATION_NAMES) == set(ROTATIONS)
    out = tmp_path / "policy"
    args = ["policy", "train", "--data", str(synthetic_store), "--preset", "ci", "--steps", "2", "--no-progress"]
    result = CliRunner().invoke(app, [*args, "--out", str(out), "--rotation", "rotvec"])
    assert result.exit_code == 0, result.output
    info = json.loads((out / "config.json").read_text())
    assert info["policy"]["rotation"] == "rotvec" and info["state_dim"] == info["action_dim"] == 44
    refused = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "other"), "--rotation", "quat"])
    assert refused.exit_code == 2 and "'quat' is not one of 6d, rotvec" in refused.output
