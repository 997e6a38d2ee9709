"""Shortcut self-consistency (`shortcut_fraction`): the step grid, the two-half-step target, the
step-conditioned network's solver, the loss, checkpoints, and that it learns what it is for."""

from __future__ import annotations

import json

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from helpers import perturbed, solver_case
from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy
from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.shortcut import (
    check_shortcut,
    half_step_condition,
    shortcut_levels,
    shortcut_rows,
    shortcut_target,
    shortcut_times,
)
from lerobot_djfm.flow.time_grids import make_time_grid

STATE, ACT = 5, 3


def make_policy(state_dim=STATE, action_dim=ACT, **kwargs) -> DenseJumpFlowPolicy:
    cfg = DenseJumpFlowConfig(device="cpu", **kwargs)
    cfg.input_features = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(state_dim,))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(action_dim,))}
    return DenseJumpFlowPolicy(cfg)


# --- the pure math ------------------------------------------------------------------------------
def test_levels_rows_and_half_steps_exact():
    assert shortcut_levels(8) == [0.125, 0.25, 0.5, 1.0]
    assert shortcut_levels(2) == [0.5, 1.0]
    assert shortcut_rows(128, 0.25) == 32 and shortcut_rows(10, 0.25) == 2 and shortcut_rows(7, 0.0) == 0
    steps = torch.tensor([0.125, 0.25, 0.5, 1.0])
    # the finest level's half steps query the instantaneous field (0), the others D / 2
    assert torch.equal(half_step_condition(steps, 8), torch.tensor([0.0, 0.125, 0.25, 0.5]))


def test_times_are_multiples_of_their_step_and_cover_every_level():
    u = torch.rand(20000, 2, generator=torch.Generator().manual_seed(0))
    u[0] = torch.tensor([0.0, 0.0])
    u[1] = torch.tensor([1.0 - 2**-24, 1.0 - 2**-24])  # the largest float32 below 1
    t, step = shortcut_times(u, 16)
    assert set(step.tolist()) == set(shortcut_levels(16))
    assert torch.equal(t / step, (t / step).round())  # on the step's grid
    assert (t >= 0).all() and (t + step <= 1).all()
    assert t[0] == 0 and step[0] == 1 / 16 and step[1] == 1 and t[1] == 0
    # every grid point of the finest level is drawn
    assert set((t[step == 1 / 16] * 16).round().long().tolist()) == set(range(16))


def test_exact_level_and_time_from_the_uniforms():
    # 4 levels for M = 8: u0 in [0.5, 0.75) is level 2 (D = 1/2); u1 = 0.6 -> t = 0.5
    t, step = shortcut_times(torch.tensor([[0.6, 0.6], [0.1, 0.99]]), 8)
    assert step.tolist() == [0.5, 0.125] and t.tolist() == [0.5, 0.875]


def test_one_step_with_the_target_lands_where_two_half_steps_do():
    # v(x, t, d) = x: two Euler half steps of size D/2 take x to x (1 + D/2)^2
    x = torch.tensor([[1.0, -2.0], [0.5, 3.0]])
    t = torch.tensor([0.0, 0.5])
    step = torch.tensor([1.0, 0.5])
    target = shortcut_target(lambda a, tt, d: a, x, t, step, 64)
    torch.testing.assert_close(x + step[:, None] * target, x * (1 + step[:, None] / 2) ** 2)


def test_the_target_queries_each_half_step_at_its_time_and_condition():
    calls = []

    def field(a, tt, d):
        calls.append((tt.clone(), d.clone()))
        return tt[:, None] + 10 * d[:, None] + torch.zeros_like(a)

    x, t, step = torch.zeros(2, 1), torch.tensor([0.0, 0.25]), torch.tensor([0.5, 0.25])
    target = shortcut_target(field, x, t, step, 4)  # finest level 1/4: its half steps query d = 0
    assert torch.equal(calls[0][0], t) and torch.equal(calls[1][0], t + step / 2)
    assert torch.equal(calls[0][1], torch.tensor([0.25, 0.0]))
    torch.testing.assert_close(target[:, 0], torch.tensor([(0 + 2.5 + 0.25 + 2.5) / 2, (0.25 + 0.375) / 2]))


