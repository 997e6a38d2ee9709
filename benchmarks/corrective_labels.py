"""How close `djfm-prep --corrective`'s simulator labels are to what the expert itself does off its path.

The corrective copies label a perturbed expert state with the correction that returns the simulator to
the expert's state `horizon` steps later. Whether such a label teaches the policy the expert's feedback
can be checked here, where the expert actor is at hand (../shared/experts): at each perturbed state s'
compare the label with the expert's own action there, a_E(s'). The baseline is the expert's recorded
action a_t at the unperturbed state, which is the label observation-noise training uses. The expert only
scores the labels; it makes none of them.

    python benchmarks/corrective_labels.py --minari-id djfm/walker2d/expert-v0 --episodes 8 \
        --expert /work/shared/experts/walker2d_tqc.npz --out docs/results/corrective_labels
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, table  # noqa: E402
from check_experts import walker_tqc  # noqa: E402

from datasets_prep.corrective import Simulator, corrective_action, error_weights, recover_state  # noqa: E402


def label_quality(obs, actions, expert, sim: Simulator, noise: float, horizon: int, std, rng) -> dict:
    """Scores of the corrective labels at perturbed copies of the given steps, against the expert there.

    `obs` (n, horizon + 1, obs_dim) and `actions` (n, horizon, act_dim) are windows of expert data.
    """
    weights = error_weights(std)
    to_label, to_recorded, cosines, sizes, saturated, expert_saturated, ratios = [], [], [], [], [], [], []
    near_bound = lambda a: np.mean(np.abs(a) >= 0.99 * np.maximum(np.abs(sim.low), np.abs(sim.high)))
    for o, a in zip(obs, actions, strict=True):
        state = recover_state(sim, o[0], a[0], o[1])
        if state is None:
            continue
        qpos, qvel = sim.perturb(*state, noise * std * rng.standard_normal(len(std)))
        label, r, r0 = corrective_action(sim, qpos, qvel, a, o[horizon], weights)
        a_e = np.clip(expert(sim.observe(qpos, qvel), 0), sim.low, sim.high)
        change, response = label - a[0], a_e - a[0]
        to_label.append(np.sum((label - a_e) ** 2))
        to_recorded.append(np.sum(response**2))
        cosines.append(change @ response / max(np.linalg.norm(change) * np.linalg.norm(response), 1e-12))
        sizes.append(np.linalg.norm(change) / max(np.linalg.norm(response), 1e-12))
        saturated.append(near_bound(label))
        expert_saturated.append(near_bound(a[0]))
        ratios.append(np.linalg.norm(r) / max(np.linalg.norm(r0), 1e-12))
    return {
        "noise": noise,
        "horizon": horizon,
        "labels": len(to_label),
        # 1 - E|label - a_E|^2 / E|a_t - a_E|^2: above 0 the label is nearer the expert than a_t is
        "explained": float(1 - np.sum(to_label) / np.sum(to_recorded)),
        "rms_label_to_expert": float(np.sqrt(np.mean(to_label))),
        "rms_recorded_to_expert": float(np.sqrt(np.mean(to_recorded))),
        "cosine": float(np.mean(cosines)),
        "size_ratio": float(np.median(sizes)),
        "saturated": float(np.mean(saturated)),
        "expert_saturated": float(np.mean(expert_saturated)),
        "error_ratio": float(np.mean(ratios)),
    }


def windows(episodes, horizon: int, every: int):
    """(obs, actions) windows starting every `every` steps, each with a target `horizon` steps ahead."""
    obs, act = [], []
    for e in episodes:
        for t in range(0, len(e.actions) - horizon, every):
            obs.append(e.observations[t : t + horizon + 1])
            act.append(e.actions[t : t + horizon])
    return np.array(obs, dtype=np.float64), np.array(act, dtype=np.float64)


def write_outputs(rows: list[dict], out: Path, meta: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    head = [
        "noise",
        "horizon",
        "labels",
        "explained",
        "rms label - expert",
        "rms a_t - expert",
        "cosine",
        "size ratio",
        "saturated (a_t)",
        "error left",
    ]
    cells = [
        [
            r["noise"],
            r["horizon"],
            r["labels"],
            f"{r['explained']:.2f}",
            f"{r['rms_label_to_expert']:.3f}",
            f"{r['rms_recorded_to_expert']:.3f}",
            f"{r['cosine']:.2f}",
            f"{r['size_ratio']:.2f}",
            f"{100 * r['saturated']:.0f}% ({100 * r['expert_saturated']:.0f}%)",
            f"{100 * r['error_ratio']:.0f}%",
        ]
        for r in rows
    ]
    lines = [
        table(head, cells),
        "",
        (
            "At a perturbed expert state s' (noise x each observation dim's std): a_E(s') is the expert actor's "
            "action there, a_t the recorded action at the unperturbed state, the label djfm-prep --corrective's. "
            "explained: 1 - E|label - a_E|^2 / E|a_t - a_E|^2 (above 0: the label is nearer the expert than a_t; "
            "below 0: further). cosine: mean cosine of (label - a_t) with (a_E - a_t). size ratio: median "
            "|label - a_t| / |a_E - a_t|. saturated: label dims within 1% of an action bound (in brackets: "
            "a_t's). error left: the weighted "
            "state error at the target after the label, over that after a_t."
        ),
        "",
        f"Command: `{meta['command']}`",
        f"Date: {meta['date']}; machine: {meta['machine']}; git {meta['git']}",
    ]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    (out / "results.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    fig, ax = plt.subplots(figsize=(6, 4))
    for noise in sorted({r["noise"] for r in rows}):
        sub = [r for r in rows if r["noise"] == noise]
        ax.plot(
            [r["horizon"] for r in sub], [r["explained"] for r in sub], marker="o", label=f"noise {noise:g}"
        )
    ax.axhline(0, color="grey", linewidth=1)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("--corrective-horizon (steps)")
    ax.set_ylabel("explained: 1 - E|label - a_E|² / E|a_t - a_E|²")
    ax.set_title("Walker2d: simulator labels against the expert's own action")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minari-id", default="djfm/walker2d/expert-v0")
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--expert", type=Path, default=Path("/work/shared/experts/walker2d_tqc.npz"))
    p.add_argument("--env", default="Walker2d-v5")
    p.add_argument("--noise", type=float, nargs="+", default=[0.02, 0.05, 0.1])
    p.add_argument("--horizons", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    p.add_argument("--every", type=int, default=20, help="label one step in this many")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    import minari
    from tqdm import tqdm

    if not args.expert.is_file():
        raise SystemExit(f"error: expert weights {args.expert} not found; expected a walker2d_*.npz actor")
    expert = walker_tqc(dict(np.load(args.expert)))
    data = sorted(minari.load_dataset(args.minari_id).iterate_episodes(), key=lambda e: int(e.id))
    data = data[: args.episodes]
    std = np.concatenate([e.observations[:-1] for e in data]).std(axis=0)
    sim = Simulator(args.env)
    rows = []
    for noise, horizon in tqdm([(n, h) for n in args.noise for h in args.horizons], desc="settings"):
        obs, act = windows(data, horizon, args.every)
        rng = np.random.default_rng(args.seed)
        rows.append(label_quality(obs, act, expert, sim, noise, horizon, std, rng))
    meta = {
        "command": "python benchmarks/corrective_labels.py " + shlex.join(argv or sys.argv[1:]),
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "git": git_rev(),
        "minari_id": args.minari_id,
        "episodes": args.episodes,
        "expert": args.expert.name,
    }
    write_outputs(rows, args.out, meta)
    print((args.out / "table.md").read_text())


if __name__ == "__main__":
    main()
