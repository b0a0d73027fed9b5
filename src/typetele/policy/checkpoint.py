"""Checkpoints as safetensors plus JSON (never pickle), committed so that a kill at any point leaves a usable one.

A checkpoint folder holds::

    config.json            the policy's settings, the data's shapes and fields, the observation settings, the step
    policy.safetensors     the EMA weights used for inference (the action normaliser's buffers included)
    model.safetensors      the raw weights               (to resume training)
    optimizer.safetensors  AdamW's moments and steps     (to resume training)
    trainer.json           step, EMA updates, AdamW's groups, the files' step stamp

Saving writes every file as ``NAME.tmp`` first, then a journal ``commit.json`` (one
atomic rename) listing them, then renames each into place and removes the journal.
Opening a folder with a journal finishes the renames first (every temporary file was
complete before the journal existed); without one, stray ``.tmp`` files are dropped.
Every safetensors file carries the step in its metadata, checked against ``trainer.json``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typetele.policy.config import PolicyConfig
from typetele.policy.errors import PolicyError

FORMAT = "typetele.policy"
FORMAT_VERSION = 1
CONFIG_FILE = "config.json"
POLICY_FILE = "policy.safetensors"
MODEL_FILE = "model.safetensors"
OPTIMIZER_FILE = "optimizer.safetensors"
TRAINER_FILE = "trainer.json"
JOURNAL = "commit.json"


def _fsync_write(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def commit_files(folder: Path, files: dict[str, Callable[[Path], None]]) -> None:
    """Write ``files`` (name -> writer of that path) into ``folder`` all-or-nothing (see the module docstring)."""
    folder.mkdir(parents=True, exist_ok=True)
    recover(folder)
    for name, write in files.items():
        tmp = folder / f"{name}.tmp"
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
    journal_tmp = folder / f"{JOURNAL}.tmp"
    _fsync_write(journal_tmp, json.dumps({"files": list(files)}).encode())
    os.replace(journal_tmp, folder / JOURNAL)
    _finish(folder, list(files))


def _finish(folder: Path, names: list[str]) -> None:
    for name in names:
        tmp = folder / f"{name}.tmp"
        if tmp.exists():
            os.replace(tmp, folder / name)
    (folder / JOURNAL).unlink(missing_ok=True)


def recover(folder: Path) -> None:
    """Finish a save that a kill interrupted after its journal, or drop one interrupted before it."""
    journal = folder / JOURNAL
    if journal.exists():
        try:
            names = json.loads(journal.read_text("utf-8"))["files"]
        except (ValueError, KeyError, TypeError, OSError):
            raise PolicyError(f"{journal}: unreadable save journal; delete it to keep the previous "
                              "checkpoint") from None
        _finish(folder, [str(n) for n in names])
    for stray in folder.glob("*.tmp"):
        stray.unlink()


def save_tensors(tensors: dict[str, Any], path: Path, step: int) -> None:
    """``tensors`` (name -> torch tensor) as safetensors at ``path`` with the step in the metadata."""
    from safetensors.torch import save_file

    save_file({k: v.detach().contiguous().cpu() for k, v in tensors.items()}, str(path),
              metadata={"format": FORMAT, "step": str(step)})


def load_tensors(path: Path, step: int | None = None) -> dict[str, Any]:
    """The tensors of a safetensors file (on the CPU); with ``step``, its stamp must match."""
    from safetensors import safe_open
    from safetensors.torch import load_file

    if not path.is_file():
        raise PolicyError(f"{path}: missing; a checkpoint folder needs {POLICY_FILE} and {CONFIG_FILE}")
    try:
        with safe_open(str(path), framework="pt") as f:
            metadata = f.metadata() or {}
        tensors = load_file(str(path))
    except Exception as exc:  # a truncated or foreign file: safetensors raises its own errors
        raise PolicyError(f"{path}: not a readable safetensors file ({exc})") from None
    if step is not None and metadata.get("step") != str(step):
        raise PolicyError(f"{path}: holds step {metadata.get('step')} but trainer.json says {step}; "
                          "the checkpoint is inconsistent")
    return tensors


def optimizer_tensors(state: dict[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """An optimizer ``state_dict`` as (flat tensors ``"<param>.<key>"``, JSON-able param groups)."""
    import torch

    tensors = {}
    for index, values in state["state"].items():
        for key, value in values.items():
            tensors[f"{index}.{key}"] = value if isinstance(value, torch.Tensor) else torch.tensor(value)
    return tensors, state["param_groups"]


def optimizer_state(tensors: dict[str, Any], groups: list[dict[str, Any]]) -> dict[str, Any]:
    """Inverse of :func:`optimizer_tensors`."""
    state: dict[int, dict[str, Any]] = {}
    for name, value in tensors.items():
        index, key = name.split(".", 1)
        state.setdefault(int(index), {})[key] = value
    return {"state": state, "param_groups": groups}


@dataclass(frozen=True)
class PolicyInfo:
    """What ``config.json`` says: the policy config and everything a rollout needs to observe as in training.

    Attributes:
        config: the policy's settings.
        state_dim, action_dim: sizes of the state and the action (44 for the bimanual rig).
        meta: the rest of ``config.json`` (fields, fps, observation settings, dataset, step, ...).
    """

    config: PolicyConfig
    state_dim: int
    action_dim: int
    meta: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "policy": self.config.to_dict(),
                "state_dim": self.state_dim, "action_dim": self.action_dim, **self.meta}


def resolve(path: Path | str) -> Path:
    """The checkpoint folder ``path`` (it must hold ``config.json``), recovered from an interrupted save."""
    folder = Path(path)
    if not folder.is_dir():
        raise PolicyError(f"{folder}: not a folder; valid: the --out folder of `typetele policy train`")
    recover(folder)
    if not (folder / CONFIG_FILE).is_file():
        raise PolicyError(f"{folder}: no {CONFIG_FILE}; valid: the --out folder of `typetele policy train`")
    return folder


def read_info(folder: Path) -> PolicyInfo:
    """The :class:`PolicyInfo` of a checkpoint folder (one clear line on a bad or foreign file)."""
    path = folder / CONFIG_FILE
    try:
        data = json.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise PolicyError(f"{path}: not readable JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else None
        raise PolicyError(f"{path}: not a TypeTele policy config (format {found!r}, expected {FORMAT!r})")
    if data.get("format_version") != FORMAT_VERSION:
        raise PolicyError(f"{path}: format_version {data.get('format_version')!r}; this TypeTele reads "
                          f"{FORMAT_VERSION}")
    settings = data.get("policy")
    if isinstance(settings, dict) and "rotation" not in settings:
        settings = {**settings, "rotation": "rotvec"}  # written before the setting existed: rotation vectors
    config = PolicyConfig.from_dict(settings, source=f"{path}: policy")
    dims = {}
    for key in ("state_dim", "action_dim"):
        value = data.get(key)
        if not isinstance(value, int) or value < 1:
            raise PolicyError(f"{path}: {key} must be an integer >= 1, got {value!r}")
        dims[key] = value
    meta = {k: v for k, v in data.items() if k not in ("format", "format_version", "policy", "state_dim", "action_dim")}
    return PolicyInfo(config, dims["state_dim"], dims["action_dim"], meta)


def load_policy(path: Path | str, *, device: str = "cpu") -> tuple[Any, PolicyInfo]:
    """(the EMA :class:`~typetele.policy.model.DiffusionPolicy` in eval mode on ``device``, its info)."""
    from typetele.policy.model import DiffusionPolicy

    folder = resolve(path)
    info = read_info(folder)
    model = DiffusionPolicy(info.config, info.state_dim, info.action_dim)
    tensors = load_tensors(folder / POLICY_FILE)
    missing, unexpected = model.load_state_dict(tensors, strict=False)
    if missing or unexpected:
        raise PolicyError(f"{folder / POLICY_FILE}: does not match {CONFIG_FILE} (missing {sorted(missing)[:3]}, "
                          f"unexpected {sorted(unexpected)[:3]})")
    return model.to(device).eval(), info
