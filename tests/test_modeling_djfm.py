import json

import pytest
import torch
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.factory import make_pre_post_processors

from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy, make_djfm_pre_post_processors

STATE, ACT = 5, 3


def make_config(**kwargs) -> DenseJumpFlowConfig:
    cfg = DenseJumpFlowConfig(device="cpu", **kwargs)
    cfg.input_features = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(STATE,))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(ACT,))}
    return cfg


def stats():
    g = torch.Generator().manual_seed(1)
    return {
        "observation.state": {"mean": torch.randn(STATE, generator=g), "std": torch.rand(STATE, generator=g) + 0.5},
        "action": {"mean": torch.randn(ACT, generator=g), "std": torch.rand(ACT, generator=g) + 0.5},
    }


def obs(batch=2, seed=0):
    return {"observation.state": torch.randn(batch, STATE, generator=torch.Generator().manual_seed(seed))}


class CountingVelocity(torch.nn.Module):
    """Wraps the velocity MLP to count calls (the policy must spend exactly N evaluations)."""

    def __init__(self, inner):
        super().__init__()
        self.inner, self.calls = inner, 0

    def forward(self, x):
        self.calls += 1
        return self.inner(x)


@pytest.mark.parametrize("solver", ["euler", "dense_jump"])
@pytest.mark.parametrize("n", [1, 2, 4, 16])
def test_n_velocity_evaluations_and_one_obs_encoding(solver, n):
    policy = DenseJumpFlowPolicy(make_config(solver=solver, num_inference_steps=n))
    policy.model.velocity_mlp = CountingVelocity(policy.model.velocity_mlp)
    policy.model.obs_encoder = CountingVelocity(policy.model.obs_encoder)
    actions = policy.predict_action_chunk(obs(batch=4))
    assert actions.shape == (4, 1, ACT)
    assert policy.model.velocity_mlp.calls == n
    assert policy.model.obs_encoder.calls == 1


def test_select_action_seeded_is_reproducible():
    policy = DenseJumpFlowPolicy(make_config())
    torch.manual_seed(7)
    a = policy.select_action(obs())
    torch.manual_seed(7)
    b = policy.select_action(obs())
    torch.manual_seed(8)
    c = policy.select_action(obs())
    assert a.shape == (2, ACT) and torch.equal(a, b) and not torch.equal(a, c)


def test_given_noise_is_integrated():
    policy = DenseJumpFlowPolicy(make_config(num_inference_steps=1))
    noise = torch.randn(2, 1, ACT)
    o = obs()
    # N = 1 is a single step 0 -> 1: a = noise + v(noise, 0, o).
    expected = noise[:, 0] + policy.model(noise[:, 0], torch.zeros(2), o["observation.state"])
    assert torch.allclose(policy.predict_action_chunk(o, noise=noise)[:, 0], expected, atol=1e-6)


def test_action_chunking_queue():
    policy = DenseJumpFlowPolicy(make_config(chunk_size=4, n_action_steps=3))
    calls = []
    original = policy.predict_action_chunk
    policy.predict_action_chunk = lambda batch, noise=None: calls.append(1) or original(batch, noise)
    torch.manual_seed(0)
    first = [policy.select_action(obs()) for _ in range(3)]
    assert len(calls) == 1
    policy.select_action(obs())
    assert len(calls) == 2
    torch.manual_seed(0)
    chunk = original(obs())
    assert torch.allclose(torch.stack(first, 1), chunk[:, :3])
    policy.reset()
    policy.select_action(obs())
    assert len(calls) == 3


def test_loss_ignores_padded_chunk_steps():
    # Steps past the episode end (action_is_pad) get no gradient; real steps do.
    policy = DenseJumpFlowPolicy(make_config(chunk_size=3, n_action_steps=1))
    outputs = []

    def keep_output(module, inputs, out):
        out.retain_grad()
        outputs.append(out)

    policy.model.velocity_mlp.register_forward_hook(keep_output)
    is_pad = torch.tensor([[False, False, True], [False, True, True]])
    batch = {**obs(batch=2), "action": torch.randn(2, 3, ACT), "action_is_pad": is_pad}
    loss, info = policy.forward(batch)
    loss.backward()
    grad = outputs[0].grad.reshape(2, 3, ACT)
    assert torch.isfinite(loss) and set(info) == {"loss"}
    assert torch.all(grad[is_pad] == 0) and torch.all(grad[~is_pad] != 0)
    # Each sample weighs equally, whatever its number of real steps.
    per_sample, _ = policy.forward(batch, reduction="none")
    assert per_sample.shape == (2,)


def test_forward_accepts_horizon1_without_delta_timestamps():
    policy = DenseJumpFlowPolicy(make_config())
    loss, info = policy.forward({**obs(batch=8), "action": torch.randn(8, ACT)})
    assert loss.ndim == 0 and info["loss"] == pytest.approx(loss.item())
    per_sample, _ = policy.forward({**obs(batch=8), "action": torch.randn(8, ACT)}, reduction="none")
    assert per_sample.shape == (8,)


DEFAULT_SOLVER = {"solver": "dense_jump", "num_inference_steps": 4}


