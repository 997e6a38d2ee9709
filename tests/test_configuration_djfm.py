import draccus
import pytest
from lerobot.configs.policies import PreTrainedConfig
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.optim.optimizers import AdamWConfig

from lerobot_djfm import DenseJumpFlowConfig


def test_defaults_are_the_papers_fm_djbeta():
    cfg = DenseJumpFlowConfig()
    assert cfg.type == "djfm"
    assert cfg.obs_encoder_dims == (128, 128) and cfg.velocity_dims == (256, 256)
    assert (cfg.time_sampling, cfg.beta_alpha) == ("beta", 0.2)
    assert (cfg.solver, cfg.jump_t, cfg.num_inference_steps) == ("dense_jump", 0.5, 4)
    assert (cfg.chunk_size, cfg.n_action_steps) == (1, 1)
    assert cfg.push_to_hub is False
    assert cfg.variant == "FM-DJbeta"
    assert cfg.normalization_mapping == {
        "STATE": NormalizationMode.MEAN_STD,
        "ENV": NormalizationMode.MEAN_STD,
        "ACTION": NormalizationMode.MEAN_STD,
    }
    opt = cfg.get_optimizer_preset()
    assert isinstance(opt, AdamWConfig) and opt.lr == 1e-4
    assert cfg.get_scheduler_preset() is None
    assert cfg.action_delta_indices is None and cfg.observation_delta_indices is None


@pytest.mark.parametrize(
    "sampling, solver, name",
    [("uniform", "euler", "FM"), ("beta", "euler", "FM-beta"), ("uniform", "dense_jump", "FM-DJ"), ("beta", "dense_jump", "FM-DJbeta")],
)
def test_variant_names(sampling, solver, name):
    assert DenseJumpFlowConfig(time_sampling=sampling, solver=solver).variant == name


def test_chunking_delta_indices():
    cfg = DenseJumpFlowConfig(chunk_size=8, n_action_steps=4)
    assert cfg.action_delta_indices == list(range(8))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"jump_t": 1.0}, r"jump_t must lie in the open interval \(0, 1\).*got 1.0"),
        ({"jump_t": 0}, r"jump_t must lie in the open interval"),
        ({"num_inference_steps": 0}, r"num_inference_steps must be an integer >= 1.*got 0"),
        ({"beta_alpha": 0.0}, r"beta_alpha must be a finite number > 0.*got 0.0"),
        ({"time_sampling": "logitnormal"}, r"unknown time_sampling 'logitnormal'; valid: uniform, beta"),
        ({"solver": "heun"}, r"unknown solver 'heun'; valid: euler, dense_jump"),
        ({"activation": "swish"}, r"unknown activation 'swish'; valid: relu, gelu, silu, mish, tanh"),
        ({"time_embedding": "fourier"}, r"unknown time_embedding 'fourier'; valid: scalar, sinusoidal"),
        ({"time_embedding_dim": 7}, r"time_embedding_dim must be an even integer >= 2, got 7"),
        ({"obs_encoder_dims": ()}, r"obs_encoder_dims must be a non-empty list"),
        ({"velocity_dims": (256, 0)}, r"velocity_dims must be a non-empty list of positive layer widths.*\[256, 0\]"),
        ({"chunk_size": 0}, r"chunk_size must be an integer >= 1, got 0"),
        ({"chunk_size": 2, "n_action_steps": 3}, r"n_action_steps \(3\) cannot exceed chunk_size \(2\)"),
        ({"n_obs_steps": 2}, r"n_obs_steps must be 1, got 2"),
        ({"optimizer_lr": -1e-4}, r"optimizer_lr must be a finite number > 0, got -0.0001"),
        ({"optimizer_weight_decay": -1.0}, r"optimizer_weight_decay must be a finite number >= 0"),
        ({"optimizer_betas": (0.9, 1.0)}, r"optimizer_betas must be two numbers in \[0, 1\)"),
        ({"optimizer_betas": (False, 0.9)}, r"optimizer_betas must be two numbers in \[0, 1\), got \[False, 0.9\]"),
        ({"beta_alpha": float("inf")}, r"beta_alpha must be a finite number > 0.*got inf"),
        ({"beta_alpha": float("nan")}, r"beta_alpha must be a finite number > 0.*got nan"),
        ({"jump_t": True}, r"jump_t must lie in the open interval \(0, 1\).*got True"),
        ({"num_inference_steps": 2.0}, r"num_inference_steps must be an integer >= 1.*got 2.0"),
        ({"ensemble_size": True}, r"ensemble_size must be an integer >= 1.*got True"),
    ],
)
def test_invalid_values_are_refused_with_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DenseJumpFlowConfig(**kwargs)


def test_cli_parsing_goes_through_the_same_validation():
    cfg = draccus.parse(DenseJumpFlowConfig, args=["--solver=euler", "--num_inference_steps=16", "--velocity_dims=[64,64]"])
    assert (cfg.solver, cfg.num_inference_steps, cfg.velocity_dims) == ("euler", 16, (64, 64))
    with pytest.raises(Exception) as err:  # draccus wraps the ValueError; the CLI shows both
        draccus.parse(DenseJumpFlowConfig, args=["--solver=rk4"])
    assert "unknown solver 'rk4'; valid: euler, dense_jump" in str(err.value.__cause__)


def _features(cfg, inputs, action_shape=(3,)):
    cfg.input_features = inputs
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=action_shape)}
    return cfg


def test_validate_features():
    state = PolicyFeature(type=FeatureType.STATE, shape=(5,))
    env = PolicyFeature(type=FeatureType.ENV, shape=(2,))
    cfg = _features(DenseJumpFlowConfig(), {"observation.state": state, "observation.environment_state": env})
    cfg.validate_features()
    assert cfg.state_keys == ["observation.state", "observation.environment_state"] and cfg.state_dim == 7
    image = PolicyFeature(type=FeatureType.VISUAL, shape=(3, 8, 8))
    with pytest.raises(ValueError, match=r"state-only.*observation.image"):
        _features(DenseJumpFlowConfig(), {"observation.state": state, "observation.image": image}).validate_features()
    with pytest.raises(ValueError, match="needs an 'observation.state' or 'observation.environment_state'"):
        _features(DenseJumpFlowConfig(), {}).validate_features()
    with pytest.raises(ValueError, match=r"'action' must be 1-D, got shape \(2, 3\)"):
        _features(DenseJumpFlowConfig(), {"observation.state": state}, (2, 3)).validate_features()


def test_registered_with_lerobot():
    assert PreTrainedConfig.get_choice_class("djfm") is DenseJumpFlowConfig