@pytest.mark.parametrize(
    ("fraction", "max_steps", "match"),
    [
        (1.0, 64, "shortcut_fraction must lie in \\[0, 1\\).*got 1.0"),
        (-0.1, 64, "shortcut_fraction.*got -0.1"),
        (True, 64, "shortcut_fraction.*got True"),
        (0.25, 48, "shortcut_max_steps must be a power of two.*got 48"),
        (0.25, 1, "shortcut_max_steps.*got 1"),
        (0.25, 64.0, "shortcut_max_steps.*got 64.0"),
    ],
)
def test_bad_settings_are_named(fraction, max_steps, match):
    with pytest.raises(ValueError, match=match):
        check_shortcut(fraction, max_steps)
    with pytest.raises(ValueError, match=match):
        DenseJumpFlowConfig(shortcut_fraction=fraction, shortcut_max_steps=max_steps)


@pytest.mark.parametrize("kwargs", [{"prediction": "action"}, {"prediction": "residual"}, {"loss_space": "action"}])
def test_shortcut_needs_the_velocity_prediction_and_loss(kwargs):
    with pytest.raises(ValueError, match="shortcut_fraction > 0 needs prediction='velocity'"):
        DenseJumpFlowConfig(shortcut_fraction=0.25, **kwargs)


# --- the network and the policy -----------------------------------------------------------------
def test_the_default_is_the_paper_and_adds_no_input():
    cfg = DenseJumpFlowConfig()
    assert cfg.shortcut_fraction == 0.0 and cfg.shortcut_max_steps == 64
    plain, shortcut = make_policy(), make_policy(shortcut_fraction=0.25)
    width = plain.model.velocity_mlp[0].in_features
    assert not plain.model.step_conditioned and shortcut.model.step_conditioned
    assert shortcut.model.velocity_mlp[0].in_features == width + 1


@pytest.mark.parametrize("solver", ["euler", "dense_jump"])
@pytest.mark.parametrize("n", [1, 2, 4, 16])
@pytest.mark.parametrize("time_embedding", ["scalar", "sinusoidal"])
def test_fused_loop_matches_the_reference_with_each_steps_size(solver, n, time_embedding):
    model = perturbed(make_policy(shortcut_fraction=0.25, layer_norm=True, time_embedding=time_embedding)).model
    feature, noise, grid = solver_case(model, solver, n, STATE, ACT)
    with torch.no_grad():
        fused = model.integrate(noise, feature, grid)
        reference = euler_integrate(lambda a, t, d: model.velocity(a, t, feature, d), noise, grid, with_step=True)
        torch.testing.assert_close(fused, reference, rtol=1e-5, atol=1e-5)
        # the step size matters: integrating the instantaneous field instead gives another action
        instantaneous = euler_integrate(lambda a, t: model.velocity(a, t, feature), noise, grid)
        assert not torch.allclose(fused, instantaneous, atol=1e-3)
        # one step of size 1 is the network at (noise, 0, d = 1)
        if n == 1:
            torch.testing.assert_close(fused, noise + model.velocity(noise, torch.zeros(6), feature, torch.ones(6)))


