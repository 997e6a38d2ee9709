"""The recipe ablation of issue #10: the paper's FM-DJbeta recipe vs one change at a time vs a final
recipe, each trained and evaluated by `djfm-bench` (lerobot-train / lerobot-eval) on the same data,
seeds and episodes, then one table per task.

    python benchmarks/ablation.py run walker2d --base runs/walker2d_30k --out runs/ablation_walker2d \\
        --seeds 0 --steps 30000 --eval-episodes 20 --rows ema wd0 sinusoidal
    python benchmarks/ablation.py report walker2d --base runs/walker2d_30k --out runs/ablation_walker2d

`--base` is a finished djfm-bench folder of the paper recipe (`configs/<task>_beta.json`) at the same
steps: its Beta models are the "paper" row (not retrained), its converted data is reused, and rows that
change only inference (jump_t) evaluate those same models. Every other row is one `djfm-bench run`
into `<out>/<row>` with its lerobot-train / lerobot-eval flags; finished cells are skipped on a rerun.
Cells are dense-jump (the recipe's solver) unless a row says otherwise.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_djfm.bench.report import collect, summarize
from lerobot_djfm.bench.tasks import N_VALUES, TASKS


@dataclass(frozen=True)
class Row:
    what: str
    train_args: tuple[str, ...] = ()
    eval_args: tuple[str, ...] = ()
    model: str = "beta"  # which djfm-bench model kind (configs/<task>_<model>.json)
    config: str | None = None  # another config file name in configs/ (a preset), instead of <task>_<model>.json
    retrain: bool = True  # False: evaluate the base folder's models with eval_args only

    def preset(self, task: str) -> Path:
        """The configs/ file this row starts from: its named preset, else the model kind's paper preset."""
        return Path(__file__).resolve().parents[1] / "configs" / f"{task}_{self.config or self.model}.json"


P = "--policy."
SAMPLE_N01 = f"{P}noise_scale=1.0"
ROWS: dict[str, Row] = {
    "paper": Row("the paper's recipe: Beta(0.2, 0.2) times, AdamW 1e-4, wd 1e-2, no EMA/schedule, horizon 1", retrain=False),
    "uniform": Row("uniform training times (FM-DJ)", model="uniform", retrain=False),
    "alpha0.5": Row("Beta(0.5, 0.5) training times", (f"{P}beta_alpha=0.5",)),
    "jump0.3": Row("jump_t = 0.3 (inference only)", eval_args=(f"{P}jump_t=0.3",), retrain=False),
    "jump0.7": Row("jump_t = 0.7 (inference only)", eval_args=(f"{P}jump_t=0.7",), retrain=False),
    "jump0.9": Row("jump_t = 0.9 (inference only)", eval_args=(f"{P}jump_t=0.9",), retrain=False),
    "wd0": Row("no weight decay (AdamW wd 0)", (f"{P}optimizer_weight_decay=0.0",)),
    "sinusoidal": Row("sinusoidal time embedding (32-d) instead of the scalar t", (f"{P}time_embedding=sinusoidal",)),
    "ema": Row("EMA of the weights, decay 0.999 (the averaged weights act)", (f"{P}ema_decay=0.999",)),
    "cosine": Row("cosine LR schedule, 1k warm-up steps, peak 3e-4 -> 1e-5",
                  (f"{P}scheduler=cosine", f"{P}scheduler_warmup_steps=1000", f"{P}optimizer_lr=0.0003",
                   f"{P}scheduler_min_lr=1e-05")),
    "dropout": Row("dropout 0.1 in the MLPs", (f"{P}dropout=0.1",)),
    "layernorm": Row("layer norm in the MLPs", (f"{P}layer_norm=true",)),
    "obsnoise": Row("Gaussian observation noise, std 0.05 (normalised units), training only", (f"{P}obs_noise_std=0.05",)),
    "chunk4": Row("action chunks of 4, temporal ensembling (coeff 0.01), a new chunk every step",
                  (f"{P}chunk_size=4", f"{P}n_action_steps=1", f"{P}temporal_ensemble_coeff=0.01")),
    # The recipe rows were measured sampling from N(0, I): they keep noise_scale 1 although the Walker2d
    # preset now samples with noise_scale 0 (found later, on the 312k-step models; docs/results.md).
    "recipe": Row("the final recipe (configs/<task>_recipe.json): uniform times + layer norm + EMA 0.999 + cosine 3e-4",
                  eval_args=(SAMPLE_N01,), model="uniform", config="recipe"),
    # second round: the recipe plus a change that was mixed in the first round's screening
    "recipe+wd0": Row("the final recipe without weight decay", (f"{P}optimizer_weight_decay=0.0",), (SAMPLE_N01,),
                      model="uniform", config="recipe"),
    "recipe+sinusoidal": Row("the final recipe with the sinusoidal time embedding", (f"{P}time_embedding=sinusoidal",),
                             (SAMPLE_N01,), model="uniform", config="recipe"),
}


