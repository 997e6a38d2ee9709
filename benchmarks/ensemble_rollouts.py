"""Screening for #10: does averaging the actions of several trained seeds walk better than each seed?

The recipe's Walker2d seeds differ a lot (33-81% survival with the same data and recipe), so an
ensemble of deterministic policies (noise_scale 0) is a cheap inference-side idea: no retraining,
K x the inference cost. This script rolls out, on the same episodes (seeds --seed + i), each member
alone and the ensemble (mean of the members' unnormalised actions), with the paper's rule
(Walker2d: survival = not terminated over the 1,000-step horizon) and the benchmark wrapper's
action clipping. It drives gymnasium directly, not lerobot-eval, because one LeRobot policy is one
checkpoint; the member rows are therefore the control, measured the same way as the ensemble.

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


def check_shapes(policies: list[DenseJumpFlowPolicy], paths: list[Path], task: str) -> None:
    """Every member must read the env's observation and write its action (else a shape error mid-rollout)."""
    env = gym.make(task)
    want = (env.observation_space.shape[0], env.action_space.shape[0])
    env.close()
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
    """Returns and survivals of `episodes` episodes (env seeds seed + i), `batch` envs at a time."""
    returns, survived = [], []
    bar = tqdm(total=episodes, desc=label, leave=False)
    for start in range(0, episodes, batch):
        envs = [gym.make(task) for _ in range(min(batch, episodes - start))]
        obs = np.stack([e.reset(seed=seed + start + i)[0] for i, e in enumerate(envs)])
        low, high = envs[0].action_space.low, envs[0].action_space.high
        ret = np.zeros(len(envs))
        alive = np.ones(len(envs), dtype=bool)
        fell = np.zeros(len(envs), dtype=bool)
        gen = torch.Generator().manual_seed(noise_seed + start)
        while alive.any():
            noise = torch.randn(len(envs), low.shape[0], generator=gen)
            action = np.clip(act(policies, obs, noise), low, high)
            for i, env in enumerate(envs):
                if not alive[i]:
                    continue
                o, r, terminated, truncated, _ = env.step(action[i])
                obs[i] = o
                ret[i] += r
                if terminated or truncated:
                    alive[i] = False
                    fell[i] = terminated
        returns += ret.tolist()
        survived += (~fell).tolist()
        bar.update(len(envs))
        for env in envs:
            env.close()
    bar.close()
    k = int(sum(survived))
    lo, hi = wilson_ci95(k, episodes)
    return {"label": label, "mean_return": float(np.mean(returns)), "sd_return": float(np.std(returns)),
            "survival_pct": 100.0 * k / episodes, "survival_ci": [100.0 * lo, 100.0 * hi], "returns": returns}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoints", type=Path, nargs="+", required=True, help="djfm pretrained_model folders (>= 2)")
    p.add_argument("--task", default="Walker2d-v5", help="a gymnasium MuJoCo task with a survival rule")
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
    rows = []
    for n in args.n:
        policies = [load_member(c, args.solver, n, args.noise_scale) for c in args.checkpoints]
        check_shapes(policies, args.checkpoints, args.task)
        groups = [(f"member {i}", [m]) for i, m in enumerate(policies)] if args.members else []
        for label, members in [*groups, (f"ensemble of {len(policies)}", policies)]:
            t0 = time.perf_counter()
            row = rollouts(members, args.task, args.episodes, args.seed, args.batch, 7, f"{label} N={n}")
            row.update(label=label, n=n, wall_s=time.perf_counter() - t0)
            log.info("N=%d %s: return %.0f, survival %.1f%%", n, label, row["mean_return"], row["survival_pct"])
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
             f"{args.seed} + i) per row; mean return (survival % [95% Wilson interval]).", "",
             "| policy | " + " | ".join(f"N={n}" for n in args.n) + " |", "|---|" + "---|" * len(args.n)]
    for label in dict.fromkeys(r["label"] for r in rows):
        cells = [next(r for r in rows if r["label"] == label and r["n"] == n) for n in args.n]
        lines.append(f"| {label} | " + " | ".join(
            f"{r['mean_return']:,.0f} ({r['survival_pct']:.1f}% [{r['survival_ci'][0]:.0f}, {r['survival_ci'][1]:.0f}])"
            for r in cells) + " |")
    lines += ["", f"Command: `{meta['command']}`", f"Date: {meta['date']}; machine: {meta['machine']}"]
    (args.out / "ensemble.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
