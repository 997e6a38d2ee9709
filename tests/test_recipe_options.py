"""The training recipe beyond the paper (issue #10), each option off by default (= the paper):
dropout and LayerNorm in the MLPs, observation noise, an LR schedule with warm-up, an EMA of the
weights, and ACT-style temporal ensembling of action chunks. Shared by djfm and djfm_ddpm."""

from __future__ import annotations

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from torch import nn

from helpers import perturbed
from lerobot_djfm import DDPMBaselineConfig, DDPMBaselinePolicy, DenseJumpFlowConfig, DenseJumpFlowPolicy
from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.time_grids import make_time_grid

STATE, ACT = 5, 3
POLICIES = [(DenseJumpFlowConfig, DenseJumpFlowPolicy), (DDPMBaselineConfig, DDPMBaselinePolicy)]
# The fused loop regroups the first layer's sum (action + time + obs terms): float32 rounding only.
TOL = dict(atol=2e-5, rtol=1e-5)


def make_config(config_cls=DenseJumpFlowConfig, **kw):
    kw.setdefault("obs_encoder_dims", (16, 16))
    kw.setdefault("velocity_dims", (32, 32))
    return config_cls(
        device="cpu",
        input_features={"observation.state": PolicyFeature(FeatureType.STATE, (STATE,))},
        output_features={"action": PolicyFeature(FeatureType.ACTION, (ACT,))},
        **kw,
    )


def make_policy(config_cls=DenseJumpFlowConfig, policy_cls=DenseJumpFlowPolicy, seed=0, **kw):
    torch.manual_seed(seed)
    return policy_cls(make_config(config_cls, **kw))


def batch(n=8, seed=0, chunk=None):
    g = torch.Generator().manual_seed(seed)
    shape = (n, ACT) if chunk is None else (n, chunk, ACT)
    return {"observation.state": torch.randn(n, STATE, generator=g), "action": torch.randn(*shape, generator=g)}


# --- config validation ------------------------------------------------------------------------------
@pytest.mark.parametrize("config_cls", [DenseJumpFlowConfig, DDPMBaselineConfig])
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"dropout": 1.0}, r"dropout must be a number in \[0, 1\) \(0 = off, the paper\), got 1.0"),
        ({"dropout": -0.1}, r"dropout must be a number in \[0, 1\).*got -0.1"),
        ({"dropout": float("nan")}, r"dropout must be a number in \[0, 1\).*got nan"),
        ({"dropout": True}, r"dropout must be a number in \[0, 1\).*got True"),
        ({"layer_norm": "yes"}, r"layer_norm must be true or false, got 'yes'"),
        ({"obs_noise_std": -0.1}, r"obs_noise_std must be a finite number >= 0, got -0.1"),
        ({"obs_noise_std": float("inf")}, r"obs_noise_std must be a finite number >= 0, got inf"),
        ({"ema_decay": 1.0}, r"ema_decay must be a number in \(0, 1\), e.g. 0.999, or null for no EMA; got 1.0"),
        ({"ema_decay": 0.0}, r"ema_decay must be a number in \(0, 1\).*got 0.0"),
        ({"ema_decay": float("nan")}, r"ema_decay must be a number in \(0, 1\).*got nan"),
        ({"ema_decay": True}, r"ema_decay must be a number in \(0, 1\).*got True"),
        ({"chunk_size": 4, "n_action_steps": 2, "temporal_ensemble_coeff": 0.01},
         r"temporal_ensemble_coeff needs n_action_steps = 1 .*got n_action_steps = 2"),
        ({"chunk_size": 4, "temporal_ensemble_coeff": float("inf")},
         r"temporal_ensemble_coeff must be a finite number \(e.g. 0.01\), or null for no ensembling; got inf"),
        ({"chunk_size": 4, "temporal_ensemble_coeff": "0.01"}, r"temporal_ensemble_coeff must be a finite number.*got '0.01'"),
        ({"scheduler": "linear"}, r"unknown scheduler 'linear'; valid: none, cosine, constant_with_warmup"),
        ({"scheduler": "cosine", "scheduler_warmup_steps": -1}, r"scheduler_warmup_steps must be an integer >= 0, got -1"),
        ({"scheduler": "cosine", "scheduler_decay_steps": 0}, r"scheduler_decay_steps must be an integer >= 1, or null"),
        ({"scheduler": "cosine", "scheduler_min_lr": 1e-3}, r"scheduler_min_lr must be a number in \[0, optimizer_lr = 0.0001\], got 0.001"),
        ({"scheduler": "cosine", "scheduler_warmup_steps": 100, "scheduler_decay_steps": 100},
         r"scheduler_warmup_steps \(100\) must be smaller than scheduler_decay_steps \(100\)"),
        ({"scheduler_warmup_steps": 100}, r"scheduler_warmup_steps=100 has no effect with scheduler='none'"),
        ({"scheduler_decay_steps": 100}, r"scheduler_decay_steps=100 has no effect with scheduler='none'"),
        ({"scheduler": "constant_with_warmup", "scheduler_min_lr": 1e-6},
         r"scheduler_min_lr=1e-06 has no effect with scheduler='constant_with_warmup': it applies to cosine"),
    ],
)
def test_invalid_recipe_values_are_refused_naming_the_value(config_cls, kwargs, message):
    with pytest.raises(ValueError, match=message):
        config_cls(**kwargs)


@pytest.mark.parametrize("config_cls", [DenseJumpFlowConfig, DDPMBaselineConfig])
def test_recipe_defaults_are_the_papers(config_cls):
    cfg = config_cls()
    assert (cfg.dropout, cfg.layer_norm, cfg.obs_noise_std, cfg.ema_decay) == (0.0, False, 0.0, None)
    assert cfg.temporal_ensemble_coeff is None
    assert (cfg.scheduler, cfg.scheduler_warmup_steps, cfg.scheduler_decay_steps, cfg.scheduler_min_lr) == ("none", 0, None, 0.0)
    assert cfg.get_scheduler_preset() is None  # a constant lr, as in the paper
    assert cfg.optimizer_weight_decay == 0.01 and cfg.get_optimizer_preset().weight_decay == 0.01  # torch AdamW's