@pytest.mark.parametrize(
    "kwargs, solvers",
    [
        ({"time_sampling": "uniform"}, [DEFAULT_SOLVER]),
        ({"time_sampling": "beta"}, [DEFAULT_SOLVER]),
        # an action-predicting network, also with one Euler step (its regression of the action)
        ({"time_sampling": "uniform", "prediction": "action"}, [DEFAULT_SOLVER, {"solver": "euler", "num_inference_steps": 1}]),
        ({"time_sampling": "uniform", "prediction": "residual"}, [DEFAULT_SOLVER, {"solver": "euler", "num_inference_steps": 1}]),
    ],
    ids=["uniform", "beta", "action", "residual"],
)
def test_learns_a_deterministic_map(kwargs, solvers):
    # Actions are a fixed function of the state: after a short training the sampled action must be
    # far closer to it than the untrained policy's (a real optimisation, not a shape check).
    torch.manual_seed(0)
    torch.set_num_threads(1)
    weights = torch.randn(ACT, STATE) / STATE**0.5
    policy = DenseJumpFlowPolicy(make_config(**kwargs, velocity_dims=(128, 128)))
    opt = torch.optim.AdamW(policy.get_optim_params(), lr=3e-3)

    def error(solver):
        policy.config.__dict__.update(solver)
        o = obs(batch=256, seed=99)
        return float((policy.predict_action_chunk(o)[:, 0] - torch.tanh(o["observation.state"] @ weights.T)).abs().mean())

    before = error(DEFAULT_SOLVER)
    policy.train()
    for _ in range(400):
        state = torch.randn(128, STATE)
        loss, _ = policy.forward({"observation.state": state, "action": torch.tanh(state @ weights.T)})
        opt.zero_grad()
        loss.backward()
        opt.step()
    for solver in solvers:
        after = error(solver)
        assert after < 0.25 * before and after < 0.15, (solver, before, after)


def save_with_processors(policy, directory):
    pre, post = make_djfm_pre_post_processors(policy.config, stats())
    policy.save_pretrained(directory)
    pre.save_pretrained(directory)
    post.save_pretrained(directory)
    return pre, post


def test_save_load_round_trip_gives_identical_actions(tmp_path):
    policy = DenseJumpFlowPolicy(make_config(time_embedding="sinusoidal", chunk_size=2, n_action_steps=2))
    pre, post = save_with_processors(policy, tmp_path)
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["type"] == "djfm" and config["time_embedding"] == "sinusoidal"

    loaded = DenseJumpFlowPolicy.from_pretrained(tmp_path)
    cfg = PreTrainedConfig.from_pretrained(tmp_path)
    pre2, post2 = make_pre_post_processors(cfg, pretrained_path=str(tmp_path))
    for key, value in policy.state_dict().items():
        assert torch.equal(value, loaded.state_dict()[key]), key

    raw = obs(batch=3)
    torch.manual_seed(11)
    a = post(policy.select_action(pre(dict(raw))))
    torch.manual_seed(11)
    b = post2(loaded.select_action(pre2(dict(raw))))
    assert torch.equal(a, b)
    # The processors really normalise: the loaded ones carry the same stats.
    assert torch.allclose(pre2(dict(raw))["observation.state"], (raw["observation.state"] - stats()["observation.state"]["mean"]) / stats()["observation.state"]["std"], atol=1e-5)


def test_eval_time_solver_override(tmp_path):
    save_with_processors(DenseJumpFlowPolicy(make_config()), tmp_path)
    cfg = PreTrainedConfig.from_pretrained(tmp_path, cli_overrides=["--solver=euler", "--num_inference_steps=16"])
    assert (cfg.solver, cfg.num_inference_steps, cfg.variant) == ("euler", 16, "FM-beta")
    policy = DenseJumpFlowPolicy.from_pretrained(tmp_path, config=cfg)
    policy.model.velocity_mlp = CountingVelocity(policy.model.velocity_mlp)
    policy.select_action(obs())
    assert policy.model.velocity_mlp.calls == 16
    with pytest.raises(Exception) as err:  # draccus wraps our ValueError; both show in the traceback
        PreTrainedConfig.from_pretrained(tmp_path, cli_overrides=["--num_inference_steps=0"])
    assert "num_inference_steps must be an integer >= 1" in str(err.value.__cause__)


def test_mismatched_config_is_a_clear_error(tmp_path):
    save_with_processors(DenseJumpFlowPolicy(make_config()), tmp_path)
    config = json.loads((tmp_path / "config.json").read_text())
    config["velocity_dims"] = [64, 64]
    (tmp_path / "config.json").write_text(json.dumps(config))
    with pytest.raises(ValueError, match=r"(?s)weights in .* do not match its djfm config.*size mismatch for model.velocity_mlp.0.weight"):
        DenseJumpFlowPolicy.from_pretrained(tmp_path)


def test_truncated_weights_are_a_clear_error(tmp_path):
    save_with_processors(DenseJumpFlowPolicy(make_config()), tmp_path)
    weights = tmp_path / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:1000])
    with pytest.raises(ValueError, match="model.safetensors in .* is truncated or corrupted"):
        DenseJumpFlowPolicy.from_pretrained(tmp_path)


def test_corrupted_config_is_a_clear_error(tmp_path):
    save_with_processors(DenseJumpFlowPolicy(make_config()), tmp_path)
    config = tmp_path / "config.json"
    config.write_text(config.read_text()[:-40])
    with pytest.raises(ValueError, match="config.json in .* is not valid JSON"):
        DenseJumpFlowPolicy.from_pretrained(tmp_path)
