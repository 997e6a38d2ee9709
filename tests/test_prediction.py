"""prediction="action": the network outputs the clean action a1, its velocity is (a1_hat - a_t) / (1 - t);
prediction="residual": it outputs h = v + a_t, its velocity is h - a_t."""

from __future__ import annotations

import json

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from helpers import perturbed, solver_case
from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy, make_djfm_pre_post_processors
from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.prediction import (
    LOSS_MIN_REMAINING_TIME,
    MIN_REMAINING_TIME,
    action_step_weights,
    lerp_weights,
    squared_error,
    training_target,
    velocity_from_action,
    velocity_from_output,
)
from lerobot_djfm.flow.time_grids import make_time_grid

STATE, ACT = 5, 3


def make_policy(**kwargs) -> DenseJumpFlowPolicy:
    cfg = DenseJumpFlowConfig(device="cpu", **kwargs)
    cfg.input_features = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(STATE,))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(ACT,))}
    return DenseJumpFlowPolicy(cfg)


def test_training_targets_exact():
    a0, a1, t = torch.tensor([[1.0, -2.0]]), torch.tensor([[0.5, 3.0]]), torch.tensor([0.5])
    assert torch.equal(training_target("velocity", a0, a1, t), torch.tensor([[-0.5, 5.0]]))
    assert torch.equal(training_target("action", a0, a1, t), a1)
    # residual: v + a_t with a_t = [0.75, 0.5]; (1 + t) a1 - t a0
    assert torch.equal(training_target("residual", a0, a1, t), torch.tensor([[0.25, 5.5]]))
    # at t = 0 the residual's target is the clean action, whatever the start noise
    assert torch.equal(training_target("residual", a0, a1, torch.zeros(1)), a1)
    with pytest.raises(ValueError, match="unknown prediction 'epsilon'; valid: velocity, action, residual"):
        training_target("epsilon", a0, a1, t)


def test_squared_error_in_either_space_exact():
    a0, a1 = torch.tensor([[0.0], [2.0], [1.0]]), torch.tensor([[1.0], [0.0], [3.0]])
    t = torch.tensor([0.0, 0.5, 0.99])
    a_t = (1 - t[:, None]) * a0 + t[:, None] * a1
    action = a1 + torch.tensor([[0.5], [1.0], [0.2]])  # a predicted action, off by these
    # as an action: the plain error; as a velocity: the implied velocity's error, (0.5/1)^2, (1/0.5)^2,
    # and at t = 0.99 the clip: 0.2^2 / 0.05^2
    torch.testing.assert_close(squared_error("action", "action", action, a0, a1, t), torch.tensor([[0.25], [1.0], [0.04]]))
    as_velocity = squared_error("action", "velocity", action, a0, a1, t)
    torch.testing.assert_close(as_velocity, torch.tensor([[0.25], [4.0], [0.04 / LOSS_MIN_REMAINING_TIME**2]]))
    implied = (action - a_t) / (1 - t[:, None])
    torch.testing.assert_close(as_velocity[:2], ((implied - (a1 - a0)) ** 2)[:2])
    assert torch.equal(squared_error("action", "velocity", a1, a0, a1, t), torch.zeros(3, 1))  # perfect: 0
    velocity = a1 - a0 + 1.0  # a predicted velocity, off by 1: as an action, off by (1 - t)
    assert torch.equal(squared_error("velocity", "velocity", velocity, a0, a1, t), torch.ones(3, 1))
    torch.testing.assert_close(squared_error("velocity", "action", velocity, a0, a1, t), ((1 - t) ** 2)[:, None])
    with pytest.raises(ValueError, match="unknown loss space 'noise'"):
        squared_error("action", "noise", action, a0, a1, t)
    # a residual off by 1 is a velocity off by 1: the velocity's error in its own space (None)
    residual = a1 - a0 + a_t + 1.0
    torch.testing.assert_close(squared_error("residual", None, residual, a0, a1, t), torch.ones(3, 1))
    torch.testing.assert_close(squared_error("residual", "velocity", residual, a0, a1, t), torch.ones(3, 1))
    torch.testing.assert_close(squared_error("residual", "action", residual, a0, a1, t), ((1 - t) ** 2)[:, None])
    assert torch.equal(squared_error("action", None, action, a0, a1, t), squared_error("action", "action", action, a0, a1, t))