@pytest.mark.parametrize(
    "args, message",
    [
        (["--policy.ema_decay=1.5"], "ema_decay must be a number in (0, 1), e.g. 0.999, or null for no EMA; got 1.5"),
        (["--policy.chunk_size=4", "--policy.n_action_steps=2", "--policy.temporal_ensemble_coeff=0.01"],
         "temporal_ensemble_coeff needs n_action_steps = 1"),
        (["--policy.scheduler=cosin"], "unknown scheduler 'cosin'; valid: none, cosine, constant_with_warmup"),
        (["--policy.prediction=noise"], "unknown prediction 'noise'; valid: velocity, action, residual"),
        (["--policy.prediction=action", "--policy.loss_space=x"], "unknown loss_space 'x'; valid: velocity, action"),
    ],
)
def test_lerobot_train_cli_names_a_bad_recipe_value(monkeypatch, capsys, args, message):
    import sys

    from lerobot.scripts import lerobot_train as entry

    monkeypatch.setattr(sys, "argv", ["lerobot-train", "--policy.type=djfm", "--dataset.repo_id=local/x",
                                      "--dataset.root=/nonexistent", "--policy.device=cpu", *args])
    with pytest.raises(SystemExit) as exit_info:
        entry.train()
    err = capsys.readouterr().err
    assert exit_info.value.code == 1 and message in err, err


NEW_FIELDS = ("dropout", "layer_norm", "obs_noise_std", "ema_decay", "scheduler", "scheduler_warmup_steps",
              "scheduler_decay_steps", "scheduler_min_lr", "temporal_ensemble_coeff")


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_a_checkpoint_saved_before_these_fields_loads_and_acts_as_before(tmp_path, config_cls, policy_cls):
    import json

    policy = perturbed(make_policy(config_cls, policy_cls))
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    assert set(NEW_FIELDS) <= saved.keys()
    (tmp_path / "config.json").write_text(json.dumps({k: v for k, v in saved.items() if k not in NEW_FIELDS}))
    loaded = policy_cls.from_pretrained(tmp_path, load_processors=False)
    assert all(getattr(loaded.config, name) == getattr(config_cls(), name) for name in NEW_FIELDS)
    assert loaded.state_dict().keys() == policy.state_dict().keys()  # the paper's network, no EMA copy
    obs, noise = {"observation.state": torch.randn(2, STATE)}, torch.randn(2, ACT)
    torch.manual_seed(0)
    expected = policy.select_action(obs, noise=noise)
    torch.manual_seed(0)
    assert torch.equal(loaded.select_action(obs, noise=noise), expected)


# --- dropout and layer norm ---------------------------------------------------------------------------
def module_types(seq: nn.Sequential) -> list[str]:
    return [type(m).__name__ for m in seq]


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_layer_norm_and_dropout_modules_sit_where_documented(config_cls, policy_cls):
    plain = make_policy(config_cls, policy_cls).model
    assert module_types(plain.velocity_mlp) == ["Linear", "ReLU", "Linear", "ReLU", "Linear"]  # the paper's
    net = make_policy(config_cls, policy_cls, dropout=0.25, layer_norm=True, activation="gelu").model
    hidden = ["Linear", "LayerNorm", "GELU", "Dropout"]
    assert module_types(net.obs_encoder) == hidden * 2
    assert module_types(net.velocity_mlp) == hidden * 2 + ["Linear"]
    assert all(m.p == 0.25 for m in net.modules() if isinstance(m, nn.Dropout))
    norms = [m for m in net.modules() if isinstance(m, nn.LayerNorm)]
    assert [m.normalized_shape for m in norms] == [(16,), (16,), (32,), (32,)]
    # LayerNorm's affine parameters are trained (they are parameters of the policy, seen by the optimizer)
    ln_policy = make_policy(config_cls, policy_cls, layer_norm=True)
    optimised = {id(p) for p in ln_policy.get_optim_params()}
    assert all(id(m.weight) in optimised for m in ln_policy.modules() if isinstance(m, nn.LayerNorm))


def test_layer_norm_normalises_each_hidden_pre_activation():
    net = perturbed(make_policy(layer_norm=True)).model
    with torch.no_grad():
        for m in net.modules():  # unit gain, zero shift: the normalised values themselves
            if isinstance(m, nn.LayerNorm):
                m.weight.fill_(1.0)
                m.bias.zero_()
    seen = []
    handles = [m.register_forward_hook(lambda m, i, o: seen.append(o)) for m in net.modules() if isinstance(m, nn.LayerNorm)]
    net(torch.randn(6, ACT), torch.rand(6), torch.randn(6, STATE))
    for h in handles:
        h.remove()
    assert len(seen) == 4
    for out in seen:
        torch.testing.assert_close(out.mean(-1), torch.zeros(6), atol=1e-5, rtol=0)
        torch.testing.assert_close(out.var(-1, unbiased=False), torch.ones(6), atol=1e-3, rtol=0)


def without_dropout(seq: nn.Sequential) -> nn.Sequential:
    return nn.Sequential(*[m for m in seq if not isinstance(m, nn.Dropout)])


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_dropout_acts_in_training_and_is_the_identity_in_eval(config_cls, policy_cls):
    policy = perturbed(make_policy(config_cls, policy_cls, dropout=0.5))
    net = policy.model
    a, t, s = torch.randn(16, ACT), torch.rand(16), torch.randn(16, STATE)
    plain = without_dropout(net.velocity_mlp)
    with torch.no_grad():
        expected = plain(torch.cat([a, net.time_embed(t), without_dropout(net.obs_encoder)(s)], -1))
        policy.train()
        first, second = net(a, t, s), net(a, t, s)
        assert not torch.allclose(first, second)  # a fresh mask per call
        assert not torch.allclose(first, expected)
        policy.eval()
        assert torch.equal(net(a, t, s), expected)
    # The loss trains through dropout; inference switches the policy to eval itself.
    policy.train()
    loss, _ = policy.forward(batch())
    loss.backward()
    assert torch.isfinite(loss)
    noise = torch.randn(4, ACT)
    state = {"observation.state": s[:4]}
    policy.train()
    torch.manual_seed(2)  # DDPM's ancestral steps draw noise too
    got = policy.predict_action_chunk(state, noise=noise)
    assert not policy.training
    torch.manual_seed(2)
    assert torch.equal(got, policy.predict_action_chunk(state, noise=noise))  # no dropout mask drawn


@pytest.mark.parametrize(
    "kw",
    [
        dict(layer_norm=True),
        dict(dropout=0.3),
        dict(layer_norm=True, dropout=0.1, activation="gelu", time_embedding="sinusoidal", time_embedding_dim=8),
        dict(layer_norm=True, activation="tanh", chunk_size=4, n_action_steps=2, solver="euler", num_inference_steps=16),
    ],
)
def test_fused_inference_loop_matches_the_reference_with_norm_and_dropout(kw):
    policy = perturbed(make_policy(**kw)).eval()
    cfg = policy.config
    state = torch.randn(5, STATE)
    noise = torch.randn(5, cfg.chunk_size * ACT)
    grid = make_time_grid(cfg.solver, cfg.num_inference_steps, cfg.jump_t)
    with torch.no_grad():
        feat = policy.model.encode_obs(state)
        expected = euler_integrate(lambda a, t: policy.model.velocity(a, t, feat), noise, grid)
        assert policy.model._fused_layers() is not None  # eval: the fused loop handles these layers
        policy.model.velocity = None  # the fused loop must not fall back to the reference
        got = policy.predict_action_chunk({"observation.state": state}, noise=noise)
    torch.testing.assert_close(got.reshape(5, -1), expected, **TOL)
    assert not torch.allclose(got.reshape(5, -1), noise)


