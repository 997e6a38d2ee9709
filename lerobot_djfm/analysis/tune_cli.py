"""djfm-tune: choose the dense-jump solver's jump_t and N for a trained djfm checkpoint, and write them into it.

    djfm-tune outputs/walker_fmdjb/checkpoints/last/pretrained_model --dataset-root examples/walker2d_expert_8ep \\
        --repo-id local/walker2d_expert_8ep --heldout-episodes 2 --out outputs/tune_walker
    djfm-tune outputs/walker_fmdjb/checkpoints/last/pretrained_model --method rollouts --task walker2d \\
        --episodes 20 --metric return --out outputs/tune_walker_rollouts

On the held-out frames (the last K episodes, as djfm-analyze; normalised with the checkpoint's own
processors), from a0 ~ N(0, I) (--seed) per frame:
  1. along 64-step Euler paths (--path-steps), the field's Jacobian norm ||d v / d a_t||_F per t (exact,
     or --jacobian hutchinson) and how fast the velocity changes along the path;
  2. jump_t (--method jacobian, default): the last t in [--t-min, --t-max] before the mean Jacobian
     norm first exceeds --ratio (default 2) x its mean over t <= --early-t: the dense part stops
     where the field gets stiff and the solver jumps over the rest. --method error: the jump_t of
     a 0.05 grid with the lowest held-out action MSE averaged over the N >= 2 of --n-values;
  3. N: at that jump_t, the held-out action MSE (normalised units, the same a0 for every N) for each
     N of --n-values; the smallest N within --tolerance (relative, default 2%) of the best is chosen.
--method rollouts (needs --task, not the dataset flags): LeRobot's own eval of the checkpoint for N = 1
and each --jump-values x N >= 2 of --n-values (default 1 2 4 16 64), --episodes validation episodes
each, seeded from --validation-seed (default 900000, far from djfm-bench's test seeds 100000 + s);
score = success % or mean return (--metric). jump_t: the highest score averaged over N >= 2 (ties:
nearest 0.5); N: the smallest whose score is >= best - tolerance x |best|. Finished cells are
reused on a rerun (same weights, episodes, seed), so an interrupted tune resumes.
Then config.json gets solver=dense_jump, jump_t and num_inference_steps (atomically; the first
rewrite keeps the original as config.json.orig; --dry-run leaves the checkpoint untouched), and
--out gets tune.json (profile, errors per N, choice, rule, settings) and tune.png.
train_config.json is not changed: it is what --resume=true reads to continue training.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import sys
from pathlib import Path

import torch

from lerobot_djfm.analysis import autotune, rollouts
from lerobot_djfm.analysis.heldout import (
    check_training_split,
    checkpoint_type,
    dataset_keys,
    load_djfm_policy,
    load_frames,
    normalised_frames,
    split_episodes,
)
from lerobot_djfm.bench.runner import VALIDATION_SEED_BASE
from lerobot_djfm.bench.tasks import N_VALUES, TASKS

log = logging.getLogger("djfm-tune")
DEFAULT_N_VALUES = [1, 2, 4, 8, 16, 32, 64]
ROLLOUT_N_VALUES = list(N_VALUES)  # the benchmark's budgets: one lerobot-eval each
ROLLOUT_JUMP_VALUES = [0.3, 0.5, 0.7]
ERROR_RULE_CANDIDATES = [round(0.05 * i, 2) for i in range(1, 20)]
REQUIRED_FILES = ("config.json", "model.safetensors", "policy_preprocessor.json", "policy_postprocessor.json")
BACKUP_NAME = "config.json.orig"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="djfm-tune", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path, help="a djfm pretrained_model folder (config.json, model.safetensors, processors)")
    p.add_argument("--dataset-root", type=Path, help="the LeRobotDataset folder (jacobian / error rules)")
    p.add_argument("--repo-id", help="its repo id, e.g. local/walker2d_expert_8ep (jacobian / error rules)")
    p.add_argument("--heldout-episodes", type=int, metavar="K", help="hold out the last K episodes (jacobian / error rules)")
    p.add_argument("--out", type=Path, required=True, help="folder for tune.json and tune.png")
    p.add_argument("--method", choices=autotune.METHODS, default="jacobian",
                   help="jump_t from the Jacobian-norm profile (default), the held-out action error, or validation rollouts")
    p.add_argument("--task", choices=sorted(TASKS), help="rollouts rule: the benchmark task whose env the checkpoint acts in")
    p.add_argument("--episodes", type=int, default=20, help="rollouts rule: validation episodes per cell (default 20)")
    p.add_argument("--jump-values", type=float, nargs="+", default=ROLLOUT_JUMP_VALUES,
                   help="rollouts rule: candidate jump_t (default 0.3 0.5 0.7)")
    p.add_argument("--metric", choices=rollouts.METRICS, default="success",
                   help="rollouts rule: success %% (default) or mean episode return")
    p.add_argument("--validation-seed", type=int, default=VALIDATION_SEED_BASE,
                   help=f"rollouts rule: episode i of every cell is seeded this + i (default {VALIDATION_SEED_BASE})")
    p.add_argument("--eval-batch-size", type=int, default=10, help="rollouts rule: envs per lerobot-eval vector env")
    p.add_argument("--eval-arg", action="append", default=[], help="rollouts rule: extra lerobot-eval flag (repeatable)")
    p.add_argument("--ratio", type=float, default=2.0, help="jacobian rule: stiffness threshold, x the early mean (> 1; default 2)")
    p.add_argument("--early-t", type=float, default=0.1, help="jacobian rule: the early part is t <= this (default 0.1)")
    p.add_argument("--t-min", type=float, default=0.05, help="earliest jump_t allowed (default 0.05)")
    p.add_argument("--t-max", type=float, default=0.95, help="latest jump_t allowed (default 0.95)")
    p.add_argument("--path-steps", type=int, default=64, help="Euler steps of the fine path the profile follows (default 64)")
    p.add_argument("--jacobian", choices=autotune.JACOBIAN_ESTIMATORS, default="exact",
                   help="exact Frobenius norm (D forward-mode products) or a Hutchinson estimate")
    p.add_argument("--probes", type=int, default=16, help="Rademacher probes per point for --jacobian hutchinson (default 16)")
    p.add_argument("--n-values", type=int, nargs="+", default=None,
                   help="budgets N to compare (default 1 2 4 8 16 32 64; rollouts rule 1 2 4 16 64)")
    p.add_argument("--tolerance", type=float, default=0.02,
                   help="smallest N within this relative distance of the best N's error / score (default 0.02)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise a0 (and of Hutchinson probes)")
    p.add_argument("--max-frames", type=int, default=None, metavar="M", help="use M evenly spaced held-out frames (default: all)")
    p.add_argument("--dry-run", action="store_true", help="write tune.json / tune.png only; leave the checkpoint untouched")
    return p


def check_args(args) -> str | None:
    """The first bad flag, named with its value and what is allowed (None when all are fine)."""
    finite = {k: getattr(args, k) for k in ("ratio", "early_t", "t_min", "t_max", "tolerance")}
    for name, value in finite.items():
        if not math.isfinite(value):
            return f"--{name.replace('_', '-')} must be a finite number, got {value}"
    if not args.ratio > 1.0:
        return f"--ratio must be > 1 (a stiffness increase over the early part), got {args.ratio}"
    try:
        autotune.check_window(args.t_min, args.t_max, args.early_t)
    except ValueError:
        if not 0.0 < args.t_min < args.t_max < 1.0:
            return f"--t-min and --t-max must satisfy 0 < t-min < t-max < 1, got {args.t_min} and {args.t_max}"
        return f"--early-t must be in [0, --t-max={args.t_max}), got {args.early_t}"
    if args.path_steps < 4:
        return f"--path-steps must be an integer >= 4, got {args.path_steps}"
    if not any(args.t_min - 1e-9 <= i / args.path_steps <= args.t_max + 1e-9 for i in range(args.path_steps)):
        return f"--path-steps {args.path_steps} puts no path time in [{args.t_min}, {args.t_max}]: use more steps"
    if args.probes < 1:
        return f"--probes must be an integer >= 1, got {args.probes}"
    bad_n = [n for n in args.n_values if n < 1]
    if bad_n or len(set(args.n_values)) != len(args.n_values):
        return f"--n-values must be distinct integers >= 1, got {args.n_values}"
    if args.method == "error" and max(args.n_values) < 2:
        return f"--method error needs an N >= 2 in --n-values (N = 1 does not depend on jump_t), got {args.n_values}"
    if args.tolerance < 0:
        return f"--tolerance must be >= 0 (relative to the best N's error), got {args.tolerance}"
    if args.method == "rollouts":
        if args.task is None:
            return "--method rollouts needs --task (the env the checkpoint acts in): one of " + ", ".join(sorted(TASKS))
        bad_jump = [j for j in args.jump_values if not 0.0 < j < 1.0]
        if bad_jump or len(set(args.jump_values)) != len(args.jump_values):
            return f"--jump-values must be distinct numbers in (0, 1), got {args.jump_values}"
        if args.episodes < 1:
            return f"--episodes must be >= 1, got {args.episodes}"
        if args.eval_batch_size < 1:
            return f"--eval-batch-size must be >= 1, got {args.eval_batch_size}"
        return None
    missing = [flag for flag, value in (("--dataset-root", args.dataset_root), ("--repo-id", args.repo_id),
                                        ("--heldout-episodes", args.heldout_episodes)) if value is None]
    if missing:
        return f"--method {args.method} needs {', '.join(missing)} (the held-out data it measures the field on)"
    if args.heldout_episodes < 1:
        return f"--heldout-episodes must be >= 1, got {args.heldout_episodes}"
    if args.max_frames is not None and args.max_frames < 1:
        return f"--max-frames must be >= 1, got {args.max_frames}"
    return None


def check_checkpoint(checkpoint: Path) -> None:
    """Refuses what is not a djfm pretrained_model folder, naming the missing file or the type found."""
    if not checkpoint.is_dir():
        raise FileNotFoundError(f"checkpoint folder {checkpoint} does not exist")
    if not (checkpoint / "config.json").is_file() and (checkpoint / "pretrained_model" / "config.json").is_file():
        raise FileNotFoundError(f"{checkpoint} has no config.json; it looks like a LeRobot checkpoint: pass {checkpoint / 'pretrained_model'}")
    missing = [name for name in REQUIRED_FILES if not (checkpoint / name).is_file()]
    if missing:
        raise FileNotFoundError(f"{checkpoint} lacks {', '.join(missing)}: expected a djfm pretrained_model folder with "
                                f"{', '.join(REQUIRED_FILES)} (the processors hold the normalisation stats)")
    try:
        policy_type = checkpoint_type(checkpoint)
    except json.JSONDecodeError as err:
        raise ValueError(f"config.json in {checkpoint} is not valid JSON ({err})") from err
    if policy_type != "djfm":
        raise ValueError(f"{checkpoint} is a {policy_type!r} checkpoint; djfm-tune tunes the solver of a 'djfm' checkpoint")


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_solver_config(checkpoint: Path, jump_t: float, num_steps: int) -> dict:
    """Sets solver/jump_t/num_inference_steps in config.json (tmp + os.replace), keeping the
    pre-tune file as config.json.orig the first time, then checks the checkpoint loads and carries
    them; if it does not, the previous config.json is put back."""
    from lerobot_djfm import DenseJumpFlowPolicy

    path = checkpoint / "config.json"
    previous = path.read_bytes()
    backup = checkpoint / BACKUP_NAME
    if not backup.exists():
        tmp = backup.with_name(backup.name + ".tmp")
        shutil.copy2(path, tmp)
        os.replace(tmp, backup)
        log.info("kept the original config as %s", backup)
    config = json.loads(previous)
    config.update(solver="dense_jump", jump_t=float(jump_t), num_inference_steps=int(num_steps))
    _atomic_write(path, (json.dumps(config, indent=4) + "\n").encode())
    try:
        cfg = DenseJumpFlowPolicy.from_pretrained(checkpoint).config
        got = (cfg.solver, cfg.jump_t, cfg.num_inference_steps)
        if got != ("dense_jump", float(jump_t), int(num_steps)):
            raise ValueError(f"the rewritten checkpoint loads with solver/jump_t/N = {got}")
    except Exception:
        _atomic_write(path, previous)
        raise
    return {"config": str(path), "backup": str(backup)}


def _evenly(mask: torch.Tensor, max_frames: int | None) -> torch.Tensor:
    """The mask restricted to `max_frames` evenly spaced True positions (all of them when None)."""
    idx = torch.nonzero(mask).flatten()
    if max_frames is None or idx.numel() <= max_frames:
        return mask
    keep = idx[torch.linspace(0, idx.numel() - 1, max_frames).round().long()]
    out = torch.zeros_like(mask)
    out[keep] = True
    return out


def tune(args) -> dict:
    """Everything but the writing: the profile, the rule's choice, the error table."""
    keys = dataset_keys(args.dataset_root, args.repo_id)
    frames, episode_index = load_frames(args.dataset_root, args.repo_id, keys)
    train_eps, heldout_eps = split_episodes(episode_index, args.heldout_episodes)
    split_note = check_training_split(args.checkpoint, args.dataset_root, train_eps, heldout_eps)
    log.info("split: train episodes %s, held out %s (%s)", train_eps, heldout_eps, split_note)
    policy = load_djfm_policy(args.checkpoint, "djfm-tune tunes the solver of a 'djfm' checkpoint")
    cfg = policy.config
    if cfg.chunk_size != 1:
        raise ValueError(f"{args.checkpoint} predicts chunks of {cfg.chunk_size} actions; djfm-tune compares single "
                         "actions with the held-out frame's (chunk_size 1 expected)")
    for key, feature in {**cfg.input_features, **cfg.output_features}.items():
        if key not in frames:
            raise ValueError(f"{args.repo_id} has no '{key}' column, which {args.checkpoint} reads (its dataset "
                             f"columns: {sorted(frames)})")
        if frames[key].shape[-1] != feature.shape[0]:
            raise ValueError(f"'{key}' has {frames[key].shape[-1]} values per frame in {args.repo_id} but "
                             f"{feature.shape[0]} in {args.checkpoint}: not the data it was trained on")
    policy.requires_grad_(False)
    held_mask = _evenly(torch.isin(episode_index, torch.tensor(heldout_eps)), args.max_frames)
    state, target = normalised_frames(policy, frames, held_mask)
    # the start points the policy acts from: noise_scale x N(0, I) (predict_action_chunk)
    a0 = cfg.noise_scale * torch.randn(target.shape, generator=torch.Generator().manual_seed(args.seed)).to(target)
    log.info("%d held-out frames, action dim %d, normalised with the checkpoint's processors; start noise x %g",
             target.shape[0], target.shape[1], cfg.noise_scale)
    model = policy.model
    with torch.no_grad():
        feature = model.encode_obs(state)

    def velocity(a, t):
        return model.velocity(a, t, feature)

    def integrate(x0, grid):  # the policy's own solver loop
        return model.integrate(x0, feature, grid, sized=cfg.shortcut_solver)

    def progress(i, total):
        if i % max(1, total // 4) == 0 or i == total:
            log.info("profile: %d/%d path steps", i, total)

    profile = autotune.path_profile(velocity, a0, args.path_steps, args.jacobian, args.probes, args.seed, progress)
    rows = autotune.summarize_profile(profile)
    result = {"train_episodes": train_eps, "heldout_episodes": heldout_eps, "heldout_frames": int(target.shape[0]),
              "action_dim": int(target.shape[1]), "split_check": split_note, "noise_scale": cfg.noise_scale,
              "previous": {"solver": cfg.solver, "jump_t": cfg.jump_t, "num_inference_steps": cfg.num_inference_steps},
              "profile": rows}
    level = [r["jacobian_mean"] for r in rows]
    jac_rule = autotune.choose_jump_t(profile["t"], level, args.ratio, args.early_t, args.t_min, args.t_max)
    result["jacobian_rule"] = jac_rule
    if args.method == "jacobian":
        jump_t = jac_rule["jump_t"]
        if jac_rule["clamped"]:
            log.warning("the Jacobian norm %s: jump_t clamped to --%s", "never reaches the threshold before t_max"
                        if jac_rule["clamped"] == "t_max" else "exceeds the threshold before t_min", jac_rule["clamped"].replace("_", "-"))
    else:
        cands = [c for c in ERROR_RULE_CANDIDATES if args.t_min - 1e-9 <= c <= args.t_max + 1e-9] or [args.t_min, args.t_max]
        log.info("error rule: %d candidate jump_t x N in %s", len(cands), [n for n in args.n_values if n >= 2])
        by_error = autotune.choose_jump_t_by_error(integrate, a0, target, cands, args.n_values)
        jump_t = by_error["jump_t"]
        result["error_rule"] = {"scores": [{"jump_t": c, "mean_mse": s} for c, s in by_error["scores"].items()],
                                "jump_t": jump_t}
    log.info("jump_t = %.6g (%s rule; Jacobian reference %.4g, threshold %.4g, first above at t = %s)", jump_t,
             args.method, jac_rule["reference"], jac_rule["threshold"],
             "never" if jac_rule["first_exceed_t"] is None else f"{jac_rule['first_exceed_t']:.4g}")
    errors = autotune.sample_errors(integrate, a0, target, sorted(args.n_values), jump_t)
    for n, e in errors.items():
        log.info("N = %d: held-out MSE %.6g", n, e)
    num_steps = autotune.choose_n(errors, args.tolerance)
    result["errors"] = [{"n": n, "mse": e} for n, e in errors.items()]
    result["chosen"] = {"solver": "dense_jump", "jump_t": jump_t, "num_inference_steps": num_steps}
    return result


def tune_by_rollouts(args) -> dict:
    """The rollouts rule: validation scores of every (jump_t, N) cell, then the choice."""
    config = json.loads((args.checkpoint / "config.json").read_text())
    previous = {k: config.get(k) for k in ("solver", "jump_t", "num_inference_steps")}
    cells = rollouts.rollout_cells(args.jump_values, args.n_values)
    log.info("rollouts rule: %d cells x %d validation episodes on %s", len(cells), args.episodes, TASKS[args.task].env_task)
    table = rollouts.run_cells(args.checkpoint, TASKS[args.task], cells, args.out / "rollouts", args.episodes,
                               args.validation_seed, args.eval_batch_size, args.eval_arg, log.info)
    key = rollouts.METRIC_KEYS[args.metric]
    rule = autotune.choose_by_rollouts({cell: r[key] for cell, r in table.items()}, args.tolerance)
    for (jump_t, n), r in table.items():
        log.info("jump_t=%g N=%d: success %.1f%%, return %.6g%s", jump_t, n, r["pc_success"], r["avg_return"],
                 " (reused)" if r["reused"] else "")
    return {
        "previous": previous, "metric": args.metric,
        "validation_episodes": {"per_cell": args.episodes, "seeds": [args.validation_seed, args.validation_seed + args.episodes - 1]},
        "rollouts": [{"jump_t": j, "n": n, **{k: v for k, v in r.items() if k != "reused"}} for (j, n), r in table.items()],
        "rollout_rule": {"jump_scores": [{"jump_t": j, "mean_score": v} for j, v in rule["jump_scores"].items()]},
        "chosen": {"solver": "dense_jump", "jump_t": rule["jump_t"], "num_inference_steps": rule["num_inference_steps"]},
    }


RULES = {
    "rollouts": ("jump_t: the candidate of jump_values with the highest validation score (success % or mean return) "
                 "averaged over the N >= 2 of n_values; ties: the one nearest 0.5"),
    "rollouts_n": "N: the smallest N of n_values whose validation score at jump_t is >= best - tolerance x |best|",
    "jacobian": ("jump_t: the last path time t in [t_min, t_max] before the mean over frames of ||dv/da_t||_F first "
                 "exceeds ratio x its mean over t <= early_t (the dense part stops where the field gets stiff)"),
    "error": ("jump_t: the candidate of 0.05..0.95 (within [t_min, t_max]) with the lowest held-out action MSE "
              "averaged over the N >= 2 of n_values"),
    "n": "N: the smallest N of n_values whose held-out action MSE at jump_t is <= (1 + tolerance) x the best",
}


def plot_rollouts(result: dict, args, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chosen, key = result["chosen"], rollouts.METRIC_KEYS[args.metric]
    rows = result["rollouts"]
    single = [r for r in rows if r["n"] == 1]
    fig, ax = plt.subplots(figsize=(5.6, 3.9))
    jumps = sorted({r["jump_t"] for r in rows if r["n"] >= 2})
    for i, j in enumerate(jumps):
        line = single + sorted((r for r in rows if r["n"] >= 2 and r["jump_t"] == j), key=lambda r: r["n"])
        ax.plot([r["n"] for r in line], [r[key] for r in line], "o-", color=plt.cm.viridis(0.85 * i / max(1, len(jumps) - 1)),
                label=f"jump_t = {j:g}")
    pick = next(r for r in rows if r["n"] == chosen["num_inference_steps"] and (r["n"] == 1 or r["jump_t"] == chosen["jump_t"]))
    ax.plot([pick["n"]], [pick[key]], "o", ms=13, mfc="none", color="k",
            label=f"chosen: jump_t = {chosen['jump_t']:g}, N = {chosen['num_inference_steps']}")
    ax.set_xscale("log", base=2)
    ns = sorted({r["n"] for r in rows})
    ax.set_xticks(ns, [str(n) for n in ns])
    ax.set_xlabel("N (velocity evaluations)")
    ax.set_ylabel("validation success %" if args.metric == "success" else "validation mean return")
    ax.set_title(f"{args.episodes} validation episodes per cell (seeds from {args.validation_seed})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(str(args.checkpoint), fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot(result: dict, args, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, chosen = result["profile"], result["chosen"]
    t = [r["t"] for r in rows]
    panels = 4 if "error_rule" in result else 3
    fig, axes = plt.subplots(1, panels, figsize=(4.6 * panels, 3.8))
    ax = axes[0]
    ax.plot(t, [r["jacobian_mean"] for r in rows], color="#2878B5", lw=2, label=r"mean $\|\partial v/\partial a_t\|_F$")
    ax.fill_between(t, [r["jacobian_q25"] for r in rows], [r["jacobian_q75"] for r in rows], color="#2878B5", alpha=0.15)
    ideal = [math.sqrt(result["action_dim"]) / (1 - x) for x in t]
    ax.plot(t, ideal, color="grey", lw=1, ls=":", label=r"$\sqrt{D}/(1-t)$ (one-action field)")
    rule = result["jacobian_rule"]
    ax.axhline(rule["threshold"], color="#E07B39", lw=1, ls="--", label=f"{args.ratio:g} x early mean")
    ax.axvspan(0, args.early_t, color="grey", alpha=0.1)
    ax.set_ylim(0, max(max(r["jacobian_q75"] for r in rows), rule["threshold"]) * 1.15 + 1e-9)
    ax.set_title("Jacobian norm along the paths")
    ax = axes[1]
    ax.plot(t, [r["path_change_mean"] for r in rows], color="#3A923A", lw=2, label=r"mean $\|\Delta v\|/\Delta t$")
    ax.fill_between(t, [r["path_change_q25"] for r in rows], [r["path_change_q75"] for r in rows], color="#3A923A", alpha=0.15)
    ax.set_title("velocity change along the paths")
    for ax in axes[:2]:
        ax.axvline(chosen["jump_t"], color="k", lw=1.2, label=f"jump_t = {chosen['jump_t']:.3g}")
        ax.set_xlabel("t")
        ax.set_xlim(0, 1)
        ax.legend(fontsize=7)
    ax = axes[2]
    ns, mse = [e["n"] for e in result["errors"]], [e["mse"] for e in result["errors"]]
    ax.plot(ns, mse, "o-", color="#2878B5")
    ax.axhline(min(mse) * (1 + args.tolerance), color="#E07B39", lw=1, ls="--", label=f"best x {1 + args.tolerance:g}")
    ax.plot([chosen["num_inference_steps"]], [dict(zip(ns, mse))[chosen["num_inference_steps"]]], "o", ms=11, mfc="none",
            color="k", label=f"N = {chosen['num_inference_steps']}")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("N (velocity evaluations)")
    ax.set_ylabel("held-out action MSE (normalised)")
    ax.set_title(f"dense jump at {chosen['jump_t']:.3g}")
    ax.legend(fontsize=7)
    if panels == 4:
        ax = axes[3]
        scores = result["error_rule"]["scores"]
        ax.plot([s["jump_t"] for s in scores], [s["mean_mse"] for s in scores], "o-", color="#7A4EAB")
        ax.axvline(chosen["jump_t"], color="k", lw=1.2)
        ax.set_xlabel("jump_t")
        ax.set_title("error rule: mean MSE over N >= 2")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{args.checkpoint}: {result['heldout_frames']} held-out frames of {args.repo_id}", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _log_progress() -> None:
    """Progress lines on stderr for this command's logger (the lerobot import may already have
    configured the root logger at WARNING, which would hide them)."""
    if not any(getattr(h, "_djfm_tune", False) for h in log.handlers):
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(message)s"))
        handler._djfm_tune = True
        log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.n_values is None:  # the default depends on the method: each rollout budget costs a lerobot-eval
        args.n_values = list(ROLLOUT_N_VALUES if args.method == "rollouts" else DEFAULT_N_VALUES)
    problem = check_args(args)
    if problem:
        parser.error(problem)
    _log_progress()
    try:
        check_checkpoint(args.checkpoint)
        by_rollouts = args.method == "rollouts"
        result = tune_by_rollouts(args) if by_rollouts else tune(args)
        written = None if args.dry_run else write_solver_config(args.checkpoint, result["chosen"]["jump_t"],
                                                                 result["chosen"]["num_inference_steps"])
    except (ValueError, FileNotFoundError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    settings = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    if by_rollouts:
        where = {"task": args.task, "env": f"{TASKS[args.task].env_type}/{TASKS[args.task].env_task}"}
        rule = {"jump_t": RULES["rollouts"], "n": RULES["rollouts_n"]}
    else:
        where = {"dataset_root": str(args.dataset_root), "repo_id": args.repo_id, "space": "the checkpoint's normalised action space"}
        rule = {"jump_t": RULES[args.method], "n": RULES["n"]}
    summary = {"checkpoint": str(args.checkpoint), **where, "method": args.method, "rule": rule, "settings": settings,
               **result, "written": written}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tune.json").write_text(json.dumps(summary, indent=2))
    (plot_rollouts if by_rollouts else plot)(result, args, args.out / "tune.png")
    chosen = result["chosen"]
    print(f"jump_t = {chosen['jump_t']:g}, num_inference_steps = {chosen['num_inference_steps']} "
          f"(was solver={result['previous']['solver']}, jump_t={result['previous']['jump_t']:g}, "
          f"num_inference_steps={result['previous']['num_inference_steps']})")
    for r in result.get("rollouts", []):
        print(f"  jump_t = {r['jump_t']:g}, N = {r['n']:>3}: validation success {r['pc_success']:.1f}%, return {r['avg_return']:.6g}")
    for e in result.get("errors", []):
        print(f"  N = {e['n']:>3}: held-out MSE {e['mse']:.6g}")
    if written:
        print(f"wrote {written['config']} (original kept as {written['backup']})")
    else:
        print("dry run: the checkpoint is unchanged")
    print("\n".join(str(args.out / n) for n in ("tune.json", "tune.png")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
