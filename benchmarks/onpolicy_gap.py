"""Each policy's distance from the expert at its own states, on the way to its own falls (the simulator, no training).

`dagger_fit.py` measured the policies at the states their teacher visited and found that closeness to the expert
there does not rank them by survival. What a policy meets at test time is its own states. This rolls each model
out (the env steps its actions), asks the expert actor for its action at every visited state, and reports the
gap ||policy action - expert action|| (L2, both clipped to the env's bounds):

- over the episodes that stand (the env's time limit reached) and those that fall (the env terminated them);
- in the falls, by steps before the fall (1 = the last step), to see whether the gap rises ahead of a fall
  and from how far ahead: a few large errors that start a fall, or a slow drift;
- by the episode's own step, both groups, since the falls come mostly at steps 301-500 (fall_analysis.py);
- whether a fall was still recoverable: the env is replayed to the policy's state k steps before its fall and
  the expert acts from there; the share of falls it keeps up to the time limit says how far ahead a fall is
  decided, and a fall the expert cannot save from where the gap was still small is not the policy's late error;
- how long a policy's error holds (the cosine between its error vectors k steps apart), and the expert itself
  with noise of about the policies' gap added to its actions, drawn afresh each step, slowly varying, or held
  for the episode: whether an error of that size is fatal as noise, or only as a persistent bias.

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
from dataclasses import dataclass
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, table
from dagger_data import EXPERT_FILES, expert_actor

ENV_IDS = {"walker": "Walker2d-v5"}  # walker only: its data's recorded actions are the deterministic labels
BEFORE_FALL = (10, 50, 100, 200)  # bin edges in steps before the fall: 1-10, 11-50, 51-100, 101-200, 201-
EPISODE_STEPS = (100, 300, 500)  # bin edges in the episode's own steps: 1-100, 101-300, 301-500, 501-
TAKEOVER = (10, 25, 50, 100, 200)  # steps before a fall at which the expert takes over
EXPERT_NOISE = (0.025, 0.05, 0.1, 0.2)  # per-dimension sd of the noise added to the expert's actions
NOISE_RHO = (0.0, 0.98, 1.0)  # its step-to-step correlation: fresh each step, a time constant of ~50 steps, a bias
LAGS = (1, 10, 50, 200)  # steps apart at which an error's persistence is measured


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


def persistence(errors: list[np.ndarray], lags: tuple[int, ...]) -> dict[str, float | None]:
    """Mean cosine between an episode's error vectors `lag` steps apart, per lag: 0 for noise drawn afresh at
    every step, 1 for an error held the same (a bias). Zero vectors are left out of the pairs."""
    out = {}
    for lag in lags:
        cosines = []
        for e in errors:
            a, b = e[:-lag], e[lag:]
            na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
            ok = (na > 0) & (nb > 0)
            cosines.append((a[ok] * b[ok]).sum(1) / (na[ok] * nb[ok]))
        pooled = np.concatenate(cosines) if cosines else np.zeros(0)
        out[str(lag)] = round(float(pooled.mean()), 4) if len(pooled) else None
    return out


def summarize(gaps: list[np.ndarray], fell: list[bool]) -> dict:
    """Survival and the gap's means: standing episodes, falls, falls by steps before the fall, both by step."""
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


@dataclass
class Rollout:
    """One episode of a policy: its reset seed, the actions the env stepped, its error at each step, a fall or not."""

    seed: int
    stepped: np.ndarray  # (T, act_dim)
    error: np.ndarray  # (T, act_dim): the policy's action minus the expert's
    fell: bool

    @property
    def gap(self) -> np.ndarray:
        return np.linalg.norm(self.error, axis=1)