@pytest.mark.parametrize("ensemble_size", [1, 2])
def test_the_solver_can_query_the_instantaneous_field_instead(ensemble_size):
    policy = perturbed(make_policy(shortcut_fraction=0.25, solver="euler", num_inference_steps=4, ensemble_size=ensemble_size))
    state, noise = {"observation.state": torch.randn(3, STATE)}, torch.randn(3, 1, ACT)
    sized = policy.predict_action_chunk(state, noise=noise)
    policy.config.shortcut_solver = False
    instantaneous = policy.predict_action_chunk(state, noise=noise)
    grid = make_time_grid("euler", 4)
    members = policy.model.members if ensemble_size > 1 else [policy.model]
    with torch.no_grad():
        expected = torch.stack([
            euler_integrate(lambda a, t, m=m, f=m.encode_obs(state["observation.state"]): m.velocity(a, t, f), noise[:, 0], grid)
            for m in members
        ]).mean(0)
    torch.testing.assert_close(instantaneous[:, 0], expected, rtol=1e-5, atol=1e-5)
    assert not torch.allclose(sized, instantaneous, atol=1e-3)
    with pytest.raises(ValueError, match="shortcut_solver must be true or false, got 'no'"):
        DenseJumpFlowConfig(shortcut_solver="no")


@pytest.mark.parametrize("ensemble_size", [1, 2])
def test_the_loss_is_flow_matching_rows_then_consistency_rows(ensemble_size):
    policy = perturbed(
        make_policy(time_sampling="uniform", shortcut_fraction=0.25, shortcut_max_steps=8, ensemble_size=ensemble_size)
    )
    policy.train()
    state, a1 = torch.randn(8, STATE), torch.randn(8, ACT)
    torch.manual_seed(3)
    loss, _ = policy.forward({"observation.state": state, "action": a1})
    torch.manual_seed(3)
    a0, t, _, _, uniforms = policy._training_draws(a1)
    assert uniforms.shape == (*t.shape, 2)
    t_sc, step_sc = shortcut_times(uniforms[..., -2:, :], 8)  # round(8 x 0.25) = 2 rows
    t = torch.cat([t[..., :6], t_sc], -1)
    step = torch.cat([torch.zeros_like(t[..., :6]), step_sc], -1)
    a_t = (1 - t[..., None]) * a0 + t[..., None] * a1
    net = policy.model
    with torch.no_grad():
        out = net(a_t, t, state, step)
        target = shortcut_target(lambda x, tt, d: net(x, tt, state[-2:], d), a_t[..., -2:, :], t_sc, step_sc, 8)
    expected = torch.cat([(out[..., :6, :] - (a1 - a0)[..., :6, :]) ** 2, (out[..., -2:, :] - target) ** 2], -2)
    torch.testing.assert_close(loss, expected.mean())


def test_a_saved_shortcut_policy_loads_and_acts_alike(tmp_path):
    policy = perturbed(make_policy(shortcut_fraction=0.25, shortcut_max_steps=32, solver="euler"))
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved["shortcut_fraction"] == 0.25 and saved["shortcut_max_steps"] == 32
    loaded = DenseJumpFlowPolicy.from_pretrained(tmp_path, load_processors=False)
    assert loaded.model.step_conditioned
    state, noise = {"observation.state": torch.randn(3, STATE)}, torch.randn(3, 1, ACT)
    for n in (1, 2, 16):
        policy.config.num_inference_steps = loaded.config.num_inference_steps = n
        assert torch.equal(policy.predict_action_chunk(state, noise=noise), loaded.predict_action_chunk(state, noise=noise))


def test_a_checkpoint_saved_before_these_fields_loads_without_the_step_input(tmp_path):
    policy = perturbed(make_policy())
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    (tmp_path / "config.json").write_text(json.dumps({k: v for k, v in saved.items() if not k.startswith("shortcut_")}))
    loaded = DenseJumpFlowPolicy.from_pretrained(tmp_path, load_processors=False)
    assert loaded.config.shortcut_fraction == 0.0 and not loaded.model.step_conditioned
    state, noise = {"observation.state": torch.randn(2, STATE)}, torch.randn(2, 1, ACT)
    assert torch.equal(loaded.predict_action_chunk(state, noise=noise), policy.predict_action_chunk(state, noise=noise))


