"""Does djfm-tune's rollouts rule pick a better (jump_t, N) than the paper's default? Measured on test episodes.

    python benchmarks/tune_rollouts.py --bench docs/results/ablation_walker2d/recipe --task walker2d \\
        --metric return --out runs/tune_rollouts/walker2d_recipe

For every trained djfm model of a djfm-bench folder (train/<model>_seed<s>/, its last checkpoint):
  1. `djfm-tune --method rollouts --dry-run` chooses jump_t and N on validation episodes (seeds
     900000 + i; the checkpoint is not touched);
  2. the choice is scored on the benchmark's own test episodes (seeds 100000 + s + i, as many as the
     bench used): the bench's dense-jump cell when the choice is jump_t = the model's own and that
     cell exists, else one lerobot-eval run.
Then summary.md / summary.json: per model and on average, the test score of the tuned choice against
the paper's default (jump_t 0.5, N = 4), the mean over the bench's N and the best bench N in
hindsight (which selects on the test episodes: an upper bound, not a method).
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine  # noqa: E402

from lerobot_djfm.analysis import tune_cli  # noqa: E402
from lerobot_djfm.analysis.rollouts import METRIC_KEYS, dense_jump_args, scores  # noqa: E402
from lerobot_djfm.bench.runner import (  # noqa: E402
    TEST_SEED_BASE, finished_cell, lerobot_eval_command, numbered_checkpoints, run_cell,
)
from lerobot_djfm.bench.tasks import TASKS  # noqa: E402

log = logging.getLogger("tune_rollouts")
DEFAULT_N = 4  # DenseJumpFlowConfig's num_inference_steps: what a user gets without tuning


def last_checkpoint(train_dir: Path) -> Path:
    return numbered_checkpoints(train_dir)[-1] / "pretrained_model"


def is_djfm(ckpt: Path) -> bool:
    """djfm-tune tunes the dense-jump solver: a bench's Diffusion models (djfm_ddpm) are left out."""
    return json.loads((ckpt / "config.json").read_text()).get("type") == "djfm"


def score_on_test(bench: Path, out: Path, task: str, model: str, seed: int, ckpt: Path, jump_t: float, n: int, episodes: int) -> dict:
    """The test episodes' overall metrics for (jump_t, N): the bench's cell if it has it, else a new lerobot-eval."""
    own_jump = json.loads((ckpt / "config.json").read_text())["jump_t"]
    cell = bench / "eval" / f"{model}_seed{seed}" / f"dense_jump_N{n}" / "eval_info.json"
    if (n == 1 or jump_t == own_jump) and cell.is_file():
        return {**json.loads(cell.read_text())["overall"], "source": str(cell)}
    cell_dir = out / "test" / f"jump{jump_t:g}_N{n}"
    info = finished_cell(cell_dir)
    if info is None:
        cmd = lerobot_eval_command(ckpt, TASKS[task], dense_jump_args(jump_t, n), episodes, 10, TEST_SEED_BASE + seed, cell_dir)
        log.info("test %s seed %d: jump_t=%g N=%d on %d test episodes", model, seed, jump_t, n, episodes)
        info = run_cell(cmd, cell_dir, out / "test" / f"jump{jump_t:g}_N{n}.log")
    return {**info["overall"], "source": str(cell_dir / "eval_info.json")}


def bench_cells(bench: Path, model: str, seed: int) -> dict[int, dict]:
    cells = {}
    for info in sorted((bench / "eval" / f"{model}_seed{seed}").glob("dense_jump_N*/eval_info.json")):
        cells[int(info.parent.name.split("_N")[1])] = json.loads(info.read_text())["overall"]
    return cells


def archive(out: Path, dest: Path) -> None:
    """Copies the light results (summary, each model's tune.json / tune.png, the test cells' eval_info.json)
    to dest, replacing it whole; the validation cells' lerobot-eval folders stay in out."""
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    for pattern in ("summary.*", "*/tune.json", "*/tune.png", "*/test/*/eval_info.json"):
        for f in out.glob(pattern):
            target = tmp / f.relative_to(out)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, target)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)


