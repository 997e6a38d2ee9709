"""djfm-analyze: the paper's Fig. 2 for trained djfm checkpoints on a dataset's held-out episodes.

    djfm-analyze outputs/uniform/checkpoints/last/pretrained_model outputs/beta/checkpoints/last/pretrained_model \\
        --labels uniform beta --dataset-root examples/walker2d_expert_8ep --repo-id local/walker2d_expert_8ep \\
        --heldout-episodes 2 --out docs/analysis_walker2d

Split: the last K episodes of the dataset are held out (the field is evaluated on their frames); the
other episodes are the training episodes, whose actions are the nearest-neighbour pool. The models
must not have been trained on the held-out episodes: when a checkpoint's train_config.json names this
dataset, its episode list is checked against the split. Everything runs in each model's normalised
space (its own saved normaliser): a0 ~ N(0, I) there, a1 and the pool are the normalised actions.
The same a0 per frame is used for every t and every model. Writes velocity_field.csv (model, t, n, mean,
sd and quartiles of each cosine, % of frames with cos_knn > cos_expert), velocity_field.png (one panel
per model: both cosines, mean and interquartile band; a last panel: that % for every model) and
summary.json (the split, the checks, the settings).
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import sys
from pathlib import Path

import torch

from lerobot_djfm.analysis.heldout import (
    check_training_split,
    dataset_keys,
    load_djfm_policy,
    load_frames,
    normalised_frames,
    normaliser_stats,
    split_episodes,
)
from lerobot_djfm.analysis.velocity_field import KNN_QUERIES, check_t_grid, field_cosines, nearest_rows, summarize

log = logging.getLogger("djfm-analyze")
DEFAULT_T_GRID = [round(0.05 * i, 2) for i in range(21)]
CSV_FIELDS = ("model", "t", "n", "cos_expert_mean", "cos_expert_sd", "cos_expert_q25", "cos_expert_q75",
              "cos_knn_mean", "cos_knn_sd", "cos_knn_q25", "cos_knn_q75", "knn_closer_pc")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="djfm-analyze", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+", type=Path, help="djfm pretrained_model folders (with their processors)")
    p.add_argument("--labels", nargs="+", help="one name per checkpoint for the CSV and plot (default: folder names)")
    p.add_argument("--dataset-root", type=Path, required=True, help="the LeRobotDataset folder")
    p.add_argument("--repo-id", required=True, help="its repo id, e.g. local/walker2d_expert_8ep")
    p.add_argument("--heldout-episodes", type=int, required=True, metavar="K", help="hold out the last K episodes")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--t-grid", type=float, nargs="+", default=DEFAULT_T_GRID, help="times in [0, 1] (default 0, 0.05, .., 1)")
    p.add_argument("--knn-query", choices=KNN_QUERIES, default="a_t",
                   help="nearest training action to a_t (the point where v is evaluated; default) or to a1")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise a0")
    return p


def analyze_checkpoint(checkpoint: Path, frames, episode_index, train_eps, heldout_eps, t_grid, knn_query, seed):
    """Cosine rows for one checkpoint, plus what was checked about it."""
    from lerobot.utils.constants import ACTION

    policy = load_djfm_policy(checkpoint, "djfm-analyze reads a djfm velocity field")
    cfg = policy.config
    if cfg.chunk_size != 1:
        raise ValueError(f"{checkpoint} predicts chunks of {cfg.chunk_size}: the analysis is for horizon 1")
    train_mask = torch.isin(episode_index, torch.tensor(train_eps))
    held_mask = torch.isin(episode_index, torch.tensor(heldout_eps))
    state, a1 = normalised_frames(policy, frames, held_mask)
    _, train_actions = normalised_frames(policy, frames, train_mask)
    stats = normaliser_stats(policy)[ACTION]
    raw_train = frames[ACTION][train_mask]
    stats_match = bool(
        torch.allclose(torch.as_tensor(stats["mean"]).float(), raw_train.mean(0), rtol=1e-3, atol=1e-4)
        and torch.allclose(torch.as_tensor(stats["std"]).float(), raw_train.std(0, unbiased=False), rtol=1e-3, atol=1e-4)
    )
    a0 = torch.randn(a1.shape, generator=torch.Generator().manual_seed(seed)).to(a1)
    with torch.no_grad():
        model = policy.model  # its velocity (an action-predicting network's output is not one)
        cosines = field_cosines(lambda a, t, s: model.velocity(a, t, model.encode_obs(s)), state, a1, a0,
                                train_actions, t_grid, knn_query)
    # How far the held-out actions are from the training set, against the noise-to-action distance:
    # when the first is small, a_knn - a0 and a1 - a0 are nearly the same direction late in t.
    nn_distance = (a1 - train_actions[nearest_rows(a1, train_actions)]).norm(dim=1)
    info = {"checkpoint": str(checkpoint), "time_sampling": cfg.time_sampling,
            "action_stats_match_training_episodes": stats_match,
            "median_heldout_to_nearest_training_action": round(float(nn_distance.median()), 4),
            "median_noise_to_heldout_action": round(float((a1 - a0).norm(dim=1).median()), 4)}
    if not stats_match:
        log.warning("%s: its action normaliser stats differ from the training episodes' (trained on other data?)", checkpoint)
    return summarize(t_grid, cosines), info


def plot(rows_by_model: dict[str, list[dict]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(rows_by_model)
    fig, axes = plt.subplots(1, n + 1, figsize=(4.4 * (n + 1), 3.8), squeeze=False)
    curves = (("cos_expert", r"$\cos(v_\theta,\ a_1 - a_0)$: held-out expert", "#2878B5"),
              ("cos_knn", r"$\cos(v_\theta,\ a_{knn} - a_0)$: nearest training", "#E07B39"))
    for ax, (label, rows) in zip(axes[0][:n], rows_by_model.items(), strict=True):
        t = [r["t"] for r in rows]
        for key, name, color in curves:
            ax.plot(t, [r[f"{key}_mean"] for r in rows], color=color, lw=2, label=name)
            ax.fill_between(t, [r[f"{key}_q25"] for r in rows], [r[f"{key}_q75"] for r in rows], color=color, alpha=0.15)
        ax.set_title(label)
        ax.set_ylabel("cosine (mean, interquartile band)")
        ax.set_ylim(min(0.0, *(r["cos_knn_q25"] for r in rows), *(r["cos_expert_q25"] for r in rows)) - 0.02, 1.02)
    axes[0][0].legend(loc="lower left", fontsize=8)
    share = axes[0][n]
    for label, rows in rows_by_model.items():
        share.plot([r["t"] for r in rows], [r["knn_closer_pc"] for r in rows], lw=2, label=label)
    share.axhline(50, color="grey", lw=0.8, ls="--")
    share.set_title("closer to the nearest training action")
    share.set_ylabel(r"% of frames with $\cos_{knn} > \cos_{expert}$")
    share.set_ylim(0, 100)
    share.legend(fontsize=8)
    for ax in axes[0]:
        ax.set_xlabel("t")
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    labels = args.labels or [c.resolve().parent.parent.parent.name if c.name == "pretrained_model" else c.name for c in args.checkpoints]
    if len(labels) != len(args.checkpoints) or len(set(labels)) != len(labels):
        parser.error(f"--labels needs one distinct name per checkpoint ({len(args.checkpoints)}), got {labels}")
    try:
        check_t_grid(args.t_grid)
    except ValueError as err:
        parser.error(str(err))
    try:
        keys = dataset_keys(args.dataset_root, args.repo_id)
        frames, episode_index = load_frames(args.dataset_root, args.repo_id, keys)
        train_eps, heldout_eps = split_episodes(episode_index, args.heldout_episodes)
        rows_by_model, models = {}, []
        for label, checkpoint in zip(labels, args.checkpoints, strict=True):
            split_note = check_training_split(checkpoint, args.dataset_root, train_eps, heldout_eps)
            rows, info = analyze_checkpoint(checkpoint, frames, episode_index, train_eps, heldout_eps,
                                            args.t_grid, args.knn_query, args.seed)
            rows_by_model[label] = rows
            models.append({"label": label, **info, "split_check": split_note})
            log.info("%s: %s", label, split_note)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1

    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "velocity_field.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        writer.writeheader()
        for label, rows in rows_by_model.items():
            for row in rows:
                writer.writerow({"model": label, **{k: (round(v, 6) if isinstance(v, float) else v) for k, v in row.items()}})
    summary = {
        "dataset_root": str(args.dataset_root), "repo_id": args.repo_id,
        "train_episodes": train_eps, "heldout_episodes": heldout_eps,
        "train_frames": int(torch.isin(episode_index, torch.tensor(train_eps)).sum()),
        "heldout_frames": int(torch.isin(episode_index, torch.tensor(heldout_eps)).sum()),
        "space": "each model's normalised action space", "knn": f"exact Euclidean 1-NN of {args.knn_query} among the training actions",
        "t_grid": list(args.t_grid), "seed": args.seed, "models": models,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    plot(rows_by_model, args.out / "velocity_field.png",
         f"{args.repo_id}: held-out episodes {heldout_eps} ({summary['heldout_frames']} frames), kNN of {args.knn_query} "
         f"over episodes {train_eps[0]}..{train_eps[-1]}")
    print(f"{'model':>12} {'t':>5} {'cos_expert':>11} {'cos_knn':>9} {'knn>expert %':>13}")
    for label, rows in rows_by_model.items():
        for r in rows:
            print(f"{label:>12} {r['t']:5.2f} {r['cos_expert_mean']:11.3f} {r['cos_knn_mean']:9.3f} {r['knn_closer_pc']:13.1f}")
    print("\n".join(str(args.out / n) for n in ("velocity_field.csv", "velocity_field.png", "summary.json")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