def test_djfm_dropout_masks_are_step_keyed_so_a_resumed_run_draws_the_same():
    b = batch()
    policy = make_policy(dropout=0.5)
    policy.train()
    losses = []
    for extra_draws in (0, 3):  # e.g. a DataLoader iterator taking its base seed in only one of two runs
        torch.manual_seed(0)
        torch.rand(extra_draws)
        policy._forwards_in_step = 0
        losses.append(policy.forward(b)[0].item())
    assert losses[0] != losses[1]  # before any update(): torch's RNG, as in plain forward calls
    policy.update()
    keyed = []
    for extra_draws in (0, 3):
        torch.manual_seed(0)
        torch.rand(extra_draws)
        policy._forwards_in_step = 0
        before = torch.get_rng_state()
        keyed.append(policy.forward(b)[0].item())
        assert torch.equal(torch.get_rng_state(), before)  # the global RNG is left alone
    assert keyed[0] == keyed[1]
    no_dropout = make_policy()  # the same weights, no dropout: the same a0 and t, so only the masks differ
    no_dropout.train()
    no_dropout.update()
    assert no_dropout.forward(b)[0].item() != keyed[0]
    assert no_dropout._training_draws(b["action"])[3] is None
    policy._forwards_in_step = no_dropout._forwards_in_step = 0
    for x, y in zip(policy._training_draws(b["action"])[:2], no_dropout._training_draws(b["action"])[:2], strict=True):
        assert torch.equal(x, y)


def test_dropout_in_training_mode_gets_the_reference_loop_with_its_masks():
    policy = perturbed(make_policy(dropout=0.5))
    policy.train()
    assert policy.model._fused_layers() is None  # a training Dropout must draw masks
    grid = make_time_grid("dense_jump", 4, 0.5)
    state, noise = torch.randn(3, STATE), torch.randn(3, ACT)
    results = []
    with torch.no_grad():
        for fused_entry in (True, False):
            torch.manual_seed(5)
            feat = policy.model.encode_obs(state)
            if fused_entry:
                results.append(policy.model.integrate(noise, feat, grid))
            else:
                results.append(euler_integrate(lambda a, t: policy.model.velocity(a, t, feat), noise, grid))
    assert torch.equal(*results)  # the same calls in the same order: the same masks


# --- observation noise --------------------------------------------------------------------------------
def encoder_inputs(policy):
    """Records what the obs encoder receives (the state the loss or the sampler conditions on)."""
    seen = []
    policy.model.obs_encoder.register_forward_hook(lambda m, inputs, out: seen.append(inputs[0].clone()))
    return seen


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_obs_noise_is_added_in_training_only(config_cls, policy_cls):
    std = 0.5
    policy = make_policy(config_cls, policy_cls, obs_noise_std=std)
    seen = encoder_inputs(policy)
    b = batch(n=4096)
    state = b["observation.state"]
    policy.train()
    policy.forward(b)
    noise = (seen[-1] - state) / std
    assert abs(noise.mean().item()) < 0.01 and abs(noise.std().item() - 1.0) < 0.01  # std x N(0, I)
    policy.eval()  # e.g. a validation loss: the clean state
    policy.forward(b)
    assert torch.equal(seen[-1], state)
    policy.train()  # inference switches to eval: the clean state
    policy.predict_action_chunk({"observation.state": state[:3]})
    assert torch.equal(seen[-1], state[:3])
    policy.select_action({"observation.state": state[:3]})
    assert torch.equal(seen[-1], state[:3])


def test_obs_noise_off_changes_nothing_in_the_djfm_loss():
    b = batch()
    losses = []
    for std in (0.0, 0.3):
        policy = make_policy(obs_noise_std=std)
        policy.train()
        policy.update()  # step-keyed draws, as under lerobot-train
        losses.append(policy.forward(b)[0].item())
        policy._forwards_in_step = 0
        a0, t, obs, _, _ = policy._training_draws(b["action"], b["observation.state"])
        assert (obs is None) == (std == 0.0)
        if std:  # the flow noise and times do not depend on the observation noise (drawn last)
            assert torch.equal(a0, draws[0]) and torch.equal(t, draws[1])
        draws = (a0, t)
    assert losses[0] != losses[1]  # the noise reaches the loss


def test_djfm_obs_noise_is_step_keyed_so_a_resumed_run_draws_the_same():
    policy = make_policy(obs_noise_std=0.2)
    seen = encoder_inputs(policy)
    policy.train()
    for _ in range(3):
        policy.update()
    b = batch()
    torch.manual_seed(0)
    policy.forward(b)
    reference = seen[-1]
    torch.manual_seed(0)  # same seed, but other code took other numbers from the global RNG
    torch.rand(7)
    policy._forwards_in_step = 0
    policy.forward(b)
    assert torch.equal(seen[-1], reference)
    policy.update()  # the next step draws new noise
    policy.forward(b)
    assert not torch.equal(seen[-1], reference)


# --- learning-rate schedules (LeRobot's own scheduler objects) -----------------------------------------
def lr_trace(cfg, num_training_steps: int, at: list[int]) -> dict[int, float]:
    """The lr each optimizer step uses, as lerobot-train drives them: optimizer.step(), then scheduler.step()."""
    params = [nn.Parameter(torch.zeros(2))]
    optimizer = cfg.get_optimizer_preset().build(params)
    scheduler = cfg.get_scheduler_preset().build(optimizer, num_training_steps)
    out = {}
    for step in range(max(at) + 1):
        out[step] = optimizer.param_groups[0]["lr"]
        params[0].grad = torch.ones(2)
        optimizer.step()
        scheduler.step()
    return {step: out[step] for step in at}


def cosine(lr, min_lr, step, decay):
    import math

    return min_lr + (lr - min_lr) * 0.5 * (1 + math.cos(math.pi * step / decay))


def test_cosine_schedule_warms_up_then_decays_to_the_min_lr():
    from lerobot.optim.schedulers import CosineDecayWithWarmupSchedulerConfig

    lr, min_lr = 1e-3, 1e-5
    cfg = DenseJumpFlowConfig(optimizer_lr=lr, scheduler="cosine", scheduler_warmup_steps=10,
                              scheduler_decay_steps=100, scheduler_min_lr=min_lr)
    preset = cfg.get_scheduler_preset()
    assert type(preset) is CosineDecayWithWarmupSchedulerConfig  # LeRobot's own
    assert (preset.num_warmup_steps, preset.num_decay_steps, preset.peak_lr, preset.decay_lr) == (10, 100, lr, min_lr)
    got = lr_trace(cfg, 1000, [0, 5, 9, 10, 50, 100, 400])
    expected = {
        0: lr / 11,  # LeRobot's warm-up starts at lr / (W + 1)
        5: lr * (1 - (10 / 11) * 0.5),
        9: lr * 10 / 11,  # end of warm-up
        10: cosine(lr, min_lr, 10, 100),  # the cosine runs from step 0; the warm-up replaced its first W steps
        50: cosine(lr, min_lr, 50, 100),
        100: min_lr,  # end of decay
        400: min_lr,  # held afterwards
    }
    for step, value in expected.items():
        assert got[step] == pytest.approx(value, rel=1e-9), step