def _bench(args, row_name: str, row: Row) -> list[str]:
    task = TASKS[args.task]
    out = args.out / row_name
    cmd = [str(Path(sys.executable).parent / "djfm-bench"), "run", args.task, "--out", str(out),
           "--seeds", *map(str, args.seeds), "--models", row.model, "--solvers", "dense_jump",
           "--n-values", *map(str, args.n_values), "--eval-episodes", str(args.eval_episodes),
           "--steps", str(args.steps), "--dataset-root", str(args.base / "data"), "--episodes", str(task.episodes)]
    if row.config:
        # djfm-bench reads <config-dir>/<task>_<model>.json: a folder holding the preset under that name
        cfg_dir = out / "config"
        cfg_dir.mkdir(parents=True, exist_ok=True)
        source = row.preset(args.task)
        if not source.is_file():
            raise FileNotFoundError(f"row {row_name!r} needs {source}")
        (cfg_dir / f"{args.task}_{row.model}.json").write_text(source.read_text())
        cmd += ["--config-dir", str(cfg_dir)]
    cmd += [f"--train-arg={a}" for a in row.train_args] + [f"--eval-arg={a}" for a in row.eval_args]
    return cmd


def run_rows(args) -> None:
    for name in args.rows:
        row = ROWS[name]
        if not row.retrain and not row.eval_args:
            continue  # read straight from the base folder
        out = args.out / name
        if not row.retrain:  # inference-only change: the base folder's trained models, new evaluations
            for seed in args.seeds:
                link = out / "train" / f"{row.model}_seed{seed}"
                target = (args.base / "train" / f"{row.model}_seed{seed}").resolve()
                if not (target / "DONE").is_file():
                    raise FileNotFoundError(f"row {name!r}: the base folder has no finished {target}")
                link.parent.mkdir(parents=True, exist_ok=True)
                if not link.exists():
                    link.symlink_to(target, target_is_directory=True)
        cmd = _bench(args, name, row)
        print(f"== {name}: {' '.join(cmd)}", flush=True)
        subprocess.run(cmd, check=True)


def _row_cells(args, name: str) -> dict:
    row = ROWS[name]
    folder = args.base if (not row.retrain and not row.eval_args) else args.out / name
    if not (folder / "eval").is_dir():
        return {}
    runs = [r for r in collect(folder) if r["sampler"] == row.model and r["solver"] == "dense_jump"
            and r["seed"] in args.seeds and r["n_episodes"] == args.eval_episodes]
    return {n: c for (v, n), c in summarize(runs).items()}


def _fmt(cell: dict | None) -> str:
    if cell is None:
        return "-"
    r = cell["reward_mean"]
    reward = f"{r:,.0f}" if abs(r) >= 100 else f"{r:.2f}"
    lo, hi = cell["success_ci95"]
    return f"{reward} ({cell['success_pc']:.0f}% [{lo:.0f}, {hi:.0f}])"


