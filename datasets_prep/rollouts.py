"""A trained policy's own successful episodes, appended to the expert's (`djfm-prep --rollouts`).

Imitation from a few episodes fails where the policy drifts to states the expert data never show.
Rolling the trained policy out in the simulator gives states from its own distribution, and keeping
only the episodes that succeed by the task's rule (Walker2d: 1,000 steps without a fall; pen: the goal
reached) keeps the actions that worked there: one round of filtered self-imitation (expert iteration,
"filtered BC" on the policy's own data). It uses the simulator and its success signal, which
imitation from a fixed dataset does not; the expert data are still only the selected episodes.

Rollouts step the env through lerobot_djfm's benchmark wrapper (its success rule and action clipping),
`batch` envs at a time, reset seeds `seed`, `seed + 1`, ...; keep them apart from the test episodes'
(djfm-bench: 100000 + ...) and the validation episodes' (900000 + ...).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from datasets_prep.episodes import Episode
from datasets_prep.errors import DatasetPrepError

DEFAULT_SEED = 300_000


@dataclass(frozen=True)
class Rollouts:
    """The user's --rollouts CHECKPOINT K and --rollouts-seed S."""

    policy: Path  # a djfm pretrained_model folder (config.json, model.safetensors, processors)
    episodes: int  # rollouts to run; the successful ones are kept
    seed: int = DEFAULT_SEED
    batch: int = 25

    def __post_init__(self):
        if self.episodes < 1:
            raise DatasetPrepError(f"--rollouts episodes {self.episodes}; expected an integer >= 1")
        if self.batch < 1:
            raise DatasetPrepError(f"rollout batch {self.batch}; expected an integer >= 1")
        if self.seed < 0:
            raise DatasetPrepError(f"--rollouts-seed {self.seed}; expected an integer >= 0")
        for name in ("config.json", "model.safetensors"):
            if not (Path(self.policy) / name).is_file():
                raise DatasetPrepError(
                    f"--rollouts {self.policy}: no {name} there; expected a djfm pretrained_model folder "
                    "(e.g. <train dir>/checkpoints/last/pretrained_model)"
                )

    def to_dict(self) -> dict:
        return {"policy": str(Path(self.policy).absolute()), "rollouts": self.episodes, "seed": self.seed}


def env_family(env_id: str) -> str:
    """The lerobot_djfm env family ('mujoco', 'adroit') whose wrapper steps `env_id`."""
    from lerobot_djfm.envs.configs import TASKS, task_family

    family = task_family(env_id)
    if family is None:
        known = ", ".join(sorted(t for tasks in TASKS.values() for t in tasks))
        raise DatasetPrepError(f"--rollouts cannot step {env_id}; expected one of lerobot_djfm's envs: {known}")
    return family


def load_policy(path: Path, observation_shape: tuple[int, ...], action_shape: tuple[int, ...]):
    """The checkpoint as a one-action-per-step djfm policy for this env, or a DatasetPrepError saying why not."""
    from lerobot_djfm import DenseJumpFlowPolicy

    try:
        policy = DenseJumpFlowPolicy.from_pretrained(path)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise DatasetPrepError(f"--rollouts {path}: not a loadable djfm checkpoint ({exc})") from exc
    cfg = policy.config
    got = (tuple(cfg.input_features["observation.state"].shape), (cfg.action_dim,))
    if got != (tuple(observation_shape), tuple(action_shape)):
        raise DatasetPrepError(
            f"--rollouts {path} reads {got[0]} states and writes {got[1]} actions; the env has "
            f"{tuple(observation_shape)} observations and {tuple(action_shape)} actions"
        )
    if cfg.chunk_size != 1 or cfg.warm_start_t > 0.0:
        raise DatasetPrepError(
            f"--rollouts {path} has chunk_size {cfg.chunk_size} and warm_start_t {cfg.warm_start_t}; "
            "expected a policy that acts from the current state alone (chunk_size 1, warm_start_t 0)"
        )
    policy.eval()
    return policy


