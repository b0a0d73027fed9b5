"""The iDP3 parts one at a time: presets, DDIM, normaliser, EMA, PointNet, UNet, and the policy's shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from typetele.errors import UnknownNameError
from typetele.policy import PolicyError
from typetele.policy.config import PRESETS, PolicyConfig, preset
from typetele.policy.ddim import DDIMScheduler, squared_cosine_betas
from typetele.policy.ema import EMA, ema_decay
from typetele.policy.encoder import MultiStagePointNet, ObservationEncoder
from typetele.policy.model import DiffusionPolicy
from typetele.policy.normalizer import RangeNormalizer
from typetele.policy.unet import ConditionalUnet1D, Conv1d, TracedDenoiser


def test_presets_follow_idp3_and_the_issue() -> None:
    for name in ("ci", "cpu", "paper"):
        cfg = preset(name)
        assert (cfg.n_obs_steps, cfg.horizon, cfg.n_action_steps) == (2, 16, 15)
        assert (cfg.train_timesteps, cfg.inference_steps, cfg.prediction_type) == (50, 10, "sample")
        assert cfg.ema_power == 0.75 and cfg.clip_sample
    cpu, paper = preset("cpu"), preset("paper")
    assert (cpu.num_points, cpu.pointnet_hidden, cpu.down_dims, cpu.lr) == (512, 64, (64, 128, 256), 1e-4)
    assert (paper.num_points, paper.pointnet_hidden, paper.down_dims, paper.lr) == (4096, 128, (256, 512, 1024), 1e-4)
    assert paper.batch_size == 64 and paper.epochs == 301 and paper.warmup_steps == 500
    assert preset("ci").num_points < cpu.num_points and set(PRESETS) == {"ci", "cpu", "paper"}
    with pytest.raises(UnknownNameError, match="cpu"):
        preset("gpu")


@pytest.mark.parametrize(("changes", "message"), [
    ({"horizon": 18}, "divisible by 4"),
    ({"n_action_steps": 16}, "exceeds horizon"),
    ({"down_dims": (60, 128)}, "divisible by n_groups"),
    ({"inference_steps": 60}, "exceeds train_timesteps"),
    ({"prediction_type": "v"}, "not one of sample, epsilon"),
    ({"lr": 0.0}, "lr must be in"),
    ({"batch_size": 0}, "batch_size must be an integer >= 1"),
])
def test_bad_settings_are_refused_with_the_setting_named(changes, message) -> None:
    with pytest.raises(PolicyError, match=message):
        preset("cpu").replace(**changes)


def test_config_round_trips_through_json_and_refuses_unknown_keys() -> None:
    cfg = preset("cpu")
    assert PolicyConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(PolicyError, match=r"unknown setting.*learning_rate"):
        PolicyConfig.from_dict({**cfg.to_dict(), "learning_rate": 1})


def test_ddim_schedule_and_steps() -> None:
    betas = squared_cosine_betas(50)
    abar = lambda t: math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    assert float(betas[0]) == pytest.approx(1 - abar(1 / 50) / abar(0))
    assert float(betas.max()) <= 0.999 and bool(torch.all(betas[1:] >= betas[:-1]))
    scheduler = DDIMScheduler(50)
    assert scheduler.timesteps(10) == [45, 40, 35, 30, 25, 20, 15, 10, 5, 0]
    # deterministic DDIM: with the exact clean sample, a step keeps the same noise at the next level
    torch.manual_seed(0)
    clean, noise = torch.rand(3, 16, 4) * 1.8 - 0.9, torch.randn(3, 16, 4)
    x45 = scheduler.add_noise(clean, noise, torch.full((3,), 45))
    x40 = scheduler.step(clean, 45, x45, 10)
    torch.testing.assert_close(x40, scheduler.add_noise(clean, noise, torch.full((3,), 40)), atol=1e-5, rtol=0)
    x = x45
    for t in scheduler.timesteps(10):
        x = scheduler.step(clean, t, x, 10)
    torch.testing.assert_close(x, clean, atol=1e-5, rtol=0)  # the last step lands on x_0
    eps_mode = DDIMScheduler(50, prediction_type="epsilon")
    torch.testing.assert_close(eps_mode.step(noise, 45, x45, 10), x40, atol=1e-4, rtol=0)
    assert torch.all(scheduler.step(torch.full_like(clean, 7.0), 45, x45, 10).abs() < 7)  # x_0 clipped to [-1, 1]


def test_normalizer_maps_each_dimension_to_minus_one_one() -> None:
    data = np.array([[0.0, 5.0, 1.0, 2.0], [2.0, 5.0, 1.004, 2.5], [1.0, 5.0, 1.002, 3.0]])
    norm = RangeNormalizer(4).fit(data, range_eps=1e-2)
    y = norm.normalize(torch.tensor(data, dtype=torch.float32))
    np.testing.assert_allclose(y[:, 0], [-1, 1, 0], atol=1e-6)
    np.testing.assert_allclose(y[:, 3], [-1, 0, 1], atol=1e-6)
    np.testing.assert_allclose(y[:, 1], 0, atol=1e-6)  # constant: centred
    assert float(y[:, 2].abs().max()) < 0.01  # a 4 mm jitter below range_eps is centred, not stretched
    np.testing.assert_allclose(norm.unnormalize(y).numpy(), data, atol=1e-5)
    assert "scale" in dict(norm.named_buffers())  # saved with the model's weights


def test_ema_warms_up_as_idp3() -> None:
    assert ema_decay(1) == 0.0
    assert ema_decay(2) == pytest.approx(1 - 2 ** -0.75)
    assert ema_decay(101) == pytest.approx(1 - 101 ** -0.75)
    assert ema_decay(10**9) == 0.9999
    model = torch.nn.Linear(2, 1)
    ema = EMA(model)
    with torch.no_grad():
        model.weight.fill_(1.0)
    ema.update(model)  # decay 0: a copy
    torch.testing.assert_close(ema.averaged.weight, model.weight)
    with torch.no_grad():
        model.weight.fill_(3.0)
    ema.update(model)
    d = 1 - 2 ** -0.75
    torch.testing.assert_close(ema.averaged.weight, torch.full((1, 2), d * 1.0 + (1 - d) * 3.0))


def test_pointnet_ignores_point_order_and_has_no_normalisation_layers() -> None:
    torch.manual_seed(0)
    net = MultiStagePointNet(hidden=32, out=24, stages=4)
    points = torch.rand(3, 200, 3)
    features = net(points)
    assert features.shape == (3, 24)
    torch.testing.assert_close(net(points[:, torch.randperm(200)]), features, atol=1e-5, rtol=0)
    encoder = ObservationEncoder(44, hidden=32, out=24, stages=4, mlp=(64, 64))
    assert encoder(points, torch.rand(3, 44)).shape == (3, 24 + 64)
    norms = (torch.nn.BatchNorm1d, torch.nn.LayerNorm, torch.nn.GroupNorm)
    assert not any(isinstance(m, norms) for m in encoder.modules())


def test_pointnet_computes_ipd3s_convolutions_and_their_gradients() -> None:
    """The GEMM form equals iDP3's written out with its 1x1 convolutions, concatenations and maxes."""
    torch.manual_seed(1)
    net = MultiStagePointNet(hidden=16, out=12, stages=3)
    points = torch.rand(4, 50, 3, requires_grad=True)

    def by_convolutions(p: torch.Tensor) -> torch.Tensor:
        x = torch.relu(net.lift(p.transpose(1, 2)))
        outputs = []
        for local, mix in zip(net.local, net.mix, strict=True):
            x = torch.relu(local(x))
            x = torch.relu(mix(torch.cat([x, x.amax(dim=-1, keepdim=True).expand_as(x)], dim=1)))
            outputs.append(x)
        return net.head(torch.cat(outputs, dim=1)).amax(dim=-1)

    want = by_convolutions(points)
    got = net(points)
    torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-5)
    (want_grad,) = torch.autograd.grad(want.square().sum(), net.mix[1].weight)
    (got_grad,) = torch.autograd.grad(got.square().sum(), net.mix[1].weight)
    torch.testing.assert_close(got_grad, want_grad, atol=1e-5, rtol=1e-4)


