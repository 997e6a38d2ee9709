"""Which of a policy's action dimensions carry its Walker2d falls (the simulator, no training).

`onpolicy_gap.py` found each fall decided 50-100 steps ahead, and the policies' errors too small to fell the
expert as noise: where an error points matters. Here the policy and the expert share the action, the policy on
a group of its dimensions (joints), the expert on the rest (its actions at the same state), so the policy's error
enters on those joints alone:

- from each reset, for the whole episode: does the policy's error on these joints alone fell the walker, and
  does the expert's action on the other joints keep it up;
- from k steps before each of the policy's own falls (the env replayed there): of the falls the expert saves
  from that state, how many the policy's error on these joints still brings down;
- and each joint's error (policy minus expert, both clipped) where the policy walks and on the way to its falls.

Actions are deterministic (noise_scale 0), so a rerun gives the same episodes.

    MUJOCO_GL=egl OMP_NUM_THREADS=1 python benchmarks/fall_joints.py --expert walker --episodes 100 \\
        --model preset60k_s0=runs/fitbase_preset60k_s0/train/uniform_seed0/checkpoints/last/pretrained_model \\
        --out docs/results/fall_joints_walker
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
from onpolicy_gap import (
    ENV_IDS,
    Rollout,
    checked_models,
    outcomes,
    rollout_gaps,
    steps_before_end,
    takeover_rates,
    takeovers,
)

from lerobot_djfm.bench.stats import mcnemar_p

JOINTS = ("thigh_r", "leg_r", "foot_r", "thigh_l", "leg_l", "foot_l")  # Walker2d-v5's action order
WINDOWS = ((11, 50), (51, 100), (101, 200))  # steps before the fall whose errors are averaged
TAKEOVER_AT = (100,)  # the expert saves 60-87% of the falls from here (onpolicy_gap_walker)


def default_groups(act_dim: int) -> list[tuple[int, ...]]:
    """Each joint alone, each leg, and all joints but one (the expert correcting only that one)."""
    every = tuple(range(act_dim))
    singles = [(d,) for d in every]
    legs = [every[: act_dim // 2], every[act_dim // 2:]]
    return singles + legs + [tuple(d for d in every if d != j) for j in every]


def parse_group(spec: str, act_dim: int) -> tuple[int, ...]:
    """'2,0' -> (0, 2): distinct action indices in [0, act_dim), sorted, fewer than act_dim."""
    try:
        dims = [int(d) for d in spec.split(",")]
    except ValueError:
        raise ValueError(f"--group {spec!r}; expected comma-separated action indices, e.g. 0,1,2") from None
    if len(set(dims)) != len(dims) or not all(0 <= d < act_dim for d in dims) or len(dims) == act_dim:
        raise ValueError(f"--group {spec!r}; expected distinct action indices in [0, {act_dim}), not all of them "
                         "(the policy on every joint is the policy alone, always reported)")
    return tuple(sorted(dims))


def group_name(dims: tuple[int, ...], act_dim: int) -> str:
    if len(dims) == act_dim:
        return "all"
    if not dims:
        return "none"
    if len(dims) == act_dim - 1 and act_dim > 2:
        return "all but " + next(JOINTS[d] for d in range(act_dim) if d not in dims)
    return "+".join(JOINTS[d] for d in dims)


def mixed_actor(policy_act, expert, dims: tuple[int, ...]):
    """(B, obs_dim) -> (B, act_dim): the expert's action with the policy's on `dims`."""
    take = list(dims)

    def act(obs: np.ndarray) -> np.ndarray:
        action = np.array(expert(obs), dtype=np.float64)
        if take:
            action[:, take] = policy_act(obs)[:, take]
        return action

    return act


def joint_errors(rollouts: list[Rollout], windows: tuple[tuple[int, int], ...]) -> dict[str, dict]:
    """Per joint, the mean |error| and mean signed error (policy minus expert) over the standing episodes' steps and,
    in the falls, over the steps `lo`-`hi` before the fall (1 = the last step), per window; with step counts."""
    groups = {"standing": [r.error for r in rollouts if not r.fell]}
    for lo, hi in windows:
        picked = []
        for r in rollouts:
            if r.fell:
                before = steps_before_end(len(r.error))
                picked.append(r.error[(before >= lo) & (before <= hi)])
        groups[f"{lo}-{hi} before the fall"] = picked
    out = {}
    for name, parts in groups.items():
        errors = np.concatenate(parts) if parts else np.zeros((0, 0))
        if not len(errors):
            out[name] = {"abs": None, "signed": None, "steps": 0}
            continue
        out[name] = {"abs": [round(float(v), 4) for v in np.abs(errors).mean(0)],
                     "signed": [round(float(v), 4) for v in errors.mean(0)], "steps": len(errors)}
    return out


def load_actor(checkpoint: Path, env_id: str, solver: str, n: int):
    """The checkpoint's deterministic action, (B, obs_dim) -> (B, act_dim), clipped to the env's bounds."""
    import gymnasium as gym
    import torch

    from datasets_prep.rollouts import load_policy, policy_action

    env = gym.make(env_id)
    low, high, obs_shape = env.action_space.low, env.action_space.high, env.observation_space.shape
    env.close()
    policy = load_policy(checkpoint, obs_shape, low.shape)
    policy.config.solver, policy.config.num_inference_steps, policy.config.noise_scale = solver, n, 0.0
    return lambda obs: np.clip(policy_action(policy, obs, torch.zeros(len(obs), low.shape[0])), low, high)


def plot(rows: dict[str, dict], names: list[str], ks: tuple[int, ...], expert: float, out: Path) -> None:
    """Bars per group and model; dashed, each model's reference: the policy alone (top), the expert's takeover."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1 + len(ks), 1, figsize=(12, 3.6 * (1 + len(ks))), sharex=True, squeeze=False)
    axes = axes[:, 0]
    width = 0.8 / max(len(rows), 1)
    x = np.arange(len(names))

    def share(c):
        return 100 * c["saved"] / c["falls"] if c["falls"] else 0

    axes[0].axhline(100 * expert, color="0.4", lw=1, label="the expert alone")
    for m, (model, row) in enumerate(rows.items()):
        shift, color = (m - (len(rows) - 1) / 2) * width, f"C{m}"
        axes[0].bar(x + shift, [100 * row["episode_survival"][g] for g in names], width, label=model, color=color)
        axes[0].axhline(100 * row["survival"], color=color, ls="--", lw=1)
        for ax, k in zip(axes[1:], ks, strict=True):
            cells = row["fall_saves"][str(k)]
            ax.bar(x + shift, [share(cells[g]) for g in names], width, color=color)
            ax.axhline(share(cells["none"]), color=color, ls="--", lw=1)
    axes[0].set_ylabel("survival, whole episode (%)")
    axes[0].set_title("The policy acts on these joints, the expert on the rest; dashed: the policy alone", fontsize=10)
    axes[0].legend(fontsize=7, ncol=len(rows) + 1, loc="lower left")
    for ax, k in zip(axes[1:], ks, strict=True):
        ax.set_ylabel(f"its falls saved from {k} steps before (%)")
        ax.set_title("the same from before each of its falls; dashed: the expert on every joint", fontsize=10)
    for ax in axes:
        ax.set_ylim(0, 103)
    axes[-1].set_xticks(x, names, rotation=35, ha="right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def saved_cell(c: dict) -> str:
    return "-" if not c["falls"] else f"{c['saved']} of {c['falls']} ({c['saved'] / c['falls']:.0%})"


def paired_p(a: str, b: str) -> float:
    """Exact McNemar p between two outcome strings of the same episodes (onpolicy_gap.outcomes)."""
    if len(a) != len(b):
        raise ValueError(f"outcomes of {len(a)} and {len(b)} episodes; expected the same episodes")
    pairs = list(zip(a, b, strict=True))
    return mcnemar_p(sum(x > y for x, y in pairs), sum(x < y for x, y in pairs))


def tables(result: dict) -> str:
    """The run's markdown tables (one column per model): also for several runs' `rows` merged into one result.
    Each share's exact McNemar p against the policy alone (whole episodes) or the expert's takeover (falls)."""
    rows, names, joints = result["rows"], list(result["groups"]), result["joints"]

    def stood_cell(r, n):
        return f"{r['episode_survival'][n]:.0%} (p {paired_p(r['episode_stood'][n], r['stood']):.2g})"

    def saved_p(cells, n):
        p = f" (p {paired_p(cells[n]['kept'], cells['none']['kept']):.2g})" if cells[n]["falls"] else ""
        return saved_cell(cells[n]) + p

    text = [(f"Survival with the policy on these joints and the expert on the rest, for the whole episode "
             f"({result['solver']} N = {result['n']}, noise_scale 0, {result['episodes']} episodes, reset seeds "
             f"{result['seed']}-), with the exact McNemar p against the policy alone on the same episodes. "
             f"The expert alone survives {result['expert_survival']:.0%}.\n"),
            table(["joints the policy acts on", *rows],
                  [["all (the policy alone)", *(f"{r['survival']:.0%}" for r in rows.values())],
                   *([n, *(stood_cell(r, n) for r in rows.values())] for n in names)])]
    for k in result["takeover"]:
        saves = {m: r["fall_saves"][str(k)] for m, r in rows.items()}
        text += [(f"\nFrom {k} steps before each of the policy's falls (the env replayed there): the falls kept up "
                  f"to the time limit with the policy on these joints and the expert on the rest. 'none' is the "
                  f"expert's takeover; 'all' is the policy again; p: exact McNemar against 'none' on the same "
                  f"falls.\n"),
                 table(["joints the policy acts on", *rows],
                       [[n, *(saved_cell(c[n]) for c in saves.values())] for n in ("none", "all")]
                       + [[n, *(saved_p(c, n) for c in saves.values())] for n in names])]

    def errors(e):
        if e["abs"] is None:
            return ["-"] * len(joints)
        return [f"{a} ({s:+})" for a, s in zip(e["abs"], e["signed"], strict=True)]

    text += [("\nEach joint's error, the policy's action minus the expert's at the policy's own states: mean |error| "
              "(mean signed error), over the standing episodes and over the steps before its falls.\n"),
             table(["model", "steps", "step count", *joints],
                   [[m, w, e["steps"], *errors(e)] for m, r in rows.items() for w, e in r["errors"].items()])]
    return "\n".join(text)


SAME_SETTINGS = ("env_id", "expert", "episodes", "seed", "solver", "n", "joints", "groups", "takeover",
                 "expert_survival")


def combine(results: list[dict]) -> dict:
    """Several runs (other models, the same settings) as one result, each run's command kept."""
    for r in results[1:]:
        differ = [k for k in SAME_SETTINGS if r[k] != results[0][k]]
        if differ:
            raise ValueError(f"runs differ in {differ}: {[r[differ[0]] for r in results]}; expected the same settings")
    models = [m for r in results for m in r["rows"]]
    if len(set(models)) != len(models):
        raise ValueError(f"models {models}: a name is in two runs; expected distinct models")
    return {**{k: results[0][k] for k in SAME_SETTINGS},
            "models": {m: p for r in results for m, p in r["models"].items()}, "noise_scale": 0.0,
            "rows": {m: row for r in results for m, row in r["rows"].items()},
            "commands": [c for r in results for c in r.get("commands", [r["command"]])],
            "machine": results[0]["machine"], "date": max(r["date"] for r in results), "git": results[-1]["git"]}


def write(result: dict, out: Path) -> str:
    out.mkdir(parents=True, exist_ok=True)
    (out / "joints.json").write_text(json.dumps(result, indent=1) + "\n")
    plot(result["rows"], list(result["groups"]), tuple(result["takeover"]), result["expert_survival"], out / "joints.png")
    text = tables(result)
    (out / "table.md").write_text(text + "\n")
    return text


def _command(argv: list[str] | None) -> str:
    return "python benchmarks/fall_joints.py " + shlex.join(argv if argv is not None else sys.argv[1:])


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", action="append", default=[], metavar="NAME=CHECKPOINT", help="a policy; repeat")
    p.add_argument("--combine", nargs="+", type=Path, default=[], metavar="RUN",
                   help="instead of rolling out: these runs' --out folders (other models, the same settings) as one")
    p.add_argument("--expert", choices=sorted(ENV_IDS), help="the expert actor (required with --model)")
    p.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=300_000, help="first reset seed (onpolicy_gap's)")
    p.add_argument("--solver", default="euler")
    p.add_argument("--n", type=int, default=4, help="velocity evaluations per action")
    p.add_argument("--group", action="append", default=[], metavar="I,J,...",
                   help="action indices the policy acts on, the expert on the rest; repeat (default: each joint, "
                   "each leg, all but each joint)")
    p.add_argument("--takeover", type=int, nargs="*", default=list(TAKEOVER_AT),
                   help="share the action from this many steps before each fall (none: skip)")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    if bool(args.model) == bool(args.combine):
        p.error("give --model NAME=CHECKPOINT (repeat) to roll out, or --combine RUN ... to merge runs, not both")
    if args.combine:
        missing = [str(r) for r in args.combine if not (r / "joints.json").is_file()]
        if missing:
            p.error(f"--combine {missing}: no joints.json there; expected fall_joints.py --out folders")
        try:
            result = combine([json.loads((r / "joints.json").read_text()) for r in args.combine])
        except ValueError as exc:
            p.error(str(exc))
        result["commands"].append(_command(argv))
        print(write(result, args.out))
        return result
    if args.expert is None:
        p.error(f"--expert is required with --model; expected one of {sorted(ENV_IDS)}")
    models = checked_models(p, args)
    act_dim = len(JOINTS)
    try:
        groups = [parse_group(g, act_dim) for g in args.group] or default_groups(act_dim)
    except ValueError as exc:
        p.error(str(exc))
    if len(set(groups)) != len(groups):
        p.error(f"--group {args.group}; a group is given twice")
    if not (args.experts_dir / EXPERT_FILES[args.expert]).is_file():
        p.error(f"expert weights {args.experts_dir / EXPERT_FILES[args.expert]} not found")

    from tqdm import tqdm

    expert, expert_name = expert_actor(args.expert, args.experts_dir)
    env_id = ENV_IDS[args.expert]
    ks = tuple(sorted(set(args.takeover)))
    resets = [(args.seed + i, np.zeros((0, act_dim))) for i in range(args.episodes)]
    names = [group_name(g, act_dim) for g in groups]
    everything = tuple(range(act_dim))
    rows = {}
    with tqdm(total=len(models) * (1 + len(groups)), unit="run", desc="policy on joints") as bar:
        for model, checkpoint in models.items():
            rollouts = rollout_gaps(Path(checkpoint), env_id, expert, args.episodes, args.seed, args.solver, args.n)
            policy_act = load_actor(Path(checkpoint), env_id, args.solver, args.n)
            bar.update(1)
            row = {"survival": round(float(np.mean([not r.fell for r in rollouts])), 4),
                   "falls": int(sum(r.fell for r in rollouts)), "stood": outcomes([not r.fell for r in rollouts]),
                   "errors": joint_errors(rollouts, WINDOWS),
                   "episode_survival": {}, "episode_stood": {}, "fall_saves": {str(k): {} for k in ks}}
            # references at the fall: the expert on every joint (onpolicy_gap's takeover) and the policy on every
            # joint (its own fall again, if its action is the same in a batch of another size)
            for dims, name in [((), "none"), (everything, "all")] + list(zip(groups, names, strict=True)):
                actor, reference = mixed_actor(policy_act, expert, dims), dims in ((), everything)
                if not reference:  # the whole episode: the references' are the policy's and the expert's own
                    stood = takeovers(env_id, actor, resets)
                    row["episode_survival"][name] = round(float(np.mean(stood)), 4)
                    row["episode_stood"][name] = outcomes(stood)
                for k, cell in takeover_rates(env_id, actor, rollouts, ks).items():
                    row["fall_saves"][k][name] = cell
                if not reference:
                    bar.update(1)
            rows[model] = row
    expert_alone = round(float(np.mean(takeovers(env_id, expert, resets))), 4)

    result = {"env_id": env_id, "expert": expert_name, "models": models, "episodes": args.episodes,
              "seed": args.seed, "solver": args.solver, "n": args.n, "noise_scale": 0.0, "joints": list(JOINTS),
              "groups": {n: list(g) for n, g in zip(names, groups, strict=True)}, "takeover": list(ks),
              "expert_survival": expert_alone, "rows": rows,
              "command": _command(argv),
              "machine": machine(), "date": date.today().isoformat(), "git": git_rev()}
    print(write(result, args.out))
    return result


if __name__ == "__main__":
    main()