def rollout_gaps(checkpoint: Path, env_id: str, relabel, episodes: int, seed: int, solver: str, n: int,
                 batch: int = 25, bar=None) -> list[Rollout]:
    """The policy's episodes on reset seeds seed, seed + 1, ..., each with its error against the expert at its steps."""
    import gymnasium as gym

    from datasets_prep.rollouts import env_family, load_policy, rollout_batch

    env = gym.make(env_id)
    obs_shape, act_shape = env.observation_space.shape, env.action_space.shape
    env.close()
    policy = load_policy(checkpoint, obs_shape, act_shape)
    policy.config.solver, policy.config.num_inference_steps, policy.config.noise_scale = solver, n, 0.0
    family, out = env_family(env_id), []
    for start in range(0, episodes, batch):
        seeds = list(range(seed + start, seed + min(start + batch, episodes)))
        done, stepped = rollout_batch(policy, env_id, family, seeds, seed + start, relabel)
        out += [Rollout(s, a, a - ep.actions, bool(ep.terminated))
                for s, ep, a in zip(seeds, done, stepped, strict=True)]
        if bar is not None:
            bar.update(len(seeds))
    return out


def takeovers(env_id: str, expert, starts: list[tuple[int, np.ndarray]], horizon: int | None = None,
              lengths: list[int] | None = None) -> list[bool]:
    """Whether the expert, handed each (reset seed, actions so far) state, keeps the walker up to the time limit.

    Each env replays its recorded actions (MuJoCo is deterministic, so it is at the policy's state), then the
    expert acts until the env ends it; all envs step together so the expert is called once per step (on every
    env's state, the ended ones' last). `lengths`, if given, receives each env's count of expert steps."""
    from datasets_prep.rollouts import env_family, step_running
    from lerobot_djfm.envs.wrappers import make_state_env

    family = env_family(env_id)
    envs = [make_state_env(env_id, family, horizon=horizon, render=False) for _ in starts]
    try:
        obs, ended = [], [None] * len(envs)
        for i, (env, (seed, prefix)) in enumerate(zip(envs, starts, strict=True)):
            o = env.reset(seed=seed)[0]["agent_pos"]
            for action in prefix:
                o, _, terminated, truncated, _ = env.step(action)
                o = o["agent_pos"]
                if terminated or truncated:  # the prefix already ended it: nothing left to take over
                    raise ValueError(f"reset seed {seed}: the episode ended within its {len(prefix)} replayed steps")
            obs.append(o)
        obs = np.stack(obs)
        low, high = envs[0].action_space.low, envs[0].action_space.high
        counts = [0] * len(envs)  # expert steps per env
        while any(e is None for e in ended):
            action = np.clip(expert(obs.astype(np.float64)), low, high)
            for i, _, _ in step_running(envs, obs, ended, action):
                counts[i] += 1
    finally:
        for env in envs:
            env.close()
    if lengths is not None:
        lengths += counts
    return [not fell for fell in ended]


def ar_noise(sd: float, rho: float, rng: np.random.Generator):
    """Draws n_0 ~ N(0, sd^2), then n_t = rho n_(t-1) + sqrt(1 - rho^2) N(0, sd^2): every draw has sd `sd`."""
    held = None

    def draw(shape: tuple[int, ...]) -> np.ndarray:
        nonlocal held
        fresh = rng.normal(0.0, sd, size=shape)
        held = fresh if held is None else rho * held + np.sqrt(1.0 - rho**2) * fresh
        return held

    return draw


def noisy_expert(env_id: str, expert, resets: list[tuple[int, np.ndarray]], sd: float, rho: float = 0.0,
                 seed: int = 0) -> dict:
    """Survival of the expert with noise of sd `sd` added to each action dimension (an error of a known size, against
    the policies' own), and the noise's mean L2. The noise is AR(1), n_t = rho n_(t-1) + sqrt(1 - rho^2) sd e_t:
    rho 0 draws it afresh at every step, rho 1 holds one draw for the whole episode (a bias), and between them
    its cosine k steps apart is about rho^k."""
    noise, sizes = ar_noise(sd, rho, np.random.default_rng(seed)), []

    def act(obs):
        action = expert(obs)
        step = noise(action.shape)
        sizes.append(np.linalg.norm(step, axis=1))
        return action + step

    lengths = []
    stood = takeovers(env_id, act, resets, lengths=lengths)
    return {"survival": round(float(np.mean(stood)), 4),
            "noise_l2": round(float(np.concatenate(own_rows(sizes, lengths)).mean()), 4)}