def test_velocity_from_action_exact_and_finite_at_t_one():
    a_t = torch.tensor([[1.0, 1.0], [0.0, 2.0]])
    action = torch.tensor([[2.0, 0.0], [1.0, 2.0]])
    v = velocity_from_action(action, a_t, torch.tensor([0.5, 0.0]))
    assert torch.equal(v, torch.tensor([[2.0, -2.0], [1.0, 0.0]]))
    # on the straight path a_t = (1-t) a0 + t a1 the velocity of the true a1 is a1 - a0, at every t < 1
    a0, a1 = torch.randn(4, 3), torch.randn(4, 3)
    for t in (0.0, 0.3, 0.9):
        tt = torch.full((4,), t)
        torch.testing.assert_close(velocity_from_action(a1, (1 - t) * a0 + t * a1, tt), a1 - a0)
    at_one = velocity_from_action(torch.ones(1, 2), torch.zeros(1, 2), torch.ones(1))
    torch.testing.assert_close(at_one, torch.full((1, 2), 1.0 / MIN_REMAINING_TIME))


def test_velocity_from_output_exact():
    a_t, t = torch.tensor([[1.0, 1.0]]), torch.tensor([0.5])
    output = torch.tensor([[2.0, 0.0]])
    assert torch.equal(velocity_from_output("velocity", output, a_t, t), output)
    assert torch.equal(velocity_from_output("action", output, a_t, t), torch.tensor([[2.0, -2.0]]))
    assert torch.equal(velocity_from_output("residual", output, a_t, t), torch.tensor([[1.0, -1.0]]))


def test_lerp_weights_exact():
    grid = make_time_grid("dense_jump", 4, 0.5)  # [0, 1/6, 1/3, 1/2, 1]
    assert lerp_weights("velocity", grid) is None
    assert lerp_weights("action", grid) == action_step_weights(grid)
    assert lerp_weights("residual", grid) == pytest.approx([1 / 6, 1 / 6, 1 / 6, 0.5])
    assert lerp_weights("residual", [0.0, 1.0]) == [1.0]  # N = 1: x + (h - x) = h


def test_action_step_weights_exact():
    assert action_step_weights([0.0, 1.0]) == [1.0]
    assert action_step_weights([0.0, 0.5, 1.0]) == [0.5, 1.0]
    weights = action_step_weights(make_time_grid("dense_jump", 4, 0.5))  # [0, 1/6, 1/3, 1/2, 1]
    assert weights[-1] == 1.0
    assert weights[:3] == pytest.approx([1 / 6, 0.2, 0.25])
    for solver in ("euler", "dense_jump"):
        for n in (1, 2, 3, 7, 16, 64):
            assert action_step_weights(make_time_grid(solver, n, 0.5))[-1] == 1.0  # lands on the prediction


def test_config_default_is_the_papers_and_a_bad_value_is_named():
    cfg = DenseJumpFlowConfig()
    assert cfg.prediction == "velocity" and cfg.loss_space is None
    with pytest.raises(ValueError, match="unknown prediction 'x0'; valid: velocity, action, residual"):
        DenseJumpFlowConfig(prediction="x0")
    with pytest.raises(ValueError, match="unknown loss_space 'eps'; valid: velocity, action"):
        DenseJumpFlowConfig(loss_space="eps")