def validation_test_correlation(rows: list[dict]) -> float:
    """Pearson correlation of validation and test scores over the budgets N at jump_t 0.5, each model's
    own mean subtracted from both: whether the validation episodes rank a model's budgets as the test
    episodes do (1: alike; 0: no better than chance)."""
    xs, ys = [], []
    for r in rows:
        val = {int(k.split("/")[1]): v for k, v in r["validation"].items() if float(k.split("/")[0]) == 0.5}
        ns = sorted(set(val) & set(r["test_by_n"]))
        mean_v, mean_t = statistics.mean(val[n] for n in ns), statistics.mean(r["test_by_n"][n] for n in ns)
        xs += [val[n] - mean_v for n in ns]
        ys += [r["test_by_n"][n] - mean_t for n in ns]
    return statistics.correlation(xs, ys)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", type=Path, required=True, help="a djfm-bench folder with train/ and eval/")
    p.add_argument("--task", choices=sorted(TASKS), required=True)
    p.add_argument("--metric", choices=("success", "return"), default="success")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--episodes", type=int, default=20, help="validation episodes per cell")
    p.add_argument("--models", nargs="+", default=None, help="train/ folder names (default: all finished ones)")
    p.add_argument("--tune-arg", action="append", default=[], help="extra djfm-tune flag (repeatable)")
    p.add_argument("--archive", type=Path, default=None, help="then copy the light results here (e.g. docs/results/...)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    plan = json.loads((args.bench / "plan.json").read_text())
    test_episodes = int(plan["eval_episodes"])
    key = METRIC_KEYS[args.metric]
    names = args.models or sorted(d.name for d in (args.bench / "train").iterdir() if (d / "DONE").is_file()
                                  and is_djfm(last_checkpoint(d)))
    rows = []
    for name in names:
        model, seed = name.rsplit("_seed", 1)
        seed = int(seed)
        ckpt = last_checkpoint(args.bench / "train" / name)
        out = args.out / name
        tune_args = [str(ckpt), "--method", "rollouts", "--task", args.task, "--episodes", str(args.episodes),
                     "--metric", args.metric, "--out", str(out), "--dry-run", *args.tune_arg]
        if tune_cli.main(tune_args) != 0:
            raise SystemExit(f"djfm-tune failed on {ckpt}")
        tuned = json.loads((out / "tune.json").read_text())
        jump_t, n = tuned["chosen"]["jump_t"], tuned["chosen"]["num_inference_steps"]
        chosen = score_on_test(args.bench, out, args.task, model, seed, ckpt, jump_t, n, test_episodes)
        cells = bench_cells(args.bench, model, seed)
        if DEFAULT_N not in cells:
            raise FileNotFoundError(f"{args.bench} has no dense_jump_N{DEFAULT_N} cell for {name}")
        test = {k: scores(c)[key] for k, c in cells.items()}
        best_n = max(test, key=test.get)
        rows.append({
            "model": name, "chosen": {"jump_t": jump_t, "n": n}, "chosen_test": scores(chosen)[key],
            "chosen_test_success": float(chosen["pc_success"]), "chosen_source": chosen["source"],
            "validation": {f"{r['jump_t']:g}/{r['n']}": r[key] for r in tuned["rollouts"]},
            "default_test": test[DEFAULT_N], "mean_over_n_test": statistics.mean(test.values()),
            "best_n_in_hindsight": best_n, "best_test": test[best_n], "test_by_n": test,
        })
    means = {k: statistics.mean(r[k] for r in rows) for k in ("chosen_test", "default_test", "mean_over_n_test", "best_test")}
    agreement = validation_test_correlation(rows)
    summary = {"bench": str(args.bench), "task": args.task, "metric": args.metric, "validation_episodes": args.episodes,
               "test_episodes": test_episodes, "rows": rows, "means": means, "validation_test_correlation": agreement, "command": " ".join(["python", "benchmarks/tune_rollouts.py", *(argv if argv is not None else sys.argv[1:])]),
               "machine": machine(), "git": git_rev()}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    unit = "success %" if args.metric == "success" else "mean return"
    fmt = "{:.1f}" if args.metric == "success" else "{:,.0f}"
    lines = [f"Test {unit} ({test_episodes} test episodes per cell; validation: {args.episodes} episodes per cell) of `{args.bench}`.", "",
             "| model | tuned jump_t / N | tuned | default (0.5 / N=4) | mean over N | best N in hindsight |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['chosen']['jump_t']:g} / {r['chosen']['n']} | {fmt.format(r['chosen_test'])} | "
                     f"{fmt.format(r['default_test'])} | {fmt.format(r['mean_over_n_test'])} | "
                     f"{fmt.format(r['best_test'])} (N={r['best_n_in_hindsight']}) |")
    lines.append(f"| **mean** | | **{fmt.format(means['chosen_test'])}** | {fmt.format(means['default_test'])} | "
                 f"{fmt.format(means['mean_over_n_test'])} | {fmt.format(means['best_test'])} |")
    lines += ["", f"Do validation and test rank the budgets alike? Correlation of the two scores over N at jump_t 0.5, "
              f"each model's mean removed: {agreement:.2f} ({len(rows)} models x {len(rows[0]['test_by_n'])} budgets)."]
    lines += ["", f"Command: `{summary['command']}`", f"Machine: {summary['machine']}; git {summary['git']}"]
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if args.archive is not None:
        archive(args.out, args.archive)
        print(f"archived to {args.archive}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