def state_error_expert(env_id: str, expert, resets: list[tuple[int, np.ndarray]], sd: float, mean: np.ndarray,
                       scale: np.ndarray, seed: int = 0) -> dict:
    """Survival of the expert with an error that is a fixed function of the state, sd * W z (z the state standardised
    by `mean` and `scale`, W a random (act_dim, obs_dim) matrix with rows of unit norm): the same error wherever the
    same state comes back, as a policy's is, and unlike noise. Reports the error's mean L2 and its persistence."""
    rng, errors = np.random.default_rng(seed), []
    w = None

    def act(obs):
        nonlocal w
        action = expert(obs)
        if w is None:
            w = rng.normal(size=(action.shape[1], obs.shape[1]))
            w /= np.linalg.norm(w, axis=1, keepdims=True)
        error = sd * ((obs - mean) / scale) @ w.T
        errors.append(error)
        return action + error

    lengths = []
    stood = takeovers(env_id, act, resets, lengths=lengths)
    own = own_rows(errors, lengths)
    return {"survival": round(float(np.mean(stood)), 4),
            "error_l2": round(float(np.linalg.norm(np.concatenate(own), axis=1).mean()), 4),
            "persistence": persistence(own, (1, 10, 50))}


def expert_state_stats(env_id: str, expert, resets: list[tuple[int, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean and sd of the states the expert visits from these resets (to standardise a state error)."""
    seen = []

    def act(obs):
        seen.append(obs.copy())
        return expert(obs)

    lengths = []
    takeovers(env_id, act, resets, lengths=lengths)
    states = np.concatenate(own_rows(seen, lengths))
    return states.mean(0), states.std(0) + 1e-8


def own_rows(per_call: list[np.ndarray], lengths: list[int]) -> list[np.ndarray]:
    """Each env's own rows of a record kept per call (one (n_envs, ...) array per call): env i's first `lengths[i]`
    calls. Once an env has ended, the calls still pass it its last state; those rows are not its steps."""
    stacked = np.stack(per_call)
    return [stacked[:n, i] for i, n in enumerate(lengths)]


def takeover_rates(env_id: str, expert, rollouts: list[Rollout], before: tuple[int, ...]) -> dict[str, dict]:
    """For each k in `before`: of the falls longer than k steps, the share the expert saves from k steps before
    (`kept`: each such fall's outcome in order, 1 saved, for paired tests)."""
    out = {}
    for k in before:
        starts = [(r.seed, r.stepped[:len(r.stepped) - k]) for r in rollouts if r.fell and len(r.stepped) > k]
        saved = takeovers(env_id, expert, starts) if starts else []
        out[str(k)] = {"falls": len(starts), "saved": int(sum(saved)), "kept": outcomes(saved)}
    return out


def outcomes(stood: list[bool]) -> str:
    """Per-episode outcomes as a compact string, '1' for stood (or saved), '0' for fell."""
    return "".join("1" if s else "0" for s in stood)


def plot(rows: dict[str, dict], rollouts: dict[str, list[Rollout]], out: Path, window: int = 300) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [3, 2]})
    for k, (name, episodes) in enumerate(rollouts.items()):
        falls = [r.gap[::-1][:window] for r in episodes if r.fell]
        color = f"C{k}"
        if falls:
            sums, counts = np.zeros(window), np.zeros(window)
            for g in falls:
                sums[:len(g)] += g
                counts[:len(g)] += 1
            curve = np.convolve(sums / np.maximum(counts, 1), np.ones(5) / 5, mode="same")
            ax.plot(np.arange(1, window + 1), curve, color=color, label=f"{name}: {len(falls)} falls of {len(episodes)}")
        if rows[name]["stand_mean"] is not None:
            ax.axhline(rows[name]["stand_mean"], color=color, ls="--", lw=0.8)
        takeover = rows[name].get("takeover", {})
        ks = [int(b) for b, t in takeover.items() if t["falls"]]
        if ks:
            bx.plot(ks, [100 * takeover[str(b)]["saved"] / takeover[str(b)]["falls"] for b in ks], "o-", color=color)
    ax.set_xlim(window, 1)
    ax.set_xlabel("steps before the fall (5-step mean)")
    ax.set_ylabel("||policy action - expert action||")
    ax.set_title("The gap at each policy's own states; dashed: its episodes that stand", fontsize=10)
    ax.legend(fontsize=7)
    bx.set_xscale("log")
    ticks = sorted({int(b) for row in rows.values() for b in row.get("takeover", {})})
    bx.set_xticks(ticks, [str(t) for t in ticks])
    bx.minorticks_off()
    bx.invert_xaxis()
    bx.set_xlabel("the expert takes over this many steps before the fall")
    bx.set_ylabel("falls it saves (%)")
    bx.set_ylim(-3, 103)
    bx.set_title("Still recoverable?", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def checked_models(p: argparse.ArgumentParser, args) -> dict[str, str]:
    """--model NAME=CHECKPOINT as {name: checkpoint}, with --episodes and --takeover checked (p.error names a bad one)."""
    models = dict(m.split("=", 1) for m in args.model if "=" in m)
    if len(models) != len(args.model) or not all(models):
        p.error("--model takes NAME=CHECKPOINT with distinct names")
    for path in map(Path, models.values()):
        if not (path / "config.json").is_file():
            p.error(f"{path} is not a pretrained_model folder: no config.json there")
    if args.episodes < 1:
        p.error(f"--episodes {args.episodes}; expected an integer >= 1")
    if any(k < 1 for k in args.takeover):
        p.error(f"--takeover {args.takeover}; expected step counts >= 1")
    return models


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", action="append", required=True, metavar="NAME=CHECKPOINT", help="a policy; repeat")
    p.add_argument("--expert", choices=sorted(ENV_IDS), required=True)
    p.add_argument("--experts-dir", type=Path, default=Path("/work/shared/experts"))
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=300_000, help="first reset seed (the DAgger rollouts' seeds)")
    p.add_argument("--solver", default="euler")
    p.add_argument("--n", type=int, default=4, help="velocity evaluations per action")
    p.add_argument("--takeover", type=int, nargs="*", default=list(TAKEOVER),
                   help="hand each fall to the expert this many steps before it (none: skip)")
    p.add_argument("--expert-noise", type=float, nargs="*", default=list(EXPERT_NOISE),
                   help="also roll the expert out with N(0, sd^2) added to each action dimension, per sd (none: skip)")
    p.add_argument("--noise-rho", type=float, nargs="+", default=list(NOISE_RHO),
                   help="the expert noise's step-to-step correlation, each in [0, 1] (0: fresh each step, 1: a bias)")
    p.add_argument("--state-error", type=float, nargs="*", default=[],
                   help="also roll the expert out with a random fixed linear function of the state added, per sd")
    p.add_argument("--state-error-draws", type=int, default=3, help="random functions per sd")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    models = checked_models(p, args)
    if any(not sd > 0 for sd in args.expert_noise):
        p.error(f"--expert-noise {args.expert_noise}; expected standard deviations > 0")
    if any(not sd > 0 for sd in args.state_error) or args.state_error_draws < 1:
        p.error(f"--state-error {args.state_error} with --state-error-draws {args.state_error_draws}; expected "
                "standard deviations > 0 and at least 1 draw")
    if any(not 0.0 <= rho <= 1.0 for rho in args.noise_rho):
        p.error(f"--noise-rho {args.noise_rho}; expected correlations in [0, 1]")
    if not (args.experts_dir / EXPERT_FILES[args.expert]).is_file():
        p.error(f"expert weights {args.experts_dir / EXPERT_FILES[args.expert]} not found")

    from tqdm import tqdm

    relabel, expert_name = expert_actor(args.expert, args.experts_dir)
    env_id = ENV_IDS[args.expert]
    rows, rollouts = {}, {}
    with tqdm(total=args.episodes * len(models), unit="episode", desc="rollouts") as bar:
        for name, checkpoint in models.items():
            rollouts[name] = rollout_gaps(Path(checkpoint), env_id, relabel, args.episodes, args.seed, args.solver,
                                          args.n, bar=bar)
            rows[name] = summarize([r.gap for r in rollouts[name]], [r.fell for r in rollouts[name]])
            # the error's persistence where the policy walks: the standing episodes (a fall's own turn is not a bias)
            rows[name]["persistence"] = persistence([r.error for r in rollouts[name] if not r.fell], LAGS)
    before = tuple(sorted(set(args.takeover)))
    resets = [(args.seed + i, np.zeros((0, 1))) for i in range(args.episodes)]  # the expert from each reset
    expert_alone = None
    if before:
        for name in tqdm(models, desc="takeovers", unit="model"):
            rows[name]["takeover"] = takeover_rates(env_id, relabel, rollouts[name], before)
        expert_alone = round(float(np.mean(takeovers(env_id, relabel, resets))), 4)
    settings = [(sd, rho) for rho in args.noise_rho for sd in args.expert_noise]
    noisy = {f"sd {sd:g}, rho {rho:g}": {"sd": sd, "rho": rho, **noisy_expert(env_id, relabel, resets, sd, rho)}
             for sd, rho in tqdm(settings, desc="noisy expert")}
    state_errors = {}
    if args.state_error:
        mean, scale = expert_state_stats(env_id, relabel, resets)
        for sd in tqdm(args.state_error, desc="state errors"):
            for draw in range(args.state_error_draws):
                state_errors[f"sd {sd:g}, draw {draw}"] = {
                    "sd": sd, "draw": draw, **state_error_expert(env_id, relabel, resets, sd, mean, scale, seed=draw)}

    args.out.mkdir(parents=True, exist_ok=True)
    result = {"env_id": env_id, "expert": expert_name, "models": models, "episodes": args.episodes,
              "seed": args.seed, "solver": args.solver, "n": args.n, "noise_scale": 0.0, "rows": rows,
              "expert_survival": expert_alone, "noisy_expert": noisy, "state_error_expert": state_errors,
              "command": "python benchmarks/onpolicy_gap.py " + shlex.join(argv if argv is not None else sys.argv[1:]),
              "machine": machine(), "date": date.today().isoformat(), "git": git_rev()}
    (args.out / "gap.json").write_text(json.dumps(result, indent=1) + "\n")
    plot(rows, rollouts, args.out / "gap.png")
    fall_bins, step_bins = bin_names(BEFORE_FALL), bin_names(EPISODE_STEPS)

    def saved_cell(t):
        return "-" if not t["falls"] else f"{t['saved']} of {t['falls']} ({t['saved'] / t['falls']:.0%})"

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
    if before:
        text += [(f"\nThe expert takes over each fall k steps before it (the env replayed to that state); falls it keeps "
                  f"up to the time limit, of the falls longer than k. The expert alone on the same reset seeds: "
                  f"{expert_alone:.0%} survive.\n"),
                 table(["model", *(f"k = {k}" for k in before)],
                       [[n, *(saved_cell(r["takeover"][str(k)]) for k in before)] for n, r in rows.items()])]
    text += [("\nHow long a policy's error holds where it walks (its standing episodes): the mean cosine between its "
              "error vectors (its action minus the expert's) k steps apart; noise drawn afresh each step gives 0, "
              "a held bias 1.\n"),
             table(["model", *(f"k = {k}" for k in LAGS)],
                   [[n, *(r["persistence"][str(k)] for k in LAGS)] for n, r in rows.items()])]
    if noisy:
        text += [("\nThe expert with Gaussian noise added to its every action (each dimension, the sd below; then "
                  "clipped), the same reset seeds: how large an error of each kind the expert's gait stands. rho is "
                  "the noise's step-to-step correlation (0: drawn afresh each step; 0.98: a time constant of about 50 "
                  "steps; 1: one draw held for the episode, a bias).\n"),
                 table(["noise sd", "rho", "mean L2 of the noise", "survival"],
                       [[f"{v['sd']:g}", f"{v['rho']:g}", v["noise_l2"], f"{v['survival']:.0%}"]
                        for v in noisy.values()])]
    if state_errors:
        text += [("\nThe expert with an error that is a fixed random linear function of the state (sd x W z, z the "
                  "state standardised by the expert's own states, W's rows of unit norm; one W per draw), the same "
                  "reset seeds: the same error wherever the same state comes back.\n"),
                 table(["sd", "draw", "mean L2 of the error", "its cosine 1 / 10 / 50 steps apart", "survival"],
                       [[f"{v['sd']:g}", v["draw"], v["error_l2"],
                         " / ".join(str(v["persistence"][k]) for k in ("1", "10", "50")), f"{v['survival']:.0%}"]
                        for v in state_errors.values()])]
    (args.out / "table.md").write_text("\n".join(text) + "\n")
    print("\n".join(text))
    return result


if __name__ == "__main__":
    main()