@pytest.mark.parametrize("solver", ["euler", "dense_jump"])
@pytest.mark.parametrize("n", [1, 2, 4, 16])
@pytest.mark.parametrize("prediction", ["action", "residual"])
def test_fused_loop_matches_the_reference(prediction, solver, n):
    model = perturbed(make_policy(prediction=prediction, layer_norm=True)).model
    feature, noise, grid = solver_case(model, solver, n, STATE, ACT)
    with torch.no_grad():
        fused = model.integrate(noise, feature, grid)
        reference = euler_integrate(lambda a, t: model.velocity(a, t, feature), noise, grid)
        torch.testing.assert_close(fused, reference, rtol=1e-5, atol=1e-5)
        if prediction == "action":
            # the last step returns the network's action at the last evaluation point (the fused
            # layers round differently from the concatenated input: equal to float precision)
            before_last = model.integrate(noise, feature, grid[:-1]) if n > 1 else noise
            last_t = torch.full((6,), grid[-2])
            torch.testing.assert_close(fused, model.output(before_last, last_t, feature), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("prediction", ["action", "residual"])
def test_one_step_from_zero_noise_is_the_networks_regression_of_the_action(prediction):
    policy = perturbed(make_policy(prediction=prediction, solver="euler", num_inference_steps=1, noise_scale=0.0))
    state = torch.randn(4, STATE)
    actions = policy.predict_action_chunk({"observation.state": state})[:, 0]
    model = policy.model
    with torch.no_grad():
        expected = model.output(torch.zeros(4, ACT), torch.zeros(4), model.encode_obs(state))
    assert torch.equal(actions, expected)


def replayed_draws(policy, state, a1, seed):
    """The training loss at `seed`, and the same draws (a0, t, a_t) and network output by hand."""
    torch.manual_seed(seed)
    loss, _ = policy.forward({"observation.state": state, "action": a1})
    torch.manual_seed(seed)
    a0, t, _, _, _ = policy._training_draws(a1)
    a_t = (1 - t[..., None]) * a0 + t[..., None] * a1
    return loss, a0, t, a_t, policy.model(a_t, t, state)


@pytest.mark.parametrize("ensemble_size", [1, 2])
def test_the_loss_regresses_the_output_onto_the_clean_action(ensemble_size):
    policy = perturbed(make_policy(prediction="action", time_sampling="uniform", ensemble_size=ensemble_size))
    policy.train()
    state, a1 = torch.randn(8, STATE), torch.randn(8, ACT)
    loss, a0, t, a_t, output = replayed_draws(policy, state, a1, seed=3)
    torch.testing.assert_close(loss, ((output - a1) ** 2).mean())
    velocity_loss = ((output - (a1 - a0)) ** 2).mean()
    assert not torch.allclose(loss, velocity_loss)
    # loss_space="velocity": the same draws and output, the error of the implied velocity
    policy.config.loss_space = "velocity"
    torch.manual_seed(3)
    loss_v, _ = policy.forward({"observation.state": state, "action": a1})
    remaining = (1 - t[..., None]).clamp_min(LOSS_MIN_REMAINING_TIME)
    expected = ((output - a1) ** 2 / remaining**2).mean(0) if ensemble_size > 1 else (output - a1) ** 2 / remaining**2
    torch.testing.assert_close(loss_v, expected.mean())


@pytest.mark.parametrize("ensemble_size", [1, 2])
def test_the_residual_loss_is_the_velocity_loss_of_its_velocity(ensemble_size):
    policy = perturbed(make_policy(prediction="residual", time_sampling="uniform", ensemble_size=ensemble_size))
    policy.train()
    state, a1 = torch.randn(8, STATE), torch.randn(8, ACT)
    loss, a0, t, a_t, output = replayed_draws(policy, state, a1, seed=5)
    torch.testing.assert_close(loss, ((output - a_t - (a1 - a0)) ** 2).mean())
    assert not torch.allclose(loss, ((output - (a1 - a0)) ** 2).mean())  # the output is not the velocity


def test_the_papers_velocity_loss_is_unchanged_by_a_loss_space_that_names_it():
    policy = perturbed(make_policy(time_sampling="uniform"))
    policy.train()
    batch = {"observation.state": torch.randn(8, STATE), "action": torch.randn(8, ACT)}
    losses = []
    for space in (None, "velocity"):
        policy.config.loss_space = space
        torch.manual_seed(4)
        losses.append(policy.forward(batch)[0])
    assert torch.equal(*losses)


@pytest.mark.parametrize("prediction", ["action", "residual"])
def test_a_saved_action_or_residual_predicting_policy_loads_and_acts_alike(tmp_path, prediction):
    policy = perturbed(make_policy(prediction=prediction))
    stats = {key: {"mean": torch.zeros(dim), "std": torch.ones(dim)} for key, dim in
             (("observation.state", STATE), ("action", ACT))}
    for processor in make_djfm_pre_post_processors(policy.config, stats):
        processor.save_pretrained(tmp_path)
    policy.save_pretrained(tmp_path)
    assert json.loads((tmp_path / "config.json").read_text())["prediction"] == prediction
    loaded = DenseJumpFlowPolicy.from_pretrained(tmp_path)
    assert loaded.config.prediction == prediction and loaded.model.prediction == prediction
    noise = torch.randn(3, 1, ACT)
    state = {"observation.state": torch.randn(3, STATE)}
    assert torch.equal(policy.predict_action_chunk(state, noise=noise), loaded.predict_action_chunk(state, noise=noise))


def test_a_checkpoint_saved_before_these_fields_loads_as_a_velocity_model(tmp_path):
    policy = perturbed(make_policy())
    policy.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved["prediction"] == "velocity" and saved["loss_space"] is None
    (tmp_path / "config.json").write_text(json.dumps({k: v for k, v in saved.items() if k not in ("prediction", "loss_space")}))
    loaded = DenseJumpFlowPolicy.from_pretrained(tmp_path, load_processors=False)
    assert loaded.config.prediction == "velocity" and loaded.model.prediction == "velocity"
    state, noise = {"observation.state": torch.randn(2, STATE)}, torch.randn(2, 1, ACT)
    assert torch.equal(loaded.predict_action_chunk(state, noise=noise), policy.predict_action_chunk(state, noise=noise))