def test_unet_shapes_film_and_horizon_check() -> None:
    torch.manual_seed(0)
    unet = ConditionalUnet1D(44, 10, step_embed_dim=16, down_dims=(16, 32, 64))
    x, steps = torch.randn(2, 16, 44), torch.tensor([3, 30])
    cond = torch.randn(2, 10)
    out = unet(x, steps, cond)
    assert out.shape == (2, 16, 44)
    assert not torch.allclose(unet(x, steps, cond + 1.0), out)  # the condition modulates the blocks
    assert not torch.allclose(unet(x, torch.tensor([40, 30]), cond), out)  # and so does the step
    with pytest.raises(ValueError, match="divisible by 4"):
        unet(torch.randn(2, 18, 44), steps, cond)


@pytest.mark.parametrize(("kernel", "padding", "bias"), [(5, 2, True), (1, 0, True), (3, 1, False), (4, 0, True)])
def test_a_batch_of_one_is_convolved_as_pytorch_convolves_it(kernel, padding, bias) -> None:
    torch.manual_seed(0)
    conv = Conv1d(6, 9, kernel, padding=padding, bias=bias)
    for x in (torch.randn(1, 6, 16), torch.randn(3, 6, 16)):  # the matrix product, and PyTorch's own path
        torch.testing.assert_close(conv(x), torch.nn.functional.conv1d(x, conv.weight, conv.bias, padding=padding))
    x = torch.randn(1, 6, 16, requires_grad=True)
    conv(x).square().sum().backward()  # the product path is differentiable too
    reference = x.detach().clone().requires_grad_(True)
    torch.nn.functional.conv1d(reference, conv.weight, conv.bias, padding=padding).square().sum().backward()
    torch.testing.assert_close(x.grad, reference.grad)
    strided = Conv1d(6, 9, 3, stride=2, padding=1)  # not stride 1: PyTorch's convolution
    x = torch.randn(1, 6, 16)
    torch.testing.assert_close(strided(x), torch.nn.functional.conv1d(x, strided.weight, strided.bias, stride=2,
                                                                      padding=1))


