"""Collects every eval_info.json of a benchmark folder into a CSV/JSON, a markdown table in the
paper's layout (reward (success %) per variant and N) and a plot of return and success vs N."""

from __future__ import annotations

import csv
import json
from collections import defaultdict
from pathlib import Path

from lerobot_djfm.bench.stats import mean_ci95, wilson_ci95
from lerobot_djfm.bench.tasks import PAPER, VARIANTS

VARIANT_ORDER = ("Diffusion", "FM", "FM-beta", "FM-DJ", "FM-DJbeta")
CSV_FIELDS = ("variant", "sampler", "solver", "n", "seed", "n_episodes", "avg_return", "avg_sum_reward", "pc_success", "wall_s")


def episode_return(overall: dict) -> float:
    """An eval's mean episode return: the envs' exact `avg_return` (LeRobot's avg_sum_reward adds one
    reward after an early end); avg_sum_reward for evals of other envs."""
    return float(overall.get("avg_return", overall["avg_sum_reward"]))


def collect(out: Path) -> list[dict]:
    """One row per evaluated (model, solver, N), with its per-episode returns and successes."""
    rows = []
    for path in sorted((out / "eval").glob("*/*/eval_info.json")):
        info = json.loads(path.read_text())
        meta = info.get("djfm_bench")
        if meta is None:
            continue
        overall = info["overall"]
        episodes = {"sum_rewards": [], "successes": []}
        for task in info.get("per_task", []):
            for key in episodes:
                episodes[key] += list(task.get("metrics", {}).get(key, []))
        extra = {k: v for k, v in overall.items() if isinstance(v, (int, float)) and k not in ("avg_return", "avg_sum_reward", "pc_success", "n_episodes")}
        rows.append({
            "variant": VARIANTS[(meta["sampler"], meta["solver"])], **meta,
            "n_episodes": overall["n_episodes"], "avg_sum_reward": overall["avg_sum_reward"],
            "avg_return": episode_return(overall),
            "pc_success": overall["pc_success"], "episodes": episodes, "extra": extra,
        })
    return rows


def summarize(rows: list[dict]) -> dict[tuple[str, int], dict]:
    """Per (variant, N): reward mean/sd/CI over seeds, success pooled over episodes with a Wilson CI."""
    groups: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for row in rows:
        groups[(row["variant"], row["n"])].append(row)
    cells = {}
    for key, group in groups.items():
        mean, sd, half = mean_ci95([r["avg_return"] for r in group])
        succ = [bool(s) for r in group for s in r["episodes"]["successes"]]
        lo, hi = wilson_ci95(sum(succ), len(succ)) if succ else (float("nan"), float("nan"))
        cells[key] = {
            "seeds": len(group), "episodes": len(succ), "reward_mean": mean, "reward_sd": sd, "reward_ci95": half,
            "success_pc": 100 * sum(succ) / len(succ) if succ else float("nan"),
            "success_sd_over_seeds": mean_ci95([r["pc_success"] for r in group])[1],
            "success_ci95": (100 * lo, 100 * hi),
            "extra": {k: mean_ci95([r["extra"][k] for r in group])[0] for k in group[0]["extra"] if all(k in r["extra"] for r in group)},
        }
    return cells


def _fmt_reward(x: float) -> str:
    return f"{x:,.0f}" if abs(x) >= 100 else f"{x:.2f}"


def _fmt_cell(cell: dict) -> str:
    sd = "" if cell["reward_sd"] != cell["reward_sd"] else f" ± {_fmt_reward(cell['reward_sd'])}"
    lo, hi = cell["success_ci95"]
    return f"{_fmt_reward(cell['reward_mean'])}{sd} ({cell['success_pc']:.1f}% [{lo:.0f}, {hi:.0f}])"


