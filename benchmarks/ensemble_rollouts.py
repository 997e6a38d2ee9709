"""Screening for #10: does averaging the actions of several trained seeds walk better than each seed?

The recipe's Walker2d seeds differ a lot (33-81% survival with the same data and recipe), so an
ensemble of deterministic policies (noise_scale 0) is a cheap inference-side idea: no retraining,
K x the inference cost. This script rolls out, on the same episodes (seeds --seed + i), each member
alone and the ensemble (mean of the members' unnormalised actions), in the benchmark's own env
(`lerobot_djfm.envs.wrappers.make_state_env`: the paper's success rule, e.g. Walker2d survival over
the 1,000-step horizon or the pen goal, and its action clipping). It steps that env itself, not
through lerobot-eval, because one LeRobot policy is one checkpoint; the member rows are therefore
the control, measured the same way as the ensemble.

    python benchmarks/ensemble_rollouts.py --checkpoints runs/X/train/uniform_seed{0,1,2,3,4}/checkpoints/last/pretrained_model \
        --task Walker2d-v5 --solver euler --n 4 --episodes 100 --out docs/results/ensemble_walker2d
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import shlex
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

from lerobot_djfm import DenseJumpFlowPolicy
from lerobot_djfm.envs.configs import task_family as family_of
from lerobot_djfm.envs.configs import task_spec
from lerobot_djfm.envs.wrappers import make_state_env
from lerobot_djfm.bench.stats import wilson_ci95

log = logging.getLogger("ensemble_rollouts")


def load_member(path: Path, solver: str, n: int, noise_scale: float) -> DenseJumpFlowPolicy:
    if not (path / "config.json").is_file():
        raise SystemExit(f"error: {path} is not a djfm pretrained_model folder (no config.json)")
    policy = DenseJumpFlowPolicy.from_pretrained(path)
    cfg = policy.config
    cfg.solver, cfg.num_inference_steps, cfg.noise_scale = solver, n, noise_scale
    policy.eval()
    return policy


def task_family(task: str) -> str:
    """The env family ('mujoco', 'adroit') of a benchmark task."""
    family = family_of(task)
    if family is None:
        raise SystemExit(f"error: unknown task {task!r}; expected a djfm benchmark task, e.g. Walker2d-v5 or "
                         "AdroitHandPenSparse-v1")
    return family


def make_env(task: str) -> gym.Env:
    """The benchmark env of a supported task (no rendering)."""
    return make_state_env(task, task_family(task), render=False)


def check_shapes(policies: list[DenseJumpFlowPolicy], paths: list[Path], task: str) -> None:
    """Every member must read the env's observation and write its action (else a shape error mid-rollout)."""
    spec = task_spec(task_family(task), task)
    want = (spec.state_shape[0], spec.action_shape[0])
    for policy, path in zip(policies, paths):
        cfg = policy.config
        got = (cfg.input_features["observation.state"].shape[0], cfg.action_dim)
        if got != want:
            raise SystemExit(f"error: {path} reads {got[0]}-D states and writes {got[1]}-D actions, but {task} has "
                             f"{want[0]}-D observations and {want[1]}-D actions: not a checkpoint for this task")


def act(policies: list[DenseJumpFlowPolicy], obs: np.ndarray, noise: torch.Tensor) -> np.ndarray:
    """The mean of the members' unnormalised actions for a batch of observations (B, A)."""
    state = torch.as_tensor(obs, dtype=torch.float32)
    actions = []
    with torch.no_grad():
        for policy in policies:
            batch = policy.preprocessor({"observation.state": state})
            chunk = policy.predict_action_chunk(batch, noise=noise)[:, 0]
            actions.append(policy.postprocessor(chunk))
    return torch.stack(actions).mean(0).numpy()