def test_the_traced_denoiser_computes_the_unet_and_follows_its_weights() -> None:
    torch.manual_seed(0)
    unet = ConditionalUnet1D(44, 10, step_embed_dim=16, down_dims=(16, 32, 64)).eval()
    denoiser = TracedDenoiser(unet)
    x, cond = torch.randn(1, 16, 44), torch.randn(1, 10)
    with torch.no_grad():
        for step in (0, 25, 45):  # the step is an input of the trace, not a constant of it
            t = torch.tensor([step])
            torch.testing.assert_close(denoiser(x, t, cond), unet(x, t, cond), rtol=1e-5, atol=1e-5)
        batch = (torch.randn(3, 16, 44), torch.tensor([1, 2, 3]), torch.randn(3, 10))  # another shape, another trace
        torch.testing.assert_close(denoiser(*batch), unet(*batch), rtol=1e-5, atol=1e-5)
        for parameter in unet.parameters():  # weights loaded later are the ones used
            parameter.mul_(0.5)
        torch.testing.assert_close(denoiser(x, torch.tensor([25]), cond), unet(x, torch.tensor([25]), cond),
                                   rtol=1e-5, atol=1e-5)
    assert len(denoiser._traces) == 2
    grad_out = denoiser(x, torch.tensor([25]), cond)  # with gradients on it is the UNet itself
    assert grad_out.requires_grad