def _batch(policy, env_id: str, family: str, seeds: list[int], noise_seed: int) -> list[Episode]:
    """One batch of episodes, stepped together: each env's steps until it ends, its success by the task's rule."""
    import torch

    from lerobot_djfm.envs.wrappers import make_state_env

    envs = [make_state_env(env_id, family, render=False) for _ in seeds]
    try:
        obs = np.stack([env.reset(seed=s)[0]["agent_pos"] for env, s in zip(envs, seeds, strict=True)])
        low, high = envs[0].action_space.low, envs[0].action_space.high
        steps = [{"obs": [], "act": [], "rew": [], "succ": []} for _ in envs]
        ended = [None] * len(envs)  # None while running, else whether the env terminated it
        gen = torch.Generator().manual_seed(noise_seed)
        device = next(policy.parameters()).device  # the preprocessor moves the state there
        while any(e is None for e in ended):
            noise = torch.randn(len(envs), low.shape[0], generator=gen).to(device)  # drawn on the CPU: reproducible
            with torch.no_grad():
                batch = policy.preprocessor({"observation.state": torch.as_tensor(obs, dtype=torch.float32)})
                action = policy.postprocessor(policy.predict_action_chunk(batch, noise=noise)[:, 0]).cpu().numpy()
            action = np.clip(action, low, high)  # what the env steps with, so what the data record
            for i, env in enumerate(envs):
                if ended[i] is not None:
                    continue
                o, r, terminated, truncated, info = env.step(action[i])
                rec = steps[i]
                rec["obs"].append(obs[i].copy())
                rec["act"].append(action[i].copy())
                rec["rew"].append(float(r))
                rec["succ"].append(bool(info["is_success"]))
                obs[i] = o["agent_pos"]
                if terminated or truncated:
                    ended[i] = bool(terminated)
    finally:
        for env in envs:
            env.close()
    episodes = []
    for s, rec, terminated in zip(seeds, steps, ended, strict=True):
        n = len(rec["act"])
        dones = np.zeros(n, dtype=bool)
        dones[-1] = True
        episodes.append(Episode(s, np.stack(rec["obs"]), np.stack(rec["act"]), np.asarray(rec["rew"]), dones,
                                np.asarray(rec["succ"]), terminated))
    return episodes


def policy_rollouts(config: Rollouts, env_id: str, observation_shape, action_shape, bar=None):
    """The successful ones of `config.episodes` rollouts of the policy, and a record of what ran and what was kept.

    Raises when none succeeds: a dataset without the asked-for copies would look like one that has them.
    """
    family = env_family(env_id)
    policy = load_policy(Path(config.policy), observation_shape, action_shape)
    kept, returns, successes = [], [], []
    for start in range(0, config.episodes, config.batch):
        seeds = list(range(config.seed + start, config.seed + min(start + config.batch, config.episodes)))
        for ep in _batch(policy, env_id, family, seeds, noise_seed=config.seed + start):
            ok = bool(ep.successes.any())
            returns.append(float(ep.rewards.sum()))
            successes.append(ok)
            if ok:
                kept.append(ep)
        if bar is not None:
            bar.update(len(seeds))
    if not kept:
        raise DatasetPrepError(
            f"--rollouts {config.policy}: none of its {config.episodes} episodes in {env_id} succeeded "
            "(the task's success rule); nothing to append"
        )
    cfg = policy.config
    record = {
        **config.to_dict(),
        "env_id": env_id,
        "solver": cfg.solver,
        "num_inference_steps": cfg.num_inference_steps,
        "noise_scale": cfg.noise_scale,
        "ensemble_size": cfg.ensemble_size,
        "succeeded": int(sum(successes)),
        "mean_return": float(np.mean(returns)),
        "kept_seeds": [ep.source_id for ep in kept],
        "kept_frames": int(sum(len(ep) for ep in kept)),
    }
    return kept, record
