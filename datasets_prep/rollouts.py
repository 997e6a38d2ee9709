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

`relabel` (Python API) turns the same rollouts into one round of DAgger: the env steps with the policy's
action, the data record the relabelling actor's (an expert's) action at each visited state, and every
episode is kept, the failed ones most of all, since their states are where the policy needs labels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from datasets_prep.episodes import Episode
from datasets_prep.errors import DatasetPrepError
from datasets_prep.relabel import relabelled_actions

DEFAULT_SEED = 300_000


@dataclass(frozen=True)
class Rollouts:
    """The user's --rollouts CHECKPOINT K and --rollouts-seed S."""

    policy: Path  # a djfm pretrained_model folder (config.json, model.safetensors, processors)
    episodes: int  # rollouts to run; the successful ones are kept
    seed: int = DEFAULT_SEED
    batch: int = 25
    # DAgger: (B, obs_dim) states -> (B, act_dim) actions recorded instead of the policy's; keeps every episode
    relabel: Callable[[np.ndarray], np.ndarray] | None = None
    relabel_name: str = ""  # what `relabel` is, for the record (e.g. the expert's weights file)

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
        if self.relabel is not None and not self.relabel_name:
            raise DatasetPrepError("rollouts relabel given without relabel_name; expected what relabels (for the record)")

    @classmethod
    def parse(cls, path: str, count: str, **settings) -> Rollouts:
        """From the command line's CHECKPOINT K (djfm-prep --rollouts, benchmarks/dagger_data.py)."""
        try:
            episodes = int(count)
        except ValueError as exc:
            raise DatasetPrepError(f"--rollouts {path} {count}; expected a checkpoint folder and an integer count") from exc
        return cls(Path(path), episodes, **settings)

    def to_dict(self) -> dict:
        out = {"policy": str(Path(self.policy).absolute()), "rollouts": self.episodes, "seed": self.seed}
        if self.relabel is not None:
            out["relabelled_by"] = self.relabel_name
        return out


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


def policy_action(policy, obs: np.ndarray, noise) -> np.ndarray:
    """The policy's first action at each (B, obs_dim) state from this start noise (a (B, act_dim) tensor), unclipped."""
    import torch

    with torch.no_grad():
        batch = policy.preprocessor({"observation.state": torch.as_tensor(obs, dtype=torch.float32)})
        return policy.postprocessor(policy.predict_action_chunk(batch, noise=noise)[:, 0]).cpu().numpy()


def step_running(envs, obs: np.ndarray, ended: list, action: np.ndarray) -> list[tuple[int, float, dict]]:
    """Steps each env still running (`ended[i] is None`) with `action[i]`; `obs` and `ended` are updated in place
    (`ended[i]`: whether the env terminated it, not a time limit). Returns (i, reward, info) per env stepped."""
    stepped = []
    for i, env in enumerate(envs):
        if ended[i] is not None:
            continue
        o, r, terminated, truncated, info = env.step(action[i])
        obs[i] = o["agent_pos"]
        if terminated or truncated:
            ended[i] = bool(terminated)
        stepped.append((i, float(r), info))
    return stepped


def rollout_batch(
    policy, env_id: str, family: str, seeds: list[int], noise_seed: int, relabel=None
) -> tuple[list[Episode], list[np.ndarray]]:
    """One batch of episodes, stepped together: each env's steps until it ends, its success by the task's rule.

    With `relabel` the recorded actions are its actions at the visited states, the env still steps the policy's;
    the second list holds, per episode, the (T, act_dim) actions the env stepped (the policy's, clipped).
    """
    import torch

    from lerobot_djfm.envs.wrappers import make_state_env

    envs = [make_state_env(env_id, family, render=False) for _ in seeds]
    try:
        obs = np.stack([env.reset(seed=s)[0]["agent_pos"] for env, s in zip(envs, seeds, strict=True)])
        low, high = envs[0].action_space.low, envs[0].action_space.high
        steps = [{"obs": [], "act": [], "rew": [], "succ": [], "stepped": []} for _ in envs]
        ended = [None] * len(envs)  # None while running, else whether the env terminated it
        gen = torch.Generator().manual_seed(noise_seed)
        device = next(policy.parameters()).device  # the preprocessor moves the state there
        while any(e is None for e in ended):
            noise = torch.randn(len(envs), low.shape[0], generator=gen).to(device)  # drawn on the CPU: reproducible
            action = np.clip(policy_action(policy, obs, noise), low, high)  # what the env steps (unrelabelled: records)
            label = action if relabel is None else relabelled_actions(relabel, obs, low, high, "rollouts relabel")
            before = obs.copy()
            for i, r, info in step_running(envs, obs, ended, action):
                rec = steps[i]
                rec["obs"].append(before[i])
                rec["act"].append(label[i].copy())
                rec["stepped"].append(action[i].copy())
                rec["rew"].append(r)
                rec["succ"].append(bool(info["is_success"]))
    finally:
        for env in envs:
            env.close()
    episodes, stepped = [], []
    for s, rec, terminated in zip(seeds, steps, ended, strict=True):
        n = len(rec["act"])
        dones = np.zeros(n, dtype=bool)
        dones[-1] = True
        episodes.append(Episode(s, np.stack(rec["obs"]), np.stack(rec["act"]), np.asarray(rec["rew"]), dones,
                                np.asarray(rec["succ"]), terminated))
        stepped.append(np.stack(rec["stepped"]))
    return episodes, stepped


def policy_rollouts(config: Rollouts, env_id: str, observation_shape, action_shape, bar=None):
    """The successful ones of `config.episodes` rollouts of the policy (with `relabel`: all of them, relabelled),
    and a record of what ran and what was kept.

    Raises when none is kept: a dataset without the asked-for copies would look like one that has them.
    """
    family = env_family(env_id)
    policy = load_policy(Path(config.policy), observation_shape, action_shape)
    kept, returns, successes, gaps = [], [], [], []
    for start in range(0, config.episodes, config.batch):
        seeds = list(range(config.seed + start, config.seed + min(start + config.batch, config.episodes)))
        episodes, stepped = rollout_batch(policy, env_id, family, seeds, config.seed + start, config.relabel)
        for ep, actions in zip(episodes, stepped, strict=True):
            ok = bool(ep.successes.any())
            returns.append(float(ep.rewards.sum()))
            successes.append(ok)
            if ok or config.relabel is not None:
                kept.append(ep)
                gaps.append(np.linalg.norm(ep.actions - actions, axis=1))  # how far the label moves the policy's action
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
    if config.relabel is not None:  # how far the labels are from what the policy did: DAgger's correction
        record["label_gap_mean"] = float(np.mean(np.concatenate(gaps)))
        failed = [g for g, ok in zip(gaps, successes, strict=True) if not ok]  # with relabel every episode is kept
        record["label_gap_mean_failed"] = float(np.mean(np.concatenate(failed))) if failed else None
    return kept, record