def test_a_unet_that_cannot_be_traced_runs_untraced_with_a_warning(monkeypatch) -> None:
    torch.manual_seed(0)
    unet = ConditionalUnet1D(44, 10, step_embed_dim=16, down_dims=(16, 32, 64)).eval()
    denoiser = TracedDenoiser(unet)

    def refuse(*args, **kwargs):
        raise RuntimeError("an operation the tracer cannot record")

    monkeypatch.setattr(torch.jit, "trace", refuse)
    x, t, cond = torch.randn(1, 16, 44), torch.tensor([5]), torch.randn(1, 10)
    with torch.no_grad(), pytest.warns(RuntimeWarning, match="cannot record.*runs untraced"):
        out = denoiser(x, t, cond)
    with torch.no_grad():
        torch.testing.assert_close(out, unet(x, t, cond))
        torch.testing.assert_close(denoiser(x, t, cond), out)  # asked once per shape, not on every call


def test_a_traced_rollout_runner_acts_as_the_untraced_one() -> None:
    from typetele.policy.rollout import ChunkRunner

    cfg = preset("ci")
    torch.manual_seed(0)
    model = DiffusionPolicy(cfg, 50, 50).eval()
    model.action_normalizer.fit(np.random.default_rng(0).uniform(-0.5, 2.0, (100, 50)), range_eps=cfg.action_range_eps)
    model.state_normalizer.fit(np.random.default_rng(1).uniform(-0.5, 2.0, (100, 50)), range_eps=cfg.action_range_eps)
    rng = np.random.default_rng(2)
    state = np.zeros(44, np.float32)
    state[3:6], state[9:12] = [0.1, 0.2, 0.3], [0.3, -0.2, 0.1]
    traced, plain = ChunkRunner(model, seed=4), ChunkRunner(model, seed=4, traced=False)
    assert traced.denoiser is not None and plain.denoiser is None
    for _ in range(cfg.n_action_steps + 2):  # two inferences each
        cloud = rng.uniform(-1, 1, (cfg.num_points + 20, 3))
        np.testing.assert_allclose(traced.act(cloud, state), plain.act(cloud, state), rtol=1e-4, atol=1e-4)
    assert len(traced.inference_s) == len(plain.inference_s) == 2


def test_policy_predicts_a_chunk_within_the_actions_range() -> None:
    cfg = preset("ci")
    torch.manual_seed(0)
    model = DiffusionPolicy(cfg, 44, 44).eval()
    actions = np.random.default_rng(0).uniform(-0.5, 2.0, (100, 44))
    model.action_normalizer.fit(actions, range_eps=cfg.action_range_eps)
    out = model.predict(torch.rand(2, 2, 500, 3), torch.rand(2, 2, 44), generator=torch.Generator().manual_seed(1))
    assert out["action"].shape == (2, 15, 44) and out["action_pred"].shape == (2, 16, 44)
    torch.testing.assert_close(out["action"], out["action_pred"][:, 1:16])
    lo, hi = torch.tensor(actions.min(0), dtype=torch.float32), torch.tensor(actions.max(0), dtype=torch.float32)
    assert torch.all(out["action_pred"] >= lo - 1e-4) and torch.all(out["action_pred"] <= hi + 1e-4)
    again = model.predict(torch.rand(2, 2, 500, 3), torch.rand(2, 2, 44), generator=torch.Generator().manual_seed(1))
    assert not torch.allclose(again["action"], out["action"])  # other observations, another chunk


def test_blended_targets_run_from_one_action_to_the_next() -> None:
    from typetele.core.rotations import quat_to_rotvec
    from typetele.policy.rollout import blend
    from typetele.record.frame import unpack_poses

    a, b = np.zeros(44), np.zeros(44)
    a[6:9], b[6:9] = [0.4, -0.2, 1.0], [0.5, -0.1, 0.9]  # right wrist position
    b[9:12] = [0.0, 0.0, 1.2]  # right wrist turns 1.2 rad about z
    b[28:44] = 1.0  # right hand closes
    for fraction in (0.0, 0.25, 1.0):
        (left, right), (q_left, q_right) = blend(unpack_poses(a), unpack_poses(b), fraction)
        assert np.allclose(right.pos, a[6:9] + fraction * (b[6:9] - a[6:9]))
        assert np.allclose(quat_to_rotvec(right.quat), [0.0, 0.0, 1.2 * fraction], atol=1e-9)
        assert np.allclose(q_right, fraction) and np.allclose(q_left, 0.0) and np.allclose(left.pos, 0.0)