def markdown_table(task: str, cells: dict, n_values, plan: dict | None, rows: list[dict]) -> str:
    # Seeds and episode counts come from the finished runs, not the plan: a grid filled by several
    # partial invocations has one plan.json, the last one's.
    seeds = sorted({r["seed"] for r in rows})
    episodes = sorted({r["n_episodes"] for r in rows})
    lines = []
    if plan:
        lines.append(
            f"Task {plan['env']}; trained on the first {plan['train_episodes']} episodes ({plan['train_frames']} frames), "
            f"{plan['steps']} steps at batch {plan['batch_size']} (= {plan['epochs']} epochs), {plan.get('checkpoint', 'last checkpoint')}; "
            f"seeds {seeds}; {', '.join(map(str, episodes))} eval episodes per seed and cell "
            "(a cell without ± has one seed so far)."
            + (f" Simulated with MuJoCo {plan['versions']['mujoco']}." if "versions" in plan else "")
        )
        lines.append("")
    lines.append(
        "Cells: mean episode return (`avg_return`) ± sd over seeds (success % pooled over seeds x episodes "
        "[95% Wilson interval])."
    )
    lines.append("")
    lines += ["| method | " + " | ".join(f"N={n}" for n in n_values) + " |", "|---|" + "---|" * len(n_values)]
    for variant in VARIANT_ORDER:
        if any((variant, n) in cells for n in n_values):
            lines.append(f"| {variant} | " + " | ".join(_fmt_cell(cells[(variant, n)]) if (variant, n) in cells else "-" for n in n_values) + " |")
    paper = PAPER.get(task)
    if paper:
        lines += ["", "The paper's numbers (reward (success %)):", "",
                  "| method | " + " | ".join(f"N={n}" for n in n_values) + " |", "|---|" + "---|" * len(n_values)]
        for variant, values in paper.items():
            lines.append(f"| {variant} | " + " | ".join(f"{_fmt_reward(values[n][0])} ({values[n][1]}%)" if n in values else "-" for n in n_values) + " |")
    return "\n".join(lines) + "\n"


def plot(task: str, cells: dict, n_values, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(10, 4))
    for variant in VARIANT_ORDER:
        ns = [n for n in n_values if (variant, n) in cells]
        if not ns:
            continue
        c = [cells[(variant, n)] for n in ns]
        sd = [0.0 if x["reward_sd"] != x["reward_sd"] else x["reward_sd"] for x in c]
        ax_r.errorbar(ns, [x["reward_mean"] for x in c], yerr=sd, marker="o", capsize=3, label=variant)
        lo = [x["success_pc"] - x["success_ci95"][0] for x in c]
        hi = [x["success_ci95"][1] - x["success_pc"] for x in c]
        ax_s.errorbar(ns, [x["success_pc"] for x in c], yerr=[lo, hi], marker="o", capsize=3, label=variant)
    for ax, label in ((ax_r, "return (mean ± sd over seeds)"), (ax_s, "success % (95% Wilson)")):
        ax.set_xscale("log", base=2)
        ax.set_xticks(list(n_values), [str(n) for n in n_values])
        ax.set_xlabel("N (velocity evaluations per action)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax_s.legend()
    fig.suptitle(f"{task}: performance vs inference steps")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(out: Path, task: str, n_values) -> dict[str, Path]:
    """Writes results.csv, results.json, table.md and plot.png into `out`; returns their paths."""
    rows = collect(out)
    if not rows:
        raise FileNotFoundError(f"no finished evaluations under {out / 'eval'}")
    cells = summarize(rows)
    plan_path = out / "plan.json"
    plan = json.loads(plan_path.read_text()) if plan_path.is_file() else None
    paths = {name: out / name for name in ("results.csv", "results.json", "table.md", "plot.png")}
    with open(paths["results.csv"], "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS + ("extra",))
        writer.writeheader()
        for row in rows:
            writer.writerow({**{k: row.get(k) for k in CSV_FIELDS}, "extra": json.dumps(row["extra"])})
    paths["results.json"].write_text(json.dumps(
        {"plan": plan, "runs": rows, "cells": [{"variant": v, "n": n, **c} for (v, n), c in sorted(cells.items())]},
        indent=2))
    paths["table.md"].write_text(markdown_table(task, cells, n_values, plan, rows))
    plot(task, cells, n_values, paths["plot.png"])
    return paths