def rollouts(policies, task: str, episodes: int, seed: int, batch: int, noise_seed: int, label: str) -> dict:
    """Returns and successes of `episodes` episodes (env seeds seed + i), `batch` envs at a time."""
    returns, successes = [], []
    bar = tqdm(total=episodes, desc=label, leave=False)
    for start in range(0, episodes, batch):
        envs = [make_env(task) for _ in range(min(batch, episodes - start))]
        obs = np.stack([e.reset(seed=seed + start + i)[0]["agent_pos"] for i, e in enumerate(envs)])
        low, high = envs[0].action_space.low, envs[0].action_space.high
        ret = np.zeros(len(envs))
        alive = np.ones(len(envs), dtype=bool)
        success = np.zeros(len(envs), dtype=bool)
        gen = torch.Generator().manual_seed(noise_seed + start)
        while alive.any():
            noise = torch.randn(len(envs), low.shape[0], generator=gen)
            action = np.clip(act(policies, obs, noise), low, high)
            for i, env in enumerate(envs):
                if not alive[i]:
                    continue
                o, r, terminated, truncated, info = env.step(action[i])
                obs[i] = o["agent_pos"]
                ret[i] += r
                success[i] |= bool(info["is_success"])
                if terminated or truncated:
                    alive[i] = False
        returns += ret.tolist()
        successes += success.tolist()
        bar.update(len(envs))
        for env in envs:
            env.close()
    bar.close()
    k = int(sum(successes))
    lo, hi = wilson_ci95(k, episodes)
    return {"label": label, "mean_return": float(np.mean(returns)), "sd_return": float(np.std(returns)),
            "success_pct": 100.0 * k / episodes, "success_ci": [100.0 * lo, 100.0 * hi], "returns": returns}


def _cell(row: dict) -> str:
    """'4,010 (81.0% [72, 87])'; small returns (pen's) keep two decimals."""
    ret = f"{row['mean_return']:,.2f}" if abs(row["mean_return"]) < 100 else f"{row['mean_return']:,.0f}"
    lo, hi = row["success_ci"]
    return f"{ret} ({row['success_pct']:.1f}% [{lo:.0f}, {hi:.0f}])"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoints", type=Path, nargs="+", required=True, help="djfm pretrained_model folders (>= 2)")
    p.add_argument("--task", default="Walker2d-v5", help="a benchmark task (Walker2d-v5, AdroitHandPenSparse-v1, ..)")
    p.add_argument("--solver", choices=("euler", "dense_jump"), default="euler")
    p.add_argument("--n", type=int, nargs="+", default=[4], help="velocity evaluations per action")
    p.add_argument("--noise-scale", type=float, default=0.0)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=100000, help="episode i is seeded seed + i")
    p.add_argument("--batch", type=int, default=10, help="envs stepped together")
    p.add_argument("--members", action="store_true", help="also roll out each member alone (the control)")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s", force=True)
    if len(args.checkpoints) < 2:
        raise SystemExit(f"error: an ensemble needs >= 2 checkpoints, got {len(args.checkpoints)}")
    if not args.episodes >= 1:
        raise SystemExit(f"error: --episodes must be >= 1, got {args.episodes}")
    torch.set_num_threads(1)
    policies = [load_member(c, args.solver, args.n[0], args.noise_scale) for c in args.checkpoints]
    check_shapes(policies, args.checkpoints, args.task)
    rows = []
    for n in args.n:
        for policy in policies:  # read at every predict_action_chunk call
            policy.config.num_inference_steps = n
        groups = [(f"member {i}", [m]) for i, m in enumerate(policies)] if args.members else []
        for label, members in [*groups, (f"ensemble of {len(policies)}", policies)]:
            t0 = time.perf_counter()
            row = rollouts(members, args.task, args.episodes, args.seed, args.batch, 7, f"{label} N={n}")
            row.update(label=label, n=n, wall_s=time.perf_counter() - t0)
            log.info("N=%d %s: return %.0f, success %.1f%%", n, label, row["mean_return"], row["success_pct"])
            rows.append(row)
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {"command": shlex.join(["python", "benchmarks/ensemble_rollouts.py", *(argv or sys.argv[1:])]),
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "machine": platform.processor() or platform.machine(),
            "checkpoints": [str(c) for c in args.checkpoints], "solver": args.solver, "noise_scale": args.noise_scale,
            "episodes": args.episodes, "seed": args.seed}
    tmp = args.out / "ensemble.json.tmp"
    tmp.write_text(json.dumps({**meta, "rows": rows}, indent=1))
    tmp.replace(args.out / "ensemble.json")
    lines = [f"Task {args.task}, {args.solver}, noise_scale {args.noise_scale:g}, {args.episodes} episodes (seeds "
             f"{args.seed} + i) per row; mean return (success % [95% Wilson interval]; the task's rule).", "",
             "| policy | " + " | ".join(f"N={n}" for n in args.n) + " |", "|---|" + "---|" * len(args.n)]
    for label in dict.fromkeys(r["label"] for r in rows):
        cells = [next(r for r in rows if r["label"] == label and r["n"] == n) for n in args.n]
        lines.append(f"| {label} | " + " | ".join(
_cell(r) for r in cells) + " |")
    lines += ["", f"Command: `{meta['command']}`", f"Date: {meta['date']}; machine: {meta['machine']}"]
    (args.out / "ensemble.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
