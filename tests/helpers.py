"""Tiny real data for the tests: LeRobotDatasets written with LeRobot's own writer.

Kept in one place so every test builds data the same way (no `../shared` needed).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

STATE_DIM = 5
ACTION_DIM = 3
BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load_benchmark(name: str):
    """benchmarks/<name>.py as a module (benchmarks/ is a folder of scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(f"{name}_script", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the file executes
    spec.loader.exec_module(module)
    return module


def make_tiny_dataset(
    root: Path,
    *,
    repo_id: str = "local/djfm_tiny",
    n_episodes: int = 3,
    episode_len: int = 20,
    state_dim: int = STATE_DIM,
    action_dim: int = ACTION_DIM,
    fps: int = 50,
    seed: int = 0,
) -> Path:
    """A dataset whose action is a fixed linear function of the state (a learnable target)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    rng = np.random.default_rng(seed)
    weights = rng.normal(size=(action_dim, state_dim)).astype(np.float32) / np.sqrt(state_dim)
    features = {
        "observation.state": {"dtype": "float32", "shape": (state_dim,), "names": None},
        "action": {"dtype": "float32", "shape": (action_dim,), "names": None},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
    }
    ds = LeRobotDataset.create(repo_id, fps=fps, features=features, root=root, use_videos=False)
    for _ in range(n_episodes):
        state = rng.normal(size=state_dim).astype(np.float32)
        for step in range(episode_len):
            action = np.tanh(weights @ state).astype(np.float32)
            ds.add_frame(
                {
                    "observation.state": state,
                    "action": action,
                    "next.reward": np.array([float(action.sum())], np.float32),
                    "next.done": np.array([step == episode_len - 1]),
                    "task": "tiny",
                }
            )
            state = (0.9 * state + 0.1 * rng.normal(size=state_dim)).astype(np.float32)
        ds.save_episode()
    ds.finalize()
    return Path(root)


def cli_env(tmp_path: Path) -> dict[str, str]:
    """Environment for LeRobot CLIs in tests: offline, one thread, caches inside tmp_path."""
    env = dict(os.environ)
    env.update(
        HF_HUB_OFFLINE="1",
        HF_DATASETS_OFFLINE="1",
        HF_HOME=str(tmp_path / "hf_home"),
        HF_LEROBOT_HOME=str(tmp_path / "lerobot_home"),
        OMP_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
        WANDB_MODE="disabled",
        MUJOCO_GL=env.get("MUJOCO_GL", "egl"),
    )
    return env


def use_cli_env(monkeypatch, tmp_path: Path) -> None:
    """cli_env for LeRobot entry points called in-process (their subprocesses inherit it too)."""
    for key, value in cli_env(tmp_path).items():
        monkeypatch.setenv(key, value)


def run_cli(args: list[str], tmp_path: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    """Runs a console script from this venv; fails the test with its output on a non-zero exit."""
    exe = Path(sys.executable).parent / args[0]
    proc = subprocess.run(
        [str(exe), *args[1:]], env=cli_env(tmp_path), capture_output=True, text=True, timeout=timeout
    )
    if proc.returncode != 0:
        raise AssertionError(
            f"{' '.join(args)} exited {proc.returncode}\n--- stdout ---\n{proc.stdout[-6000:]}"
            f"\n--- stderr ---\n{proc.stderr[-6000:]}"
        )
    return proc


def perturbed(policy, seed=1):
    """The policy with non-trivial weights everywhere (LayerNorm's included), so every term matters
    and two policies built alike act differently."""
    import torch

    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in policy.parameters():
            p.add_(0.2 * torch.randn(p.shape, generator=g))
    return policy


def solver_case(model, solver: str, n: int, state_dim: int = STATE_DIM, action_dim: int = ACTION_DIM):
    """(obs feature, start noise, time grid) of 6 states seeded by `n`: the inputs of a check of the
    fused solver loop against the reference Euler loop (no gradient)."""
    import torch

    from lerobot_djfm.flow.time_grids import make_time_grid

    g = torch.Generator().manual_seed(n)
    state, noise = torch.randn(6, state_dim, generator=g), torch.randn(6, action_dim, generator=g)
    with torch.no_grad():
        feature = model.encode_obs(state)
    return feature, noise, make_time_grid(solver, n, 0.5)


def save_checkpoint(folder: Path, policy, state_dim: int, action_dim: int, action_mean: float = 0.1,
                    action_std: float = 0.5) -> Path:
    """Saves a djfm policy to `folder` with processors holding fixed normalisation stats (state mean 0 /
    std 2, action mean `action_mean` / std `action_std`): a from_pretrained-loadable checkpoint."""
    import torch

    from lerobot_djfm import make_djfm_pre_post_processors

    stats = {"observation.state": {"mean": torch.zeros(state_dim), "std": torch.full((state_dim,), 2.0)},
             "action": {"mean": torch.full((action_dim,), action_mean), "std": torch.full((action_dim,), action_std)}}
    pre, post = make_djfm_pre_post_processors(policy.config, stats)
    for obj in (policy, pre, post):
        obj.save_pretrained(folder)
    return folder


def tiny_flow_checkpoint(folder: Path, state_dim: int, action_dim: int, *, seed: int = 0, action_mean: float = 0.1,
                         action_std: float = 0.5, **config) -> Path:
    """An untrained djfm checkpoint of these shapes (a 16-unit encoder, a 32-unit velocity MLP) with its
    processors (`save_checkpoint`'s stats); `config` goes to DenseJumpFlowConfig."""
    import torch
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy

    cfg = DenseJumpFlowConfig(device="cpu", obs_encoder_dims=(16,), velocity_dims=(32,), **config)
    cfg.input_features = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(state_dim,))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(action_dim,))}
    torch.manual_seed(seed)
    return save_checkpoint(folder, DenseJumpFlowPolicy(cfg), state_dim, action_dim, action_mean, action_std)


def save_walker2d_checkpoint(folder: Path, policy, action_mean: float = 0.1) -> Path:
    """`save_checkpoint` for a Walker2d-shaped policy (17-D state, 6-D action)."""
    return save_checkpoint(folder, policy, 17, 6, action_mean)