def test_cosine_schedule_without_decay_steps_decays_over_the_runs_steps():
    lr = 2e-4
    cfg = DenseJumpFlowConfig(optimizer_lr=lr, scheduler="cosine", scheduler_warmup_steps=4)
    assert cfg.get_scheduler_preset().type == "djfm_cosine_decay_with_warmup"
    for steps in (40, 80):  # --steps changes, the schedule follows
        got = lr_trace(cfg, steps, [0, 3, steps // 2, steps])
        assert got[0] == pytest.approx(lr / 5) and got[3] == pytest.approx(lr * 4 / 5)
        assert got[steps // 2] == pytest.approx(lr / 2)  # halfway down the cosine
        assert got[steps] == pytest.approx(0.0, abs=1e-15)  # scheduler_min_lr = 0 reached at --steps
    with pytest.raises(ValueError, match=r"scheduler_warmup_steps \(4\) must be smaller than the run's --steps \(4\)"):
        lr_trace(cfg, 4, [0])


def test_cosine_schedule_longer_than_the_run_is_scaled_by_lerobot():
    """LeRobot 0.6.1: num_decay_steps > --steps scales warm-up and decay by steps / num_decay_steps."""
    lr = 1e-3
    cfg = DenseJumpFlowConfig(optimizer_lr=lr, scheduler="cosine", scheduler_warmup_steps=10, scheduler_decay_steps=100)
    got = lr_trace(cfg, 50, [0, 4, 25, 50])
    assert got[0] == pytest.approx(lr / 6) and got[4] == pytest.approx(lr * 5 / 6)  # W: 10 -> 5
    assert got[25] == pytest.approx(cosine(lr, 0.0, 25, 50)) and got[50] == pytest.approx(0.0, abs=1e-15)  # D: 100 -> 50


def test_constant_with_warmup_schedule():
    from lerobot.optim.schedulers import ConstantWithWarmupSchedulerConfig

    lr = 1e-4
    cfg = DDPMBaselineConfig(optimizer_lr=lr, scheduler="constant_with_warmup", scheduler_warmup_steps=4)
    assert type(cfg.get_scheduler_preset()) is ConstantWithWarmupSchedulerConfig
    got = lr_trace(cfg, 100, [0, 2, 3, 4, 99])
    assert got == pytest.approx({0: 0.0, 2: lr / 2, 3: lr * 3 / 4, 4: lr, 99: lr})  # LeRobot's: 0 at step 0


def test_the_run_length_schedule_is_a_registered_lerobot_scheduler_choice():
    """train_config.json stores it by type name; --resume=true decodes it back through draccus."""
    import draccus
    from lerobot.optim.schedulers import LRSchedulerConfig

    preset = DenseJumpFlowConfig(scheduler="cosine", scheduler_warmup_steps=7, scheduler_min_lr=1e-6).get_scheduler_preset()
    encoded = draccus.encode(preset, LRSchedulerConfig)
    assert encoded["type"] == "djfm_cosine_decay_with_warmup"
    assert draccus.decode(LRSchedulerConfig, encoded) == preset


# --- EMA of the weights: the math ---------------------------------------------------------------------
def test_ema_decay_warm_up_exact_values():
    from lerobot_djfm.ema import ema_decay_at

    assert ema_decay_at(0.999, 0) == 0.1  # the first update keeps 10% of the initialisation
    assert ema_decay_at(0.999, 8) == 0.5
    assert ema_decay_at(0.999, 90) == 0.91
    assert ema_decay_at(0.999, 8990) == 0.999 == ema_decay_at(0.999, 10**6)  # (1 + 8990) / 9000
    assert ema_decay_at(0.5, 7) == 8 / 17 and ema_decay_at(0.5, 8) == 0.5 == ema_decay_at(0.5, 9)
    with pytest.raises(ValueError, match="step must be >= 0, got -1"):
        ema_decay_at(0.9, -1)


def test_ema_update_exact_cases():
    from lerobot_djfm.ema import ema_update_

    avg, cur = [torch.tensor([1.0, 2.0]), torch.tensor([[4.0]])], [torch.tensor([3.0, 0.0]), torch.tensor([[8.0]])]
    ema_update_(avg, cur, 0.5)
    assert torch.equal(avg[0], torch.tensor([2.0, 1.0])) and torch.equal(avg[1], torch.tensor([[6.0]]))
    ema_update_(avg, cur, 0.75)  # 0.75 x 2 + 0.25 x 3, 0.75 x 1 + 0.25 x 0, 0.75 x 6 + 0.25 x 8
    assert torch.equal(avg[0], torch.tensor([2.25, 0.75])) and torch.equal(avg[1], torch.tensor([[6.5]]))
    assert torch.equal(cur[0], torch.tensor([3.0, 0.0]))  # the trained tensors are left alone
    x = [torch.zeros(3)]
    for k in range(1, 11):  # towards a constant 1 with decay 1/2: 1 - 2^-k, exactly
        ema_update_(x, [torch.ones(3)], 0.5)
        assert torch.equal(x[0], torch.full((3,), 1.0 - 2.0**-k))
    with pytest.raises(ValueError, match="2 averaged tensors for 1 trained ones"):
        ema_update_(avg, cur[:1], 0.5)
    with pytest.raises(ValueError, match=r"averaged tensor of shape \(2,\) for a trained one of shape \(3,\)"):
        ema_update_(avg[:1], [torch.zeros(3)], 0.5)


# --- EMA in the policies -------------------------------------------------------------------------------
def train_steps(policy, optimizer, n, chunk=None, first_seed=0):
    """n real lerobot-train-like steps: forward, backward, optimizer step, then policy.update()."""
    policy.train()
    trained = []
    for i in range(n):
        loss, _ = policy.forward(batch(seed=first_seed + i, chunk=chunk))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        policy.update()
        trained.append([p.detach().clone() for p in policy.get_optim_params()])  # with an EMA: raw_model's
    return trained


def hand_average(initial, trained_after_each_step, decay):
    """The EMA in float64 from its definition: a <- d_k a + (1 - d_k) w_k, d_k = min(decay, (1+k)/(10+k))."""
    avg = [p.double() for p in initial]
    for k, weights in enumerate(trained_after_each_step):
        d = min(decay, (1 + k) / (10 + k))
        avg = [d * a + (1 - d) * w.double() for a, w in zip(avg, weights, strict=True)]
    return avg


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_ema_averages_the_trained_weights_over_real_updates(config_cls, policy_cls):
    decay = 0.6
    policy = make_policy(config_cls, policy_cls, ema_decay=decay)
    raw, ema = list(policy.raw_model.parameters()), list(policy.model.parameters())
    assert all(torch.equal(a, b) for a, b in zip(raw, ema, strict=True))  # the average starts at the init
    assert all(not p.requires_grad for p in ema) and all(p.requires_grad for p in raw)
    optimised = list(policy.get_optim_params())
    assert {id(p) for p in optimised} == {id(p) for p in raw}  # the optimizer only sees the trained copy
    initial = [p.detach().clone() for p in raw]
    optimizer = torch.optim.AdamW(optimised, lr=1e-2)
    trained = train_steps(policy, optimizer, 12)
    assert int(policy.ema_step) == 12
    for got, want, now in zip(policy.model.parameters(), hand_average(initial, trained, decay), trained[-1], strict=True):
        torch.testing.assert_close(got.double(), want, atol=1e-6, rtol=1e-6)
        assert not torch.allclose(got, now, atol=1e-4)  # the average lags the trained weights
    assert all(p.grad is None for p in policy.model.parameters())  # the loss trains the raw copy only


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_ema_acts_and_scores_with_the_average(config_cls, policy_cls):
    policy = make_policy(config_cls, policy_cls, ema_decay=0.5)
    train_steps(policy, torch.optim.AdamW(policy.get_optim_params(), lr=1e-2), 5)
    plain = make_policy(config_cls, policy_cls)  # the same network without EMA, given the averaged weights
    plain.model.load_state_dict(policy.model.state_dict())
    state, noise = {"observation.state": torch.randn(4, STATE)}, torch.randn(4, ACT)
    results = []
    for p in (policy, plain):
        torch.manual_seed(3)
        results.append(p.predict_action_chunk(state, noise=noise))
    assert torch.equal(*results)
    raw_actions = policy.raw_model.integrate(noise, policy.raw_model.encode_obs(state["observation.state"]), [0.0, 0.5, 1.0])
    assert not torch.allclose(results[0].reshape(4, -1), raw_actions)
    policy.eval()  # an eval-mode loss (e.g. LeRobot's validation loss) scores the average
    plain.eval()
    losses = []
    for p in (policy, plain):
        torch.manual_seed(4)
        losses.append(p.forward(batch())[0].item())
    assert losses[0] == losses[1]


def test_ema_inference_follows_each_update():
    """The fused loop's cached plan is keyed on weight versions: the in-place EMA update invalidates it."""
    policy = perturbed(make_policy(ema_decay=0.5))
    state, noise = {"observation.state": torch.randn(3, STATE)}, torch.randn(3, ACT)
    before = policy.predict_action_chunk(state, noise=noise)
    train_steps(policy, torch.optim.SGD(policy.get_optim_params(), lr=0.1), 1)
    after = policy.predict_action_chunk(state, noise=noise)
    cfg = policy.config
    grid = make_time_grid(cfg.solver, cfg.num_inference_steps, cfg.jump_t)
    with torch.no_grad():
        feat = policy.model.encode_obs(state["observation.state"])
        expected = euler_integrate(lambda a, t: policy.model.velocity(a, t, feat), noise, grid)
    assert not torch.allclose(after, before)
    torch.testing.assert_close(after.reshape(3, -1), expected, **TOL)


def save_lerobot_checkpoint(policy, optimizer, directory, step):
    """What lerobot-train writes: pretrained_model (weights, config) and training_state."""
    from lerobot.common.train_utils import save_training_state

    policy.save_pretrained(directory / "pretrained_model")
    save_training_state(directory, step, optimizer, None, num_processes=1, batch_size=8)
    return directory / "pretrained_model"


def test_ema_checkpoint_holds_both_weight_sets_and_loads_them(tmp_path):
    from safetensors.torch import load_file

    decay = 0.7
    policy = make_policy(ema_decay=decay)
    initial = [p.detach().clone() for p in policy.raw_model.parameters()]
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-2)
    trained = train_steps(policy, optimizer, 6)
    ckpt = save_lerobot_checkpoint(policy, optimizer, tmp_path / "000006", 6)

    saved = load_file(ckpt / "model.safetensors")
    names = [name for name, _ in policy.model.named_parameters()]
    averaged = hand_average(initial, trained, decay)
    for name, want, raw_now in zip(names, averaged, trained[-1], strict=True):
        torch.testing.assert_close(saved[f"model.{name}"].double(), want, atol=1e-6, rtol=1e-6)  # the EMA weights
        assert torch.equal(saved[f"raw_model.{name}"], raw_now)  # and the trained ones, for --resume
    assert saved["ema_step"].tolist() == [6]

    loaded = DenseJumpFlowPolicy.from_pretrained(ckpt, load_processors=False)
    for key, value in policy.state_dict().items():
        assert torch.equal(loaded.state_dict()[key], value), key
    state, noise = {"observation.state": torch.randn(4, STATE)}, torch.randn(4, ACT)
    assert torch.equal(loaded.predict_action_chunk(state, noise=noise), policy.predict_action_chunk(state, noise=noise))


def test_ema_resume_from_a_checkpoint_continues_bit_identically(tmp_path):
    """Save mid-run, load as lerobot-train --resume does (from_pretrained + load_training_state), go on:
    the same raw weights, EMA and optimizer state as the run that never stopped."""
    from lerobot.common.train_utils import load_training_state

    policy = make_policy(ema_decay=0.8, obs_noise_std=0.1, dropout=0.1)
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-2)
    train_steps(policy, optimizer, 4)
    ckpt = save_lerobot_checkpoint(policy, optimizer, tmp_path / "000004", 4)
    torch.manual_seed(99)  # dropout masks come from torch's global RNG, which LeRobot restores on resume
    rng = torch.get_rng_state()
    train_steps(policy, optimizer, 5, first_seed=4)

    torch.manual_seed(0)  # a new process
    resumed = DenseJumpFlowPolicy.from_pretrained(ckpt, load_processors=False)
    assert resumed._optimizer_steps == 4 and int(resumed.ema_step) == 4
    resumed_optimizer = torch.optim.AdamW(resumed.get_optim_params(), lr=1e-2)
    step, resumed_optimizer, _ = load_training_state(ckpt.parent, resumed_optimizer, None)
    assert step == 4
    torch.set_rng_state(rng)
    train_steps(resumed, resumed_optimizer, 5, first_seed=4)
    for key, value in policy.state_dict().items():
        assert torch.equal(resumed.state_dict()[key], value), key
    assert int(resumed.ema_step) == 9


def test_checkpoints_load_across_ema_settings(tmp_path):
    from lerobot.configs.policies import PreTrainedConfig

    plain = perturbed(make_policy())
    plain.save_pretrained(tmp_path / "plain")
    config = PreTrainedConfig.from_pretrained(tmp_path / "plain", cli_overrides=["--ema_decay=0.99"])
    with_ema = DenseJumpFlowPolicy.from_pretrained(tmp_path / "plain", config=config, load_processors=False)
    for (name, value), raw, ema in zip(plain.model.state_dict().items(), with_ema.raw_model.parameters(),
                                       with_ema.model.parameters(), strict=True):
        assert torch.equal(raw, value) and torch.equal(ema, value), name  # a fresh average from those weights
    assert int(with_ema.ema_step) == 0

    train_steps(with_ema, torch.optim.SGD(with_ema.get_optim_params(), lr=0.1), 2)
    with_ema.save_pretrained(tmp_path / "ema")
    config = PreTrainedConfig.from_pretrained(tmp_path / "ema", cli_overrides=["--ema_decay=null"])
    without = DenseJumpFlowPolicy.from_pretrained(tmp_path / "ema", config=config, load_processors=False)
    assert not hasattr(without, "raw_model")
    for name, value in with_ema.model.state_dict().items():
        assert torch.equal(without.model.state_dict()[name], value), name  # the averaged weights it acted with


# --- temporal ensembling -------------------------------------------------------------------------------
def identity_flow_policy(**kw):
    """A real djfm policy whose network is all zeros, sampled with one Euler step: the chunk it
    predicts is exactly the noise it is given, so a test chooses the chunks."""
    policy = make_policy(solver="euler", num_inference_steps=1, **kw)
    with torch.no_grad():
        for p in policy.parameters():
            p.zero_()
    return policy


def known_chunk(t, batch_size=2, chunk=3):
    """Chunk predicted at step t: entry j (for step t + j) = 10 t + j, plus 100 x env index."""
    values = torch.tensor([[100.0 * b + 10.0 * t + j for j in range(chunk)] for b in range(batch_size)])
    return values[:, :, None].expand(batch_size, chunk, ACT).contiguous()


def offline_ensemble(chunks, t, coeff):
    """ACT's weighted average of every prediction for step t: weights exp(-coeff i), i = 0 the oldest."""
    import math

    preds = [(s, chunks[s][:, t - s].double()) for s in range(len(chunks)) if 0 <= t - s < chunks[s].shape[1]]
    weights = [math.exp(-coeff * i) for i in range(len(preds))]
    return sum(w * p for w, (_, p) in zip(weights, preds, strict=True)) / sum(weights)


@pytest.mark.parametrize("coeff", [0.0, 0.5, -0.3])
def test_temporal_ensembling_is_exact_on_a_known_sequence_of_chunks(coeff):
    import math

    policy = identity_flow_policy(chunk_size=3, temporal_ensemble_coeff=coeff)
    obs = {"observation.state": torch.randn(2, STATE)}
    chunks = [known_chunk(t) for t in range(6)]
    assert torch.equal(policy.predict_action_chunk(obs, noise=chunks[1]), chunks[1])  # the chunks are the known ones
    got = [policy.select_action(obs, noise=chunk) for chunk in chunks]
    w1, w2 = math.exp(-coeff), math.exp(-2 * coeff)
    by_hand = {0: 0.0, 1: (1 + 10 * w1) / (1 + w1), 2: (2 + 11 * w1 + 20 * w2) / (1 + w1 + w2),
               3: (12 + 21 * w1 + 30 * w2) / (1 + w1 + w2), 5: (32 + 41 * w1 + 50 * w2) / (1 + w1 + w2)}
    for t, value in by_hand.items():  # env 0; env 1 is the same + 100
        torch.testing.assert_close(got[t][0].double(), torch.full((ACT,), value, dtype=torch.float64), atol=1e-4, rtol=1e-6)
        torch.testing.assert_close(got[t][1].double(), torch.full((ACT,), value + 100, dtype=torch.float64), atol=1e-4, rtol=1e-6)
    for t in range(6):
        assert got[t].shape == (2, ACT)
        torch.testing.assert_close(got[t].double(), offline_ensemble(chunks, t, coeff), atol=1e-4, rtol=1e-6)

    policy.reset()  # a new episode: nothing of the old chunks remains
    fresh = known_chunk(7)
    assert torch.equal(policy.select_action(obs, noise=fresh), fresh[:, 0])


@pytest.mark.parametrize("config_cls, policy_cls", POLICIES)
def test_temporal_ensembling_averages_the_policys_own_predictions(config_cls, policy_cls):
    policy = perturbed(make_policy(config_cls, policy_cls, chunk_size=4, temporal_ensemble_coeff=0.1))
    recorded = []
    real_predict = policy.predict_action_chunk

    def recording_predict(batch, noise=None, **kwargs):  # the real method, its outputs kept
        chunk = real_predict(batch, noise=noise, **kwargs)
        recorded.append(chunk.clone())
        return chunk

    policy.predict_action_chunk = recording_predict
    policy.reset()
    obs = [{"observation.state": torch.randn(3, STATE)} for _ in range(7)]
    got = [policy.select_action(o) for o in obs]
    assert len(recorded) == 7  # a new chunk at every step
    for t in range(7):
        torch.testing.assert_close(got[t].double(), offline_ensemble(recorded, t, 0.1), atol=1e-5, rtol=1e-5)
    assert not torch.allclose(got[3], recorded[3][:, 0])  # really an average, not the newest chunk


def test_without_ensembling_the_action_queue_is_unchanged():
    policy = identity_flow_policy(chunk_size=3, n_action_steps=2)
    obs = {"observation.state": torch.randn(2, STATE)}
    got = [policy.select_action(obs, noise=known_chunk(t)) for t in range(4)]
    # chunk 0 gives steps 0, 1; the noise of step 2 (chunk "2") gives steps 2, 3
    for t, (chunk_t, j) in enumerate([(0, 0), (0, 1), (2, 0), (2, 1)]):
        assert torch.equal(got[t], known_chunk(chunk_t)[:, j])


# --- everything at once through lerobot-train: chunked + ensembled, EMA, cosine, noise, norm, dropout, shortcut
RECIPE_ARGS = (
    "--policy.chunk_size=4", "--policy.n_action_steps=1", "--policy.temporal_ensemble_coeff=0.01",
    "--policy.ema_decay=0.9", "--policy.scheduler=cosine", "--policy.scheduler_warmup_steps=3",
    "--policy.scheduler_min_lr=1e-5", "--policy.optimizer_lr=1e-3", "--policy.obs_noise_std=0.05",
    "--policy.layer_norm=true", "--policy.dropout=0.1", "--policy.shortcut_fraction=0.25",
)


def lerobot_train(monkeypatch, *args):
    import sys

    from lerobot.scripts import lerobot_train as entry

    monkeypatch.setattr(sys, "argv", ["lerobot-train", *args])
    entry.main()


@pytest.fixture(scope="module")
def recipe_runs(tmp_path_factory):
    """Run A (in-process): 20 steps, checkpoints at 10 and 20. Run B: A's step-10 checkpoint resumed
    to 20 by `lerobot-train --resume=true` in a new process."""
    import json
    import os
    import shutil

    from helpers import make_tiny_dataset, run_cli, use_cli_env

    tmp = tmp_path_factory.mktemp("recipe")
    monkeypatch = pytest.MonkeyPatch()
    use_cli_env(monkeypatch, tmp)
    # 400 frames / batch 8 = 50 steps per epoch: the resume lands in epoch 0 (see test_resilience's xfail)
    root = make_tiny_dataset(tmp / "data", n_episodes=4, episode_len=100)
    run_a, run_b = tmp / "A", tmp / "B"
    try:
        lerobot_train(
            monkeypatch, "--policy.type=djfm", "--dataset.repo_id=local/djfm_tiny", f"--dataset.root={root}",
            "--steps=20", "--batch_size=8", "--num_workers=0", "--log_freq=10", "--save_freq=10", "--seed=5",
            f"--output_dir={run_a}", "--policy.device=cpu", "--policy.obs_encoder_dims=[32]",
            "--policy.velocity_dims=[64,64]", *RECIPE_ARGS,
        )
        shutil.copytree(run_a, run_b, symlinks=True)
        shutil.rmtree(run_b / "checkpoints" / "000020")
        (run_b / "checkpoints" / "last").unlink()
        os.symlink("000010", run_b / "checkpoints" / "last")
        config = run_b / "checkpoints" / "last" / "pretrained_model" / "train_config.json"
        cfg = json.loads(config.read_text())
        cfg["output_dir"] = str(run_b)
        config.write_text(json.dumps(cfg, indent=4))
        # a fresh process, as a real resume: the plugin is discovered and the saved scheduler choice decoded
        run_cli(["lerobot-train", f"--config_path={config}", "--resume=true"], tmp)
    finally:
        monkeypatch.undo()
    return {"A": run_a, "B": run_b, "root": root}


@pytest.mark.slow
def test_recipe_through_lerobot_train_resumes_bit_identically(recipe_runs):
    import json

    from safetensors.torch import load_file

    ckpt_a = recipe_runs["A"] / "checkpoints" / "000020"
    ckpt_b = recipe_runs["B"] / "checkpoints" / "000020"
    train_cfg = json.loads((ckpt_a / "pretrained_model" / "train_config.json").read_text())
    assert train_cfg["scheduler"]["type"] == "djfm_cosine_decay_with_warmup"  # the policy's preset, saved
    assert train_cfg["policy"]["ema_decay"] == 0.9 and train_cfg["policy"]["temporal_ensemble_coeff"] == 0.01
    assert train_cfg["policy"]["shortcut_fraction"] == 0.25  # its step-keyed draws resume exactly too

    weights_a = load_file(ckpt_a / "pretrained_model" / "model.safetensors")
    weights_b = load_file(ckpt_b / "pretrained_model" / "model.safetensors")
    assert weights_a.keys() == weights_b.keys()
    for key in weights_a:
        assert torch.equal(weights_a[key], weights_b[key]), key  # raw, EMA and step count: bit-identical
    assert weights_a["ema_step"].tolist() == [20]
    half = load_file(recipe_runs["A"] / "checkpoints" / "000010" / "pretrained_model" / "model.safetensors")
    assert half["ema_step"].tolist() == [10]
    assert not torch.equal(half["raw_model.velocity_mlp.0.weight"], weights_a["raw_model.velocity_mlp.0.weight"])
    assert not torch.equal(weights_a["model.velocity_mlp.0.weight"], weights_a["raw_model.velocity_mlp.0.weight"])
    optim_a = load_file(ckpt_a / "training_state" / "optimizer_state.safetensors")
    optim_b = load_file(ckpt_b / "training_state" / "optimizer_state.safetensors")
    assert all(torch.equal(optim_a[k], optim_b[k]) for k in optim_a)

    # The LR schedule LeRobot ran: cosine over --steps = 20 from 1e-3 down to 1e-5.
    sched_a = json.loads((ckpt_a / "training_state" / "scheduler_state.json").read_text())
    assert sched_a == json.loads((ckpt_b / "training_state" / "scheduler_state.json").read_text())
    assert sched_a["last_epoch"] == 20 and sched_a["_last_lr"] == pytest.approx([1e-5])
    sched_half = json.loads((recipe_runs["A"] / "checkpoints" / "000010" / "training_state" / "scheduler_state.json").read_text())
    assert sched_half["_last_lr"] == pytest.approx([cosine(1e-3, 1e-5, 10, 20)])


@pytest.mark.slow
def test_recipe_checkpoint_acts_with_the_average_and_ensembles(recipe_runs):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ckpt = recipe_runs["A"] / "checkpoints" / "last" / "pretrained_model"
    policy = DenseJumpFlowPolicy.from_pretrained(ckpt)
    cfg = policy.config
    assert (cfg.chunk_size, cfg.n_action_steps, cfg.temporal_ensemble_coeff, cfg.ema_decay) == (4, 1, 0.01, 0.9)
    assert not policy.training and int(policy.ema_step) == 20
    data = LeRobotDataset("local/djfm_tiny", root=recipe_runs["root"])
    chunks = []
    real_predict = policy.predict_action_chunk
    policy.predict_action_chunk = lambda batch, noise=None, **kw: chunks.append(real_predict(batch, noise=noise)) or chunks[-1]
    policy.reset()
    actions = []
    torch.manual_seed(0)
    for i in range(6):
        obs = policy.preprocessor({"observation.state": data[i]["observation.state"]})
        actions.append(policy.select_action(obs))  # normalised space: compare with the chunks as predicted
    assert len(chunks) == 6 and all(c.shape == (1, 4, ACT) for c in chunks)
    for t in range(6):
        torch.testing.assert_close(actions[t].double(), offline_ensemble(chunks, t, 0.01), atol=1e-5, rtol=1e-5)
    unnormalised = policy.postprocessor(actions[-1])
    assert unnormalised.shape == (1, ACT) and torch.isfinite(unnormalised).all()
    policy.reset()
    assert policy._temporal_ensembler.ensembled_actions is None  # a new episode starts a new ensemble


# --- the sampler's noise scale (djfm only: an inference choice) -------------------------------------
@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf"), True, "0"])
def test_invalid_noise_scale_is_refused_naming_the_value(value):
    with pytest.raises(ValueError, match=rf"noise_scale must be a finite number >= 0, got {value!r}"):
        make_config(noise_scale=value)


@pytest.mark.parametrize("field, paper", [("noise_scale", 1.0), ("warm_start_t", 0.0)])
def test_inference_field_default_is_the_papers_and_old_checkpoints_load_with_it(tmp_path, field, paper):
    import json

    assert getattr(DenseJumpFlowConfig(), field) == paper
    policy = perturbed(make_policy())
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved[field] == paper
    del saved[field]
    (tmp_path / "config.json").write_text(json.dumps(saved))
    assert getattr(DenseJumpFlowPolicy.from_pretrained(tmp_path, load_processors=False).config, field) == paper


@pytest.mark.parametrize("scale", [0.0, 0.3, 2.0])
def test_noise_scale_starts_the_sampler_from_the_scaled_noise(scale):
    scaled = perturbed(make_policy(noise_scale=scale)).eval()
    plain = perturbed(make_policy()).eval()
    assert all(torch.equal(a, b) for a, b in zip(scaled.state_dict().values(), plain.state_dict().values()))
    obs, noise = {"observation.state": torch.randn(4, STATE)}, torch.randn(4, ACT)
    got = scaled.predict_action_chunk(obs, noise=noise)
    torch.testing.assert_close(got, plain.predict_action_chunk(obs, noise=scale * noise), atol=0, rtol=0)
    if scale != 0.0:
        assert not torch.allclose(got, plain.predict_action_chunk(obs, noise=noise))


def test_noise_scale_zero_is_a_deterministic_policy_whatever_the_rng():
    policy = perturbed(make_policy(noise_scale=0.0, num_inference_steps=16)).eval()
    obs = {"observation.state": torch.randn(3, STATE)}
    torch.manual_seed(1)
    first = policy.select_action(obs)
    policy.reset()
    torch.manual_seed(2)
    second = policy.select_action(obs)
    assert torch.equal(first, second)
    zeros = policy.predict_action_chunk(obs, noise=torch.zeros(3, ACT))
    assert torch.equal(first, zeros[:, 0])
    policy.config.noise_scale = 1.0  # the same weights, sampling again: the RNG matters
    torch.manual_seed(1)
    assert not torch.allclose(policy.select_action(obs), first)


# --- the warm start (djfm only: an inference choice) ------------------------------------------------
@pytest.mark.parametrize("value", [-0.1, 1.0, float("nan"), True])
def test_invalid_warm_start_t_is_refused_naming_the_value(value):
    with pytest.raises(ValueError, match=r"warm_start_t must lie in \[0, 1\) .*got " + repr(value)):
        make_config(warm_start_t=value)


def test_without_warm_start_a_prediction_does_not_depend_on_the_last_one():
    policy = perturbed(make_policy(num_inference_steps=2)).eval()
    obs, noise = {"observation.state": torch.randn(4, STATE)}, torch.randn(4, ACT)
    first = policy.predict_action_chunk(obs, noise=noise)
    policy.predict_action_chunk({"observation.state": torch.randn(4, STATE)}, noise=torch.randn(4, ACT))
    assert torch.equal(policy.predict_action_chunk(obs, noise=noise), first)


@pytest.mark.parametrize("solver, n", [("euler", 1), ("euler", 4), ("dense_jump", 3)])
def test_warm_start_begins_at_t_s_toward_the_last_action_with_n_evaluations(solver, n):
    warm = perturbed(make_policy(solver=solver, num_inference_steps=n, warm_start_t=0.4)).eval()
    cold = perturbed(make_policy(solver=solver, num_inference_steps=n)).eval()
    g = torch.Generator().manual_seed(3)
    obs = [{"observation.state": torch.randn(4, STATE, generator=g)} for _ in range(3)]
    noise = [torch.randn(4, ACT, generator=g) for _ in range(3)]
    first = warm.predict_action_chunk(obs[0], noise=noise[0])
    assert torch.equal(first, cold.predict_action_chunk(obs[0], noise=noise[0]))  # nothing to start from yet
    calls = []
    warm.model.velocity_mlp.register_forward_hook(lambda *a: calls.append(1))
    second = warm.predict_action_chunk(obs[1], noise=noise[1])
    assert len(calls) == n
    # the reference: Euler from 0.6 noise + 0.4 last action over the solver's grid mapped onto [0.4, 1]
    feature = cold.model.encode_obs(obs[1]["observation.state"])
    grid = [0.4 + 0.6 * t for t in make_time_grid(solver, n, 0.5)[:-1]] + [1.0]
    with torch.no_grad():
        expected = euler_integrate(
            lambda a, t: cold.model.velocity(a, t, feature), 0.6 * noise[1] + 0.4 * first[:, 0], grid
        )
    torch.testing.assert_close(second[:, 0], expected, **TOL)
    assert not torch.allclose(second, cold.predict_action_chunk(obs[1], noise=noise[1]))
    warm.reset()  # a new episode: the first prediction starts cold again
    torch.testing.assert_close(
        warm.predict_action_chunk(obs[2], noise=noise[2]), cold.predict_action_chunk(obs[2], noise=noise[2]), **TOL
    )


def test_warm_start_of_a_chunk_is_the_last_chunk_moved_on_by_the_executed_steps():
    policy = perturbed(make_policy(chunk_size=4, n_action_steps=3, warm_start_t=0.5, noise_scale=0.0)).eval()
    obs = {"observation.state": torch.randn(2, STATE)}
    starts, chunks = [], []
    integrate, predict = policy.model.integrate, policy.predict_action_chunk
    policy.model.integrate = lambda start, *a, **k: starts.append(start) or integrate(start, *a, **k)
    policy.predict_action_chunk = lambda batch, noise=None: chunks.append(predict(batch, noise)) or chunks[-1]
    executed = [policy.select_action(obs) for _ in range(4)]  # 3 actions of the first chunk, then a new chunk
    assert len(starts) == 2 and torch.equal(starts[0], torch.zeros(2, 4 * ACT))  # noise_scale 0: the origin
    assert torch.equal(torch.stack(executed[:3], 1), chunks[0][:, :3])
    # 3 steps on, the first chunk has only its 4th action left: the guess is that action, 4 times
    guess = chunks[0][:, 3:].expand(-1, 4, -1)
    torch.testing.assert_close(starts[1], 0.5 * guess.reshape(2, 4 * ACT), atol=0, rtol=0)


def test_warm_start_with_another_batch_size_without_reset_is_a_clear_error():
    policy = perturbed(make_policy(warm_start_t=0.5)).eval()
    policy.select_action({"observation.state": torch.randn(4, STATE)})
    with pytest.raises(ValueError, match=r"for a batch of 4, but this batch has 2: call policy.reset\(\)"):
        policy.select_action({"observation.state": torch.randn(2, STATE)})
    policy.reset()
    assert policy.select_action({"observation.state": torch.randn(2, STATE)}).shape == (2, ACT)
