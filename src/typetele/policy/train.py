"""Training: one process, or torch DDP when launched with ``torchrun`` (gloo on CPUs, NCCL on GPUs).

Each step draws its global batch (windows, points, noise, diffusion steps) from
(seed, step) alone; rank r of W takes slice r of it, DDP averages the gradients, so W
processes of batch B take the same steps as one process of batch W x B. AdamW's
learning rate warms up linearly over ``warmup_steps`` and then follows a half cosine to
0; the EMA is updated after every step. Rank 0 writes a checkpoint every
``checkpoint_every`` steps and at the end (:mod:`typetele.policy.checkpoint`), a JSON
Lines log and a loss-curve PNG; a run on a folder with a checkpoint resumes from it.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from typetele.policy import checkpoint as ckpt
from typetele.policy.config import PolicyConfig
from typetele.policy.errors import PolicyError

LOG_FILE = "log.jsonl"
LOSS_PNG = "loss.png"
#: settings a resumed run may change (the length of training and how often it reports)
RESUMABLE_CHANGES = ("steps", "epochs", "checkpoint_every", "log_every", "preset")


def lr_factor(step: int, warmup: int, total: int) -> float:
    """Learning-rate multiplier of step ``step`` (0-based): linear warm-up, then a half cosine to 0 at ``total``."""
    if step < warmup:
        return step / max(1, warmup)
    progress = (step - warmup) / max(1, total - warmup)
    return max(0.0, 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0))))


@dataclass(frozen=True)
class Distributed:
    """This process's place in a DDP run (rank 0 of 1 without one)."""

    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def main(self) -> bool:
        return self.rank == 0


def init_distributed() -> Distributed:
    """Join the process group that ``torchrun`` describes in the environment (``WORLD_SIZE`` > 1)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return Distributed()
    import torch
    import torch.distributed as dist

    rank, local = int(os.environ["RANK"]), int(os.environ.get("LOCAL_RANK", "0"))
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if torch.cuda.is_available() else "gloo")
    return Distributed(rank, world, local)


def pick_device(dist: Distributed) -> str:
    import torch

    return f"cuda:{dist.local_rank}" if torch.cuda.is_available() else "cpu"


def observation_settings(metadata: dict[str, Any], cloud_points: int) -> dict[str, Any]:
    """How the store's clouds were made (its ``point_cloud_sampler`` and ``camera`` metadata, else the defaults)."""
    from typetele.record.pointcloud import CropBox, PointCloudSampler

    default_box, default_sampler = CropBox(), PointCloudSampler()
    sampler = metadata.get("point_cloud_sampler") or {}
    camera = metadata.get("camera") or {}
    rgb = metadata.get("rgb_shape")
    return {
        "cloud_points": int(cloud_points),
        "crop_lo": [float(v) for v in sampler.get("crop_lo", default_box.lo)],
        "crop_hi": [float(v) for v in sampler.get("crop_hi", default_box.hi)],
        "voxel_size": float(sampler.get("voxel_size", default_sampler.voxel_size)),
        "depth_stride": int(sampler.get("depth_stride", 1)),
        "width": int(camera.get("width", rgb[1] if rgb else 640)),
        "height": int(camera.get("height", rgb[0] if rgb else 480)),
        "fast_render": bool(camera.get("fast_render", True)),
    }


def _same_training(saved: PolicyConfig, wanted: PolicyConfig) -> list[str]:
    a, b = saved.to_dict(), wanted.to_dict()
    return [k for k in a if k not in RESUMABLE_CHANGES and a[k] != b[k]]


def _read_log(out: Path, up_to: int) -> list[dict[str, Any]]:
    path = out / LOG_FILE
    if not path.exists():
        return []
    rows = []
    for line in path.read_text("utf-8").splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue  # a line cut by a kill
        if isinstance(row, dict) and isinstance(row.get("step"), int) and row["step"] <= up_to:
            rows.append(row)
    return rows


