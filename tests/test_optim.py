"""The optimizer preset (lerobot_djfm/optim.py): LeRobot's AdamW fields and math, torch's fused kernel."""

from __future__ import annotations

import copy

import draccus
import pytest
import torch
from lerobot.optim.optimizers import AdamWConfig, OptimizerConfig
from test_recipe_options import POLICIES, batch, make_policy, train_steps

from lerobot_djfm import DDPMBaselineConfig, DenseJumpFlowConfig
from lerobot_djfm.optim import FusedAdamWConfig, can_fuse


@pytest.mark.parametrize("config_cls", [DenseJumpFlowConfig, DDPMBaselineConfig])
def test_preset_is_lerobots_adamw_with_the_policys_values(config_cls):
    cfg = config_cls(optimizer_lr=3e-4, optimizer_weight_decay=0.05, optimizer_betas=(0.8, 0.99))
    opt = cfg.get_optimizer_preset()
    assert isinstance(opt, FusedAdamWConfig) and isinstance(opt, AdamWConfig)
    assert (opt.lr, opt.weight_decay, opt.betas, opt.eps, opt.grad_clip_norm) == (
        3e-4,
        0.05,
        (0.8, 0.99),
        cfg.optimizer_eps,
        cfg.optimizer_grad_clip_norm,
    )
    assert opt.type == "djfm_adamw"


def test_preset_round_trips_through_train_config_json():
    """train_config.json records the type, and a resumed run parses it back to the same class."""
    opt = DenseJumpFlowConfig(optimizer_lr=3e-4).get_optimizer_preset()
    encoded = draccus.encode(opt, OptimizerConfig)
    assert encoded["type"] == "djfm_adamw"
    decoded = draccus.decode(OptimizerConfig, encoded)
    assert type(decoded) is FusedAdamWConfig and decoded == opt


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
@pytest.mark.parametrize("ema", [None, 0.9])
def test_fused_preset_trains_like_torchs_loop_adamw(config_cls, policy_cls, ema):
    """On the CPU the preset asks for the fused kernel, and 20 steps land where torch's for-loop AdamW
    (what LeRobot's AdamWConfig builds) lands, to float32 rounding; EMA copies included."""
    kw = {"ema_decay": ema, "optimizer_lr": 1e-2, "optimizer_weight_decay": 0.1}
    fused_policy = make_policy(config_cls, policy_cls, **kw)
    loop_policy = copy.deepcopy(fused_policy)
    preset = fused_policy.config.get_optimizer_preset()
    fused = preset.build(fused_policy.get_optim_params())
    assert all(group["fused"] is True for group in fused.param_groups)
    loop = AdamWConfig(**{k: getattr(preset, k) for k in ("lr", "betas", "eps", "weight_decay")}).build(
        loop_policy.get_optim_params()
    )
    assert all(group["fused"] is None for group in loop.param_groups)  # torch's default: the loop on CPU
    for policy, optimizer in ((fused_policy, fused), (loop_policy, loop)):
        torch.manual_seed(0)  # the first step's draws come from torch's RNG (later ones are step-keyed)
        train_steps(policy, optimizer, 20)
    moved = False
    for (name, a), (_, b) in zip(
        fused_policy.state_dict().items(), loop_policy.state_dict().items(), strict=True
    ):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4, msg=name)
        moved |= not torch.equal(a, make_policy(config_cls, policy_cls, **kw).state_dict()[name])
    assert moved  # the steps did train


def test_fused_optimizer_state_resumes_exactly():
    """A resumed run (optimizer state saved and loaded, as lerobot-train does) steps exactly like the
    uninterrupted one."""
    policy = make_policy(ema_decay=0.9, optimizer_lr=1e-2)
    opt = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    train_steps(policy, opt, 3)
    resumed = copy.deepcopy(policy)
    resumed_opt = resumed.config.get_optimizer_preset().build(resumed.get_optim_params())
    resumed_opt.load_state_dict(copy.deepcopy(opt.state_dict()))
    train_steps(policy, opt, 3, first_seed=3)
    train_steps(resumed, resumed_opt, 3, first_seed=3)
    for (name, a), (_, b) in zip(policy.state_dict().items(), resumed.state_dict().items(), strict=True):
        assert torch.equal(a, b), name


def test_build_takes_param_groups_and_falls_back_to_torchs_default():
    w, b = torch.nn.Parameter(torch.ones(3)), torch.nn.Parameter(torch.zeros(2))
    groups = FusedAdamWConfig(lr=1e-3).build([{"params": iter([w])}, {"params": [b], "lr": 1e-4}])
    assert [g["lr"] for g in groups.param_groups] == [1e-3, 1e-4] and groups.param_groups[0]["params"] == [w]
    assert all(g["fused"] is True for g in groups.param_groups)
    meta = torch.nn.Parameter(torch.ones(3, device="meta"))  # a device without a fused kernel
    assert not can_fuse([meta]) and not can_fuse([w, meta])
    assert FusedAdamWConfig().build([meta]).param_groups[0]["fused"] is None
    assert not can_fuse([torch.ones(2, dtype=torch.long)]) and can_fuse([w, b])


def test_preset_steps_a_policy_batch():
    """One real loss step through the preset optimizer changes the trained weights and keeps them finite."""
    policy = make_policy(optimizer_lr=1e-2)
    opt = policy.config.get_optimizer_preset().build(policy.get_optim_params())
    before = [p.detach().clone() for p in policy.parameters()]
    loss, _ = policy.forward(batch())
    loss.backward()
    opt.step()
    after = list(policy.parameters())
    assert all(torch.isfinite(p).all() for p in after)
    assert any(not torch.equal(a, b) for a, b in zip(before, after, strict=True))
