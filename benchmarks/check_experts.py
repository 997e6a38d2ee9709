"""Known-good experts through our env wrappers and LeRobot's own eval loop: a wrapper / metrics check.

The TQC Walker2d actor should return ~4485 and survive 1000 steps; the DAPG pen policy should reach
the goal in most episodes (README of the experts: 83/100 mean action, 87/100 stochastic). Run:

    MUJOCO_GL=egl OMP_NUM_THREADS=1 .venv/bin/python benchmarks/check_experts.py \
        --experts-dir /work/shared/experts --episodes 20 --batch-size 4

Prints LeRobot's and our metrics (eval_info.json's `overall`) per expert; `--out FILE` saves them.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import lerobot_djfm  # noqa: F401 - registers the env types and eval hooks
from lerobot_djfm.envs import AdroitEnvConfig, MujocoEnvConfig
from lerobot_djfm.envs.scripted import ScriptedPolicy, run_lerobot_eval


def walker_tqc(weights: dict):
    # float64 maths: the walker is chaotic, and float32 rounding alone flips a few seeds into a fall.
    weights = {k: v.astype(np.float64) for k, v in weights.items()}

    def act(obs, step):
        obs = obs.astype(np.float64)
        h = np.maximum(obs @ weights["w0"].T + weights["b0"], 0.0)
        h = np.maximum(h @ weights["w1"].T + weights["b1"], 0.0)
        return np.tanh(h @ weights["wmu"].T + weights["bmu"])

    return act


def pen_dapg(weights: dict, stochastic: bool, seed: int = 0):
    rng = np.random.default_rng(seed)
    weights = {k: v.astype(np.float64) for k, v in weights.items()}

    def act(obs, step):
        obs = obs.astype(np.float64)
        h = (obs - weights["in_shift"]) / (weights["in_scale"] + 1e-8)
        h = np.tanh(h @ weights["w0"].T + weights["b0"])
        h = np.tanh(h @ weights["w1"].T + weights["b1"])
        a = (h @ weights["w2"].T + weights["b2"]) * weights["out_scale"] + weights["out_shift"]
        if stochastic:
            a = a + np.exp(weights["log_std"]) * rng.standard_normal(a.shape)
        return a  # the wrapper clips to the env's bounds

    return act


# name -> (env config, actor from the experts' weights and a noise seed)
EXPERTS = {
    "walker": (
        lambda: MujocoEnvConfig(task="Walker2d-v5", render=False),
        lambda weights, seed: walker_tqc(weights("walker2d_tqc.npz")),
    ),
    "pen": (
        lambda: AdroitEnvConfig(task="AdroitHandPenSparse-v1", render=False),
        lambda weights, seed: pen_dapg(weights("pen_dapg.npz"), False),
    ),
    "pen_stochastic": (
        lambda: AdroitEnvConfig(task="AdroitHandPenSparse-v1", render=False),
        lambda weights, seed: pen_dapg(weights("pen_dapg.npz"), True, seed),
    ),
}


def run_expert(
    name: str, experts_dir: Path, episodes: int, batch_size: int, start_seed: int, use_async: bool = False
) -> dict:
    """One expert through LeRobot's eval loop on reset seeds start_seed.. (the stochastic pen's noise seed
    is start_seed too); LeRobot's eval info plus wall_s."""
    if name not in EXPERTS:
        raise ValueError(f"unknown expert {name!r}; expected one of {sorted(EXPERTS)}")
    make_env_cfg, make_actor = EXPERTS[name]
    env_cfg = make_env_cfg()
    spec = env_cfg.features
    actor = make_actor(lambda file: dict(np.load(experts_dir / file)), start_seed)
    policy = ScriptedPolicy(actor, spec["agent_pos"].shape[0], spec["action"].shape[0])
    start = time.time()
    info = run_lerobot_eval(
        env_cfg, policy, n_episodes=episodes, batch_size=batch_size, use_async=use_async, start_seed=start_seed
    )
    info["wall_s"] = round(time.time() - start, 1)
    return info


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--batch-size", type=int, default=4)
    parser.add_argument("--async-envs", action="store_true", help="LeRobot's AsyncVectorEnv (default: sync)")
    parser.add_argument("--seed", type=int, default=0, help="first reset seed (LeRobot's --seed)")
    parser.add_argument("--only", choices=list(EXPERTS), action="append")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)

    results = {}
    for name in args.only or EXPERTS:
        info = run_expert(name, args.experts_dir, args.episodes, args.batch_size, args.seed, args.async_envs)
        overall = {k: v for k, v in info["overall"].items() if not k.endswith("video_paths")}
        episodes = info["per_task"][0]["metrics"]["djfm_episodes"]
        overall["returns"] = [round(ep["return"], 2) for ep in episodes]
        overall["wall_s"] = info["wall_s"]
        results[name] = overall
        print(f"{name} ({EXPERTS[name][0]().task}):", json.dumps(overall, indent=1))
    if args.out:
        args.out.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
