"""End to end through LeRobot's own entry points: the plugin is found, trains, checkpoints, reloads."""

import json

import pytest
import torch
from safetensors.torch import load_file
from lerobot.configs.policies import PreTrainedConfig
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_pre_post_processors

from helpers import ACTION_DIM, make_tiny_dataset, run_cli
from lerobot_djfm import DenseJumpFlowPolicy

pytestmark = pytest.mark.slow


def test_lerobot_train_help_lists_djfm(tmp_path):
    out = run_cli(["lerobot-train", "--help"], tmp_path).stdout
    choices = out.split("--policy.type {", 1)[1].split("}", 1)[0].split(",")
    assert "djfm" in choices


def train(tmp_path, *extra):
    root = make_tiny_dataset(tmp_path / "data")
    out = tmp_path / "train"
    run_cli(
        [
            "lerobot-train", "--policy.type=djfm", "--dataset.repo_id=local/djfm_tiny", f"--dataset.root={root}",
            "--steps=30", "--batch_size=8", "--num_workers=0", "--log_freq=10", "--save_freq=30",
            f"--output_dir={out}", "--policy.device=cpu", *extra,
        ],
        tmp_path,
    )
    return root, out / "checkpoints" / "last" / "pretrained_model"


@pytest.mark.parametrize("extra", [
    (),
    ("--policy.chunk_size=4", "--policy.n_action_steps=2", "--policy.time_sampling=uniform"),
    ("--policy.ensemble_size=2", "--policy.ema_decay=0.9"),
])
def test_lerobot_train_writes_a_checkpoint_that_loads_and_acts(tmp_path, extra):
    root, ckpt = train(tmp_path, *extra)
    names = {p.name for p in ckpt.iterdir()}
    assert {"config.json", "model.safetensors", "train_config.json", "policy_preprocessor.json",
            "policy_postprocessor.json"} <= names
    config = json.loads((ckpt / "config.json").read_text())
    assert config["type"] == "djfm" and config["push_to_hub"] is False
    if "--policy.ensemble_size=2" in extra:  # both members trained and saved, with their EMA
        assert config["ensemble_size"] == 2
        saved = load_file(ckpt / "model.safetensors")
        for prefix in ("model.members.0.", "model.members.1.", "raw_model.members.1."):
            assert any(key.startswith(prefix) for key in saved), prefix

    policy = DenseJumpFlowPolicy.from_pretrained(ckpt)
    cfg = PreTrainedConfig.from_pretrained(ckpt)
    pre, post = make_pre_post_processors(cfg, pretrained_path=str(ckpt))
    frame = LeRobotDataset("local/djfm_tiny", root=root)[0]
    batch = {"observation.state": frame["observation.state"]}
    torch.manual_seed(0)
    a = post(policy.select_action(pre(dict(batch))))
    assert a.shape == (1, ACTION_DIM) and torch.isfinite(a).all()
    # Actions come back in the data's units: the postprocessor unnormalises with the dataset's stats.
    stats = LeRobotDataset("local/djfm_tiny", root=root).meta.stats["action"]
    assert (a.abs() < torch.as_tensor(stats["max"]).abs() + 10 * torch.as_tensor(stats["std"])).all()