def report(args) -> None:
    table = {name: _row_cells(args, name) for name in args.rows}
    lines = [f"Task {args.task}: {args.steps} training steps, seeds {list(args.seeds)}, {args.eval_episodes} episodes per seed "
             "and cell, dense-jump solver, last checkpoint. Cells: mean return (success % [95% Wilson interval]); "
             "the last column is the mean success over the five N.", "",
             "| row | change | " + " | ".join(f"N={n}" for n in args.n_values) + " | mean success |",
             "|---|---|" + "---|" * (len(args.n_values) + 1)]
    csv_rows = []
    for name, cells in table.items():
        succ = [cells[n]["success_pc"] for n in args.n_values if n in cells]
        mean = f"{sum(succ) / len(succ):.0f}%" if len(succ) == len(args.n_values) else "-"
        lines.append(f"| {name} | {ROWS[name].what} | " + " | ".join(_fmt(cells.get(n)) for n in args.n_values) + f" | {mean} |")
        for n, c in cells.items():
            csv_rows.append({"row": name, "n": n, "seeds": c["seeds"], "episodes": c["episodes"], "reward_mean": c["reward_mean"],
                             "reward_sd": c["reward_sd"], "success_pc": c["success_pc"], "success_lo": c["success_ci95"][0],
                             "success_hi": c["success_ci95"][1]})
    args.out.mkdir(parents=True, exist_ok=True)
    name = args.table_name
    (args.out / f"{name}.md").write_text("\n".join(lines) + "\n")
    with open(args.out / f"{name}.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(csv_rows[0]) if csv_rows else ["row"])
        writer.writeheader()
        writer.writerows(csv_rows)
    (args.out / f"{name}.json").write_text(json.dumps(
        {"task": args.task, "steps": args.steps, "seeds": list(args.seeds), "eval_episodes": args.eval_episodes,
         "rows": {k: {"what": ROWS[k].what, "train_args": ROWS[k].train_args, "eval_args": ROWS[k].eval_args} for k in table},
         "cells": csv_rows}, indent=2))
    _plot(args, table)
    print((args.out / f"{name}.md").read_text())


def _plot(args, table: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = iter(plt.get_cmap("tab20").colors)  # 16 rows: tab10 would repeat colours
    for name, cells in table.items():
        ns = [n for n in args.n_values if n in cells]
        if not ns:
            continue
        style = {"lw": 2.5, "color": "k"} if name in ("paper", "recipe") else {"lw": 1, "alpha": 0.8, "color": next(colours)}
        ls = "--" if name == "paper" else "-"
        ax_r.plot(ns, [cells[n]["reward_mean"] for n in ns], ls, marker="o", label=name, **style)
        ax_s.plot(ns, [cells[n]["success_pc"] for n in ns], ls, marker="o", label=name, **style)
    for ax, label in ((ax_r, "return (mean over seeds)"), (ax_s, "success %")):
        ax.set_xscale("log", base=2)
        ax.set_xticks(list(args.n_values), [str(n) for n in args.n_values])
        ax.set_xlabel("N (velocity evaluations per action)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax_s.legend(fontsize=7, ncol=2)
    fig.suptitle(f"{args.task}: recipe ablation ({args.steps} steps, seeds {list(args.seeds)}, {args.eval_episodes} episodes)")
    fig.tight_layout()
    fig.savefig(args.out / f"{args.table_name}.png", dpi=110)
    plt.close(fig)


def add_tuned_row(tune_json: Path) -> None:
    """The "tuned" row: the base models evaluated at the jump_t that djfm-tune chose (its tune.json)."""
    tune = json.loads(tune_json.read_text())
    chosen = tune["chosen"]
    ROWS["tuned"] = Row(
        f"jump_t = {chosen['jump_t']:.3f} chosen by djfm-tune ({tune['method']} rule, held-out episodes; "
        f"it picked N = {chosen['num_inference_steps']})",
        eval_args=(f"{P}jump_t={chosen['jump_t']}",), retrain=False,
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=["run", "report"])
    p.add_argument("task", choices=sorted(TASKS))
    p.add_argument("--base", type=Path, required=True, help="finished djfm-bench folder of the paper recipe")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--rows", nargs="+", choices=[*ROWS, "tuned"], default=list(ROWS))
    p.add_argument("--tune-json", type=Path, help="a djfm-tune tune.json: adds the row 'tuned' (its jump_t)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--steps", type=int, default=30000)
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--n-values", type=int, nargs="+", default=list(N_VALUES))
    p.add_argument("--table-name", default="ablation", help="base name of the .md/.csv/.json/.png written into --out")
    args = p.parse_args(argv)
    if args.tune_json:
        add_tuned_row(args.tune_json)
    elif "tuned" in args.rows:
        p.error("row 'tuned' needs --tune-json")
    if not (args.base / "data" / "meta" / "info.json").is_file():
        p.error(f"--base {args.base} has no converted dataset (data/meta/info.json): run djfm-bench there first")
    if args.command == "run":
        run_rows(args)
    report(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