def plot_loss(rows: list[dict[str, Any]], path: Path, *, size: tuple[int, int] = (640, 360)) -> Path:
    """The loss curve of the log rows (log-scale MSE against the step) as a PNG, drawn with PIL (fast to import)."""
    from PIL import Image, ImageDraw

    width, height = size
    left, right, top, bottom = 64, 16, 28, 40
    image = Image.new("RGB", size, (255, 255, 255))
    draw = ImageDraw.Draw(image)
    series = [([r["step"] for r in rows if "loss" in r], [r["loss"] for r in rows if "loss" in r], (31, 119, 180),
               "training loss")]
    val = [(r["step"], r["val_action_mse"]) for r in rows if r.get("val_action_mse") is not None]
    if val:
        series.append(([v[0] for v in val], [v[1] for v in val], (214, 39, 40), "held-out action MSE"))
    values = [v for _, ys, _, _ in series for v in ys if v > 0 and math.isfinite(v)]
    steps = [x for xs, _, _, _ in series for x in xs]
    draw.text((left, 8), "iDP3 training: MSE (log scale) against step", fill=(0, 0, 0))
    draw.rectangle([left, top, width - right, height - bottom], outline=(0, 0, 0))
    if values and steps:
        lo, hi = math.floor(math.log10(min(values))), math.ceil(math.log10(max(values)))
        hi = max(hi, lo + 1)
        x0, x1 = min(steps), max(max(steps), min(steps) + 1)

        def xy(step: float, value: float) -> tuple[float, float]:
            fx = (step - x0) / (x1 - x0)
            fy = (math.log10(max(value, 10.0**lo)) - lo) / (hi - lo)
            return left + fx * (width - left - right), height - bottom - fy * (height - top - bottom)

        for decade in range(lo, hi + 1):
            _, y = xy(x0, 10.0**decade)
            draw.line([left, y, width - right, y], fill=(225, 225, 225))
            draw.text((4, y - 6), f"1e{decade}", fill=(0, 0, 0))
        for k in range(5):
            step = x0 + k * (x1 - x0) / 4
            x, _ = xy(step, 10.0**lo)
            draw.text((x - 12, height - bottom + 6), f"{step:.0f}", fill=(0, 0, 0))
        draw.text((width // 2 - 12, height - 18), "step", fill=(0, 0, 0))
        for i, (xs, ys, colour, label) in enumerate(series):
            points = [xy(x, y) for x, y in zip(xs, ys, strict=True) if y > 0 and math.isfinite(y)]
            if len(points) > 1:
                draw.line(points, fill=colour, width=2)
            elif points:
                draw.ellipse([points[0][0] - 2, points[0][1] - 2, points[0][0] + 2, points[0][1] + 2], fill=colour)
            draw.text((width - right - 170, top + 6 + 14 * i), label, fill=colour)
    tmp = path.with_name(path.name + ".tmp.png")
    image.save(tmp)
    os.replace(tmp, path)
    return path


class Trainer:
    """Trains one policy on one store into one folder (see the module docstring).

    Args:
        data: the dataset store.
        out: the checkpoint folder.
        config: the policy's settings.
        resume: continue from a checkpoint in ``out`` (else start over and overwrite it).
    """

    def __init__(self, data: Path | str, out: Path | str, config: PolicyConfig, *, resume: bool = True) -> None:
        self.data, self.out, self.config, self.resume = Path(data), Path(out), config, resume

    def run(self, *, progress: Callable[[int, int, float], None] | None = None,
            log: Callable[[str], None] | None = None) -> dict[str, Any]:
        """Train; returns a summary (``steps``, ``first_loss``, ``final_loss``, ``train_s``, ``out``, ...)."""
        import torch

        from typetele.policy.dataset import DemoDataset, StepSampler, split_episodes
        from typetele.policy.ema import EMA
        from typetele.policy.model import DiffusionPolicy

        say = log or (lambda text: None)
        cfg = self.config
        dist = init_distributed()
        device = pick_device(dist)
        if device == "cpu" and dist.world > 1:
            torch.set_num_threads(max(1, (os.cpu_count() or 1) // dist.world))
        started = time.perf_counter()
        from typetele.record.reader import DatasetReader

        count = DatasetReader(self.data).num_episodes
        train_eps, held_eps = split_episodes(count, cfg.val_fraction, cfg.seed)
        dataset = DemoDataset(self.data, cfg, episodes=train_eps)
        held = DemoDataset(self.data, cfg, episodes=held_eps) if held_eps else None
        global_batch = cfg.batch_size * dist.world
        per_epoch = math.ceil(len(dataset) / global_batch)
        total = cfg.epochs * per_epoch if cfg.epochs is not None else cfg.steps
        wraps = dataset.wrap_crossings()
        if wraps and dist.main:
            say(f"warning: {wraps} frame(s) of {self.data} cross the rotation-vector wrap at pi; those actions jump "
                f"(the policy setting rotation \"6d\" has no wrap)")
        torch.manual_seed(cfg.seed)
        model = DiffusionPolicy(cfg, dataset.state_dim, dataset.action_dim)
        model.action_normalizer.fit(dataset.action, range_eps=cfg.action_range_eps)
        if cfg.normalize_state:
            model.state_normalizer.fit(dataset.state, range_eps=cfg.action_range_eps)
        model.to(device)
        ema = EMA(model, power=cfg.ema_power, inv_gamma=cfg.ema_inv_gamma, max_decay=cfg.ema_max)
        optimizer = torch.optim.AdamW(model.parameters(), lr=cfg.lr, betas=cfg.betas, eps=cfg.eps,
                                      weight_decay=cfg.weight_decay)
        start_step, elapsed_before = 0, 0.0
        fingerprint = dataset.fingerprint()
        saved = self._saved_state() if self.resume else None
        if saved is not None:
            start_step, elapsed_before = self._restore(saved, model, ema, optimizer, fingerprint)
            if dist.main:
                say(f"resuming {self.out} at step {start_step} of {total}")
        meta = {
            "task": dataset.metadata.get("task"), "fps": dataset.fps,
            "state_fields": dataset.metadata.get("state_fields"),
            "action_fields": dataset.metadata.get("action_fields"),
            "observation": observation_settings(dataset.metadata, dataset.points.shape[1]),
            "dataset": {"path": str(self.data), "episodes": train_eps, "held_out": held_eps,
                        "frames": len(dataset.state), "windows": len(dataset), "fingerprint": fingerprint},
            "total_steps": total, "global_batch": global_batch, "world_size": dist.world,
            "parameters": sum(p.numel() for p in model.parameters()),
        }
        ddp_model: Any = model
        if dist.world > 1:
            from torch.nn.parallel import DistributedDataParallel

            ddp_model = DistributedDataParallel(model, device_ids=[dist.local_rank] if device != "cpu" else None)
        sampler = StepSampler(len(dataset), global_batch, dataset.points.shape[1], cfg.num_points, cfg.seed)
        rows = _read_log(self.out, start_step) if (dist.main and saved is not None) else []
        if dist.main:
            self.out.mkdir(parents=True, exist_ok=True)
            (self.out / LOG_FILE).write_text("".join(json.dumps(r) + "\n" for r in rows), "utf-8")
        first_loss = next((r["loss"] for r in rows if "loss" in r), None)
        loss_value = float("nan")
        mine = slice(dist.rank * cfg.batch_size, (dist.rank + 1) * cfg.batch_size)
        loop_start = time.perf_counter()
        model.train()
        for step in range(start_step, total):
            for group in optimizer.param_groups:
                group["lr"] = cfg.lr * lr_factor(step, cfg.warmup_steps, total)
            batch = dataset.batch(sampler.windows_for(step)[mine], sampler.points_for(step)[mine])
            generator = torch.Generator().manual_seed(cfg.seed * 1_000_003 + step)
            noise = torch.randn((global_batch, cfg.horizon, dataset.action_dim), generator=generator)[mine]
            steps = torch.randint(0, cfg.train_timesteps, (global_batch,), generator=generator)[mine]
            loss = ddp_model(torch.from_numpy(batch.points).to(device), torch.from_numpy(batch.state).to(device),
                             torch.from_numpy(batch.action).to(device), noise.to(device), steps.to(device))
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            ema.update(model)
            loss_value = self._mean_over_ranks(loss.detach(), dist)
            if not math.isfinite(loss_value):
                raise PolicyError(f"training diverged: loss {loss_value} at step {step + 1}; the last checkpoint in "
                                  f"{self.out} is kept (try a lower lr)")
            done = step + 1
            if first_loss is None:
                first_loss = loss_value
            if dist.main and (done % cfg.log_every == 0 or done == total or done == start_step + 1):
                row = {"step": done, "loss": round(loss_value, 6), "lr": optimizer.param_groups[0]["lr"],
                       "ema_decay": round(ema.decay, 6),
                       "elapsed_s": round(elapsed_before + time.perf_counter() - loop_start, 2)}
                rows.append(row)
                with (self.out / LOG_FILE).open("a", encoding="utf-8") as f:
                    f.write(json.dumps(row) + "\n")
            if progress is not None and dist.main:
                progress(done, total, loss_value)
            if done % cfg.checkpoint_every == 0 or done == total:
                elapsed = elapsed_before + time.perf_counter() - loop_start
                if dist.main:
                    if held is not None:
                        rows.append({"step": done, "val_action_mse": self._held_out_error(ema.averaged, held, device)})
                        with (self.out / LOG_FILE).open("a", encoding="utf-8") as f:
                            f.write(json.dumps(rows[-1]) + "\n")
                    self._save(model, ema, optimizer, done, elapsed, meta)
                    plot_loss(rows, self.out / LOSS_PNG)
                if dist.world > 1:
                    import torch.distributed as tdist

                    tdist.barrier()
        train_s = elapsed_before + time.perf_counter() - loop_start
        if dist.main and start_step >= total and not (self.out / LOSS_PNG).exists():
            plot_loss(rows, self.out / LOSS_PNG)
        summary = {"out": str(self.out), "steps": total, "start_step": start_step,
                   "first_loss": first_loss, "final_loss": loss_value if start_step < total else None,
                   "train_s": round(train_s, 2), "load_s": round(loop_start - started, 2),
                   "s_per_step": round((time.perf_counter() - loop_start) / max(1, total - start_step), 4),
                   "episodes": len(train_eps), "windows": len(dataset), "world_size": dist.world,
                   "global_batch": global_batch, "device": device, "parameters": meta["parameters"]}
        return summary

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _mean_over_ranks(loss: Any, dist: Distributed) -> float:
        if dist.world > 1:
            import torch.distributed as tdist

            loss = loss.clone()
            tdist.all_reduce(loss)
            loss /= dist.world
        return float(loss)

    @staticmethod
    def _held_out_error(model: Any, held: Any, device: str, windows: int = 64) -> float:
        """Normalised action MSE of the EMA policy's predictions on up to ``windows`` held-out windows."""
        import torch

        from typetele.policy.dataset import StepSampler

        n = min(windows, len(held))
        sampler = StepSampler(len(held), n, held.points.shape[1], held.config.num_points, held.config.seed + 7)
        batch = held.batch(sampler.windows_for(0), sampler.points_for(0))
        generator = torch.Generator().manual_seed(held.config.seed)
        pred = model.predict(torch.from_numpy(batch.points).to(device), torch.from_numpy(batch.state).to(device),
                             generator=generator)["action_pred"]
        norm = model.action_normalizer
        return round(float(torch.mean((norm.normalize(pred) - norm.normalize(
            torch.from_numpy(batch.action).to(device))) ** 2)), 6)

    def _saved_state(self) -> dict[str, Any] | None:
        if not (self.out / ckpt.TRAINER_FILE).exists():
            if self.out.is_dir():
                ckpt.recover(self.out)
            if not (self.out / ckpt.TRAINER_FILE).exists():
                return None
        folder = ckpt.resolve(self.out)
        try:
            state = json.loads((folder / ckpt.TRAINER_FILE).read_text("utf-8"))
        except (OSError, ValueError) as exc:
            raise PolicyError(f"{folder / ckpt.TRAINER_FILE}: unreadable ({exc}); use another --out or "
                              "--no-resume") from None
        info = ckpt.read_info(folder)
        changed = _same_training(info.config, self.config)
        if changed:
            raise PolicyError(f"{folder}: its checkpoint was trained with other settings ({', '.join(changed)}); "
                              "use another --out, the same preset, or --no-resume to start over")
        state["info"] = info
        return state

    def _restore(self, saved: dict[str, Any], model: Any, ema: Any, optimizer: Any,
                 fingerprint: str) -> tuple[int, float]:
        info = saved["info"]
        if info.meta.get("dataset", {}).get("fingerprint") != fingerprint:
            raise PolicyError(f"{self.out}: its checkpoint was trained on other data than {self.data}; "
                              "use another --out or --no-resume to start over")
        step = int(saved["step"])
        model.load_state_dict(ckpt.load_tensors(self.out / ckpt.MODEL_FILE, step))
        ema.averaged.load_state_dict(ckpt.load_tensors(self.out / ckpt.POLICY_FILE, step))
        ema.updates = int(saved["ema_updates"])
        optimizer.load_state_dict(ckpt.optimizer_state(ckpt.load_tensors(self.out / ckpt.OPTIMIZER_FILE, step),
                                                       saved["optimizer_groups"]))
        return step, float(saved.get("train_s", 0.0))

    def _save(self, model: Any, ema: Any, optimizer: Any, step: int, elapsed: float, meta: dict[str, Any]) -> None:
        opt_tensors, groups = ckpt.optimizer_tensors(optimizer.state_dict())
        info = ckpt.PolicyInfo(self.config, model.state_dim, model.action_dim,
                               {**meta, "step": step, "train_s": round(elapsed, 2)})
        trainer = {"step": step, "ema_updates": ema.updates, "train_s": round(elapsed, 2), "optimizer_groups": groups}
        ckpt.commit_files(self.out, {
            ckpt.POLICY_FILE: lambda p: ckpt.save_tensors(ema.averaged.state_dict(), p, step),
            ckpt.MODEL_FILE: lambda p: ckpt.save_tensors(model.state_dict(), p, step),
            ckpt.OPTIMIZER_FILE: lambda p: ckpt.save_tensors(opt_tensors, p, step),
            ckpt.CONFIG_FILE: lambda p: p.write_text(json.dumps(info.to_json(), indent=2) + "\n", "utf-8"),
            ckpt.TRAINER_FILE: lambda p: p.write_text(json.dumps(trainer, indent=2) + "\n", "utf-8"),
        })


def train_policy(data: Path | str, out: Path | str, config: PolicyConfig, *, resume: bool = True,
                 progress: Callable[[int, int, float], None] | None = None,
                 log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Train a policy on ``data`` into ``out``; see :class:`Trainer`."""
    return Trainer(data, out, config, resume=resume).run(progress=progress, log=log)

