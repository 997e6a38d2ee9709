"""configs/: every shipped train config decodes into its policy config (strictly: an unknown or
misspelt key fails), the paper presets hold the paper's recipe, and each recipe preset differs
from its paper preset only in fields that exist."""

import json
from pathlib import Path

import draccus
import pytest
from lerobot.configs.policies import PreTrainedConfig

import lerobot_djfm  # noqa: F401 - registers djfm and djfm_ddpm

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.json"))
PAPER_RECIPE = {"ema_decay": None, "scheduler": "none", "dropout": 0.0, "layer_norm": False, "obs_noise_std": 0.0,
                "temporal_ensemble_coeff": None, "chunk_size": 1, "n_action_steps": 1, "optimizer_lr": 1e-4,
                "optimizer_weight_decay": 1e-2, "time_embedding": "scalar"}


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_config_decodes_into_its_policy_config(path):
    raw = json.loads(path.read_text())
    cfg = draccus.decode(PreTrainedConfig, raw["policy"])
    assert cfg.type == raw["policy"]["type"]
    for key, value in raw["policy"].items():
        if key != "type":
            got = getattr(cfg, key)
            assert (list(got) if isinstance(got, tuple) else got) == value, key


@pytest.mark.parametrize("path", [p for p in CONFIGS if "_recipe" not in p.name], ids=lambda p: p.name)
def test_paper_presets_hold_the_papers_recipe(path):
    cfg = draccus.decode(PreTrainedConfig, json.loads(path.read_text())["policy"])
    for key, value in PAPER_RECIPE.items():
        assert getattr(cfg, key) == value, f"{path.name}: {key}"
    if cfg.type == "djfm":  # the flow sampler starts from N(0, I) itself, with one network (djfm_ddpm has neither field)
        assert cfg.noise_scale == 1.0 and cfg.ensemble_size == 1, path.name
        assert cfg.prediction == "velocity" and cfg.loss_space is None, path.name  # the paper's velocity loss


def test_a_misspelt_field_is_refused():
    raw = json.loads(CONFIGS[0].read_text())["policy"]
    with pytest.raises(Exception, match="ema_decy"):
        draccus.decode(PreTrainedConfig, {**raw, "ema_decy": 0.999})
