"""What the analysis commands share: a dataset's frames read once, the held-out split (the last K
episodes), the check that a checkpoint was not trained on them, and the held-out frames in a djfm
checkpoint's own normalised space (djfm-analyze, djfm-tune, the action-error script)."""

from __future__ import annotations

import json
from pathlib import Path

import torch


def dataset_keys(dataset_root: Path, repo_id: str) -> list[str]:
    """The state/action columns a djfm policy reads that this dataset holds."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

    features = LeRobotDatasetMetadata(repo_id, root=dataset_root).features
    return [k for k in (OBS_STATE, OBS_ENV_STATE, ACTION) if k in features]


def load_frames(dataset_root: Path, repo_id: str, keys: list[str]) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
    """The dataset's columns `keys` (raw units) and each frame's episode index, read once."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(repo_id, root=dataset_root)
    columns = dataset.hf_dataset.select_columns([*keys, "episode_index"]).with_format("torch")[:]
    return {k: columns[k].float() for k in keys}, columns["episode_index"].long()


def split_episodes(episode_index: torch.Tensor, heldout: int) -> tuple[list[int], list[int]]:
    """(training episodes, held-out episodes): the last `heldout` episodes are held out."""
    episodes = sorted(int(e) for e in torch.unique(episode_index))
    if not 1 <= heldout < len(episodes):
        raise ValueError(f"--heldout-episodes must be in [1, {len(episodes) - 1}] for a dataset of {len(episodes)} episodes, got {heldout}")
    return episodes[:-heldout], episodes[-heldout:]


def check_training_split(checkpoint: Path, dataset_root: Path, train_eps: list[int], heldout_eps: list[int]) -> str:
    """Refuses a checkpoint trained on held-out episodes of this dataset; says what could be checked."""
    path = checkpoint / "train_config.json"
    if not path.is_file():
        return "no train_config.json: the training episodes could not be checked"
    dataset = json.loads(path.read_text()).get("dataset", {})
    root = dataset.get("root")
    if root is None or Path(root).resolve() != dataset_root.resolve():
        return f"trained on another dataset folder ({root}): the split could not be checked against it"
    trained = dataset.get("episodes")
    if trained is None:
        raise ValueError(f"{checkpoint} was trained on every episode of {dataset_root}, the held-out ones {heldout_eps} included")
    leaked = sorted(set(trained) & set(heldout_eps))
    if leaked:
        raise ValueError(f"{checkpoint} was trained on held-out episodes {leaked} of {dataset_root}")
    if sorted(trained) != train_eps:
        return f"trained on episodes {sorted(trained)}; the nearest-neighbour pool is episodes {train_eps}"
    return "trained on exactly the training episodes"


def checkpoint_type(checkpoint: Path) -> str | None:
    """The policy type named in a checkpoint's config.json (None when it has none)."""
    config_path = checkpoint / "config.json"
    return json.loads(config_path.read_text()).get("type") if config_path.is_file() else None


def load_djfm_policy(checkpoint: Path, purpose: str):
    """A djfm policy with its processors, in eval mode; another type is refused before parsing it.

    `purpose` ends the refusal, e.g. "djfm-analyze reads a djfm velocity field".
    """
    from lerobot_djfm import DenseJumpFlowPolicy

    policy_type = checkpoint_type(checkpoint)
    if policy_type != "djfm":
        raise ValueError(f"{checkpoint} is a {policy_type!r} checkpoint: {purpose}")
    size = json.loads((checkpoint / "config.json").read_text()).get("ensemble_size", 1)
    if size != 1:
        raise ValueError(
            f"{checkpoint} is an ensemble of {size} networks (ensemble_size {size}), which has no single velocity "
            f"field: {purpose}; run it on one member (the checkpoints its ensemble_members.json names)"
        )
    policy = DenseJumpFlowPolicy.from_pretrained(checkpoint, strict=True)
    policy.eval()
    return policy


def normaliser_stats(policy) -> dict:
    """The stats of the checkpoint's saved input normaliser."""
    for step in policy.preprocessor.steps:
        if step.__class__.__name__ == "NormalizerProcessorStep":
            return step.stats
    raise ValueError("the checkpoint's preprocessor has no normaliser step")


def normalised_frames(policy, frames: dict[str, torch.Tensor], mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(state, action) of the masked frames in the policy's normalised space (its own preprocessor):
    the space its velocity field lives in."""
    from lerobot.utils.constants import ACTION

    batch = policy.preprocessor({**{k: frames[k][mask] for k in policy.config.state_keys}, ACTION: frames[ACTION][mask]})
    return policy._state(batch), batch[ACTION]