# --- what it is for: one step lands where the ODE does --------------------------------------------
def _train_on_two_modes(shortcut_fraction: float) -> DenseJumpFlowPolicy:
    """Actions +1 or -1 with equal odds, whatever the state: the ODE from noise x0 ends near
    sign(x0), while one instantaneous step from x0 ends at the mean, 0."""
    torch.manual_seed(0)
    policy = make_policy(
        state_dim=1, action_dim=1, time_sampling="uniform", solver="euler", shortcut_fraction=shortcut_fraction,
        shortcut_max_steps=16, obs_encoder_dims=(16,), velocity_dims=(64, 64),
    )
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    policy.train()
    g = torch.Generator().manual_seed(1)
    for _ in range(1500):
        a1 = torch.randint(0, 2, (256, 1), generator=g).float() * 2 - 1
        loss, _ = policy.forward({"observation.state": torch.zeros(256, 1), "action": a1})
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return policy.eval()


def test_training_makes_one_step_land_on_the_modes_where_plain_flow_matching_lands_between():
    noise = torch.linspace(-2, 2, 41)[:, None, None]
    noise = noise[noise.abs().flatten() > 0.3]  # away from the ridge between the modes
    state = {"observation.state": torch.zeros(len(noise), 1)}
    results = {}
    for fraction in (0.0, 0.25):
        policy = _train_on_two_modes(fraction)
        for n in (1, 16):
            policy.config.num_inference_steps = n
            results[fraction, n] = policy.predict_action_chunk(state, noise=noise).flatten()
    # plain flow matching: 16 steps reach the modes, one step stays near their mean
    assert results[0.0, 16].abs().mean() > 0.8 and results[0.0, 1].abs().mean() < 0.5
    # shortcut: one step lands near where its own 16 steps do, on the modes, on the noise's side
    assert results[0.25, 1].abs().mean() > 0.8
    assert (results[0.25, 1] - results[0.25, 16]).abs().mean() < 0.2
    assert torch.equal(torch.sign(results[0.25, 1]), torch.sign(noise.flatten()))


def test_the_model_card_says_how_it_was_trained_and_is_queried():
    from lerobot_djfm.hub import make_model_card

    cfg = make_policy(shortcut_fraction=0.25, shortcut_max_steps=32).config
    assert "| shortcut | 0.25 of each batch" in make_model_card(cfg).content
    assert "steps down to 1/32); the solver queries each step's size |" in make_model_card(cfg).content
    cfg.shortcut_solver = False
    assert "the solver queries step size 0 (the instantaneous field) |" in make_model_card(cfg).content
    assert "| shortcut |" not in make_model_card(make_policy().config).content


def test_shortcut_draws_are_step_keyed_and_leave_the_flow_draws_alone():
    """Under lerobot-train (after update()) a resumed run draws what the uninterrupted one did, and
    the noise and times a0, t are those of the same policy without the shortcut (drawn last)."""
    state, a1 = torch.randn(8, STATE), torch.randn(8, ACT)
    draws = {}
    for fraction in (0.0, 0.25):
        policy = make_policy(time_sampling="uniform", shortcut_fraction=fraction)
        policy.train()
        for _ in range(2):
            policy.update()
        torch.manual_seed(0)
        first = policy._training_draws(a1, state)
        torch.manual_seed(0)
        torch.rand(5)  # other code took numbers from the global RNG
        policy._forwards_in_step = 0
        again = policy._training_draws(a1, state)
        assert all(x is y is None or torch.equal(x, y) for x, y in zip(first, again, strict=True))
        draws[fraction] = first
        policy.update()
        policy._forwards_in_step = 0
        assert not torch.equal(policy._training_draws(a1, state)[1], first[1])  # the next step draws anew
    assert torch.equal(draws[0.0][0], draws[0.25][0]) and torch.equal(draws[0.0][1], draws[0.25][1])
    assert draws[0.0][4] is None and draws[0.25][4].shape == (8, 2)
