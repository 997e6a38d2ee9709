"""Each policy's distance from the expert at its own states, on the way to its own falls (the simulator, no training).

`dagger_fit.py` measured the policies at the states their teacher visited and found that closeness to the expert
there does not rank them by survival. What a policy meets at test time is its own states. This rolls each model
out (the env steps its actions), asks the expert actor for its action at every visited state, and reports the
gap ||policy action - expert action|| (L2, both clipped to the env's bounds):

- over the episodes that stand (the env's time limit reached) and those that fall (the env terminated them);
- in the falls, by steps before the fall (1 = the last step), to see whether the gap rises ahead of a fall
  and from how far ahead: a few large errors that start a fall, or a slow drift;
- by the episode's own step, both groups, since the falls come mostly at steps 301-500 (fall_analysis.py).

Actions are the models' deterministic ones (noise_scale 0), so a rerun gives the same episodes.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 python benchmarks/onpolicy_gap.py --expert walker --episodes 100 \\
        --model preset60k_s0=runs/fitbase_preset60k_s0/train/uniform_seed0/checkpoints/last/pretrained_model \\
        --out docs/results/onpolicy_gap_walker
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, table
from dagger_data import EXPERT_FILES, expert_actor

ENV_IDS = {"walker": "Walker2d-v5"}  # walker only: its data's recorded actions are the deterministic labels
BEFORE_FALL = (10, 50, 100, 200)  # bin edges in steps before the fall: 1-10, 11-50, 51-100, 101-200, 201-
EPISODE_STEPS = (100, 300, 500)  # bin edges in the episode's own steps: 1-100, 101-300, 301-500, 501-


def bin_names(edges: tuple[int, ...]) -> list[str]:
    lows = (1, *(e + 1 for e in edges))
    return [f"{lo}-{hi}" for lo, hi in zip(lows, edges, strict=False)] + [f"{lows[-1]}-"]


def binned_means(gaps: list[np.ndarray], index_of, edges: tuple[int, ...]) -> dict[str, dict]:
    """Mean gap and step count per bin of a 1-based step index (`index_of(length)` gives each step's index)."""
    names = bin_names(edges)
    sums, counts = np.zeros(len(names)), np.zeros(len(names), dtype=int)
    for gap in gaps:
        which = np.searchsorted(np.asarray(edges), index_of(len(gap)), side="left")  # index <= edge -> that bin
        np.add.at(sums, which, gap)
        np.add.at(counts, which, 1)
    return {n: {"mean": round(float(s / c), 4) if c else None, "steps": int(c)}
            for n, s, c in zip(names, sums, counts, strict=True)}


def steps_before_end(length: int) -> np.ndarray:
    """1 at the last step, `length` at the first."""
    return np.arange(length, 0, -1)


def episode_steps(length: int) -> np.ndarray:
    return np.arange(1, length + 1)


def summarize(gaps: list[np.ndarray], fell: list[bool]) -> dict:
    stand = [g for g, f in zip(gaps, fell, strict=True) if not f]
    falls = [g for g, f in zip(gaps, fell, strict=True) if f]

    def mean(group):
        return round(float(np.concatenate(group).mean()), 4) if group else None

    return {
        "episodes": len(gaps), "falls": len(falls), "survival": round(1.0 - len(falls) / len(gaps), 4),
        "stand_mean": mean(stand), "fall_mean": mean(falls),
        "before_fall": binned_means(falls, steps_before_end, BEFORE_FALL),
        "by_step": {"stand": binned_means(stand, episode_steps, EPISODE_STEPS),
                    "fall": binned_means(falls, episode_steps, EPISODE_STEPS)},
        "fall_steps": [len(g) for g in falls],
    }


def rollout_gaps(checkpoint: Path, env_id: str, relabel, episodes: int, seed: int, solver: str, n: int,
                 batch: int = 25, bar=None) -> tuple[list[np.ndarray], list[bool]]:
    """Per episode: the gap at each of its steps, and whether the env terminated it (a fall)."""
    import gymnasium as gym

    from datasets_prep.rollouts import env_family, load_policy, rollout_batch

    env = gym.make(env_id)
    obs_shape, act_shape = env.observation_space.shape, env.action_space.shape
    env.close()
    policy = load_policy(checkpoint, obs_shape, act_shape)
    policy.config.solver, policy.config.num_inference_steps, policy.config.noise_scale = solver, n, 0.0
    family, gaps, fell = env_family(env_id), [], []
    for start in range(0, episodes, batch):
        seeds = list(range(seed + start, seed + min(start + batch, episodes)))
        done, gap = rollout_batch(policy, env_id, family, seeds, seed + start, relabel)
        gaps += gap
        fell += [bool(ep.terminated) for ep in done]
        if bar is not None:
            bar.update(len(seeds))
    return gaps, fell


def plot(rows: dict[str, dict], gaps: dict[str, tuple], out: Path, window: int = 300) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, (name, (episode_gaps, fell)) in enumerate(gaps.items()):
        falls = [g[::-1][:window] for g, f in zip(episode_gaps, fell, strict=True) if f]
        color = f"C{k}"
        if falls:
            sums, counts = np.zeros(window), np.zeros(window)
            for g in falls:
                sums[:len(g)] += g
                counts[:len(g)] += 1
            curve = np.convolve(sums / np.maximum(counts, 1), np.ones(5) / 5, mode="same")
            ax.plot(np.arange(1, window + 1), curve, color=color,
                    label=f"{name}: {len(falls)} falls of {len(fell)}")
        if rows[name]["stand_mean"] is not None:
            ax.axhline(rows[name]["stand_mean"], color=color, ls="--", lw=0.8)
    ax.set_xlim(window, 1)
    ax.set_xlabel("steps before the fall (5-step mean)")
    ax.set_ylabel("||policy action - expert action||")
    ax.set_title("The gap at each policy's own states; dashed: its episodes that stand")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", action="append", required=True, metavar="NAME=CHECKPOINT", help="a policy; repeat")
    p.add_argument("--expert", choices=sorted(ENV_IDS), required=True)
    p.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=300_000, help="first reset seed (the DAgger rollouts' seeds)")
    p.add_argument("--solver", default="euler")
    p.add_argument("--n", type=int, default=4, help="velocity evaluations per action")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    models = dict(m.split("=", 1) for m in args.model if "=" in m)
    if len(models) != len(args.model) or not all(models):
        p.error("--model takes NAME=CHECKPOINT with distinct names")
    for path in map(Path, models.values()):
        if not (path / "config.json").is_file():
            p.error(f"{path} is not a pretrained_model folder: no config.json there")
    if args.episodes < 1:
        p.error(f"--episodes {args.episodes}; expected an integer >= 1")
    if not (args.experts_dir / EXPERT_FILES[args.expert]).is_file():
        p.error(f"expert weights {args.experts_dir / EXPERT_FILES[args.expert]} not found")

    from tqdm import tqdm

    relabel, expert_name = expert_actor(args.expert, args.experts_dir)
    env_id = ENV_IDS[args.expert]
    rows, gaps = {}, {}
    with tqdm(total=args.episodes * len(models), unit="episode", desc="rollouts") as bar:
        for name, checkpoint in models.items():
            gaps[name] = rollout_gaps(Path(checkpoint), env_id, relabel, args.episodes, args.seed, args.solver,
                                      args.n, bar=bar)
            rows[name] = summarize(*gaps[name])

    args.out.mkdir(parents=True, exist_ok=True)
    result = {"env_id": env_id, "expert": expert_name, "models": models, "episodes": args.episodes,
              "seed": args.seed, "solver": args.solver, "n": args.n, "noise_scale": 0.0, "rows": rows,
              "command": "python benchmarks/onpolicy_gap.py " + shlex.join(argv if argv is not None else sys.argv[1:]),
              "machine": machine(), "date": date.today().isoformat(), "git": git_rev()}
    (args.out / "gap.json").write_text(json.dumps(result, indent=1) + "\n")
    plot(rows, gaps, args.out / "gap.png")
    fall_bins, step_bins = bin_names(BEFORE_FALL), bin_names(EPISODE_STEPS)

    def cell(b):
        return "-" if b["mean"] is None else f"{b['mean']} ({b['steps']})"

    text = [(f"Mean L2 gap to the expert's action at each policy's own states, {args.solver} N = {args.n}, "
             f"noise_scale 0, {args.episodes} episodes each (reset seeds {args.seed}-); steps in brackets:\n"),
            table(["model", "survival", "standing episodes", "falls, all steps",
                   *(f"{b} steps before the fall" for b in fall_bins)],
                  [[n, f"{r['survival']:.0%} ({r['falls']} falls)", r["stand_mean"] or "-", r["fall_mean"] or "-",
                    *(cell(r["before_fall"][b]) for b in fall_bins)] for n, r in rows.items()]),
            "\nThe same gap by the episode's own step, standing episodes / falls:\n",
            table(["model", *(f"steps {b}" for b in step_bins)],
                  [[n, *(f"{cell(r['by_step']['stand'][b])} / {cell(r['by_step']['fall'][b])}" for b in step_bins)]
                   for n, r in rows.items()])]
    (args.out / "table.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))
    return result


if __name__ == "__main__":
    main()
