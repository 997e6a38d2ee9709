"""Which MuJoCo an archived result was made on: evaluate one of its cells again under each version and
count the episodes that come out exactly as archived.

Pen's returns are sums of -0.1 steps and one goal bonus, so a cell replayed on the same physics repeats
its episodes return for return; on other physics most episodes change. (Walker2d's continuous returns
repeat only bit for bit: a cell of it says little across machines.)

    python benchmarks/reproduce_cell.py --archive docs/results/recipe_pen_noise0 \
        --model docs/results/recipe_pen_5x100/train/uniform_seed0/checkpoints/030000/pretrained_model \
        --seed 0 --n 1 --eval-arg=--policy.noise_scale=0 --mujoco 4.0.1 4.2.0

MuJoCo versions are installed as in replay_drift.py (pip --target under runs/mujoco/<v>).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import REPO
from replay_drift import env_with_mujoco

from lerobot_djfm.bench.runner import TEST_SEED_BASE, lerobot_eval_command, solver_args
from lerobot_djfm.bench.tasks import TASKS
from lerobot_djfm.provenance import cpu_model


def archived_cell(archive: Path, seed: int, solver: str, n: int, model: str = "uniform") -> dict:
    path = archive / "eval" / f"{model}_seed{seed}" / f"{solver}_N{n}" / "eval_info.json"
    if not path.is_file():
        raise FileNotFoundError(f"{archive} has no cell {model} seed {seed} {solver} N={n} (expected {path})")
    return json.loads(path.read_text())


def episode_returns(info: dict) -> list[float]:
    return [float(e["return"]) for e in info["per_task"][0]["metrics"]["djfm_episodes"]]


def same_episodes(a: list[float], b: list[float], tol: float = 1e-9) -> int:
    """How many episodes of two runs on the same reset seeds have the same return."""
    if len(a) != len(b):
        raise ValueError(f"the cells have {len(a)} and {len(b)} episodes; they must cover the same resets")
    return sum(abs(x - y) < tol for x, y in zip(a, b))


def evaluate(version: str, root: Path, checkpoint: Path, task: str, solver: str, n: int, seed: int, episodes: int,
             eval_args: list[str], out: Path) -> dict:
    """lerobot-eval of the checkpoint with MuJoCo `version` first on PYTHONPATH; its eval_info.json."""
    env = env_with_mujoco(version, root)
    env.setdefault("MUJOCO_GL", "egl")
    cmd = lerobot_eval_command(checkpoint, TASKS[task], solver_args("uniform", solver, n), episodes, 10,
                               TEST_SEED_BASE + seed, out, extra=eval_args)
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"lerobot-eval under MuJoCo {version} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads((out / "eval_info.json").read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--archive", type=Path, required=True, help="a djfm-bench run folder or its archive")
    parser.add_argument("--model", type=Path, required=True, help="the checkpoint the cell was made with")
    parser.add_argument("--seed", type=int, required=True, help="its training seed (the test episodes follow)")
    parser.add_argument("--n", type=int, required=True)
    parser.add_argument("--solver", default="dense_jump")
    parser.add_argument("--eval-arg", action="append", default=[], help="the run's own eval flags")
    parser.add_argument("--mujoco", nargs="+", required=True)
    parser.add_argument("--install-root", type=Path, default=REPO / "runs" / "mujoco")
    parser.add_argument("--out", type=Path, help="a JSON file for the rows (appended to when it exists)")
    args = parser.parse_args(argv)
    plan_path = args.archive / "plan.json"
    if not plan_path.is_file():
        parser.error(f"--archive {args.archive} has no plan.json: not a djfm-bench run folder")
    task = json.loads(plan_path.read_text())["task"]
    if not (args.model / "config.json").is_file():
        parser.error(f"--model {args.model} is not a saved policy (no config.json)")
    cell = archived_cell(args.archive, args.seed, args.solver, args.n)
    archived = episode_returns(cell)
    rows = []
    for version in args.mujoco:
        with tempfile.TemporaryDirectory() as tmp:
            info = evaluate(version, args.install_root, args.model, task, args.solver, args.n, args.seed,
                            len(archived), args.eval_arg, Path(tmp) / "cell")
        returns = episode_returns(info)
        rows.append({"archive": args.archive.name, "seed": args.seed, "solver": args.solver, "n": args.n,
                     "eval_args": args.eval_arg, "mujoco": version, "episodes": len(archived),
                     "same_as_archived": same_episodes(returns, archived),
                     "success": sum(e["success"] for e in info["per_task"][0]["metrics"]["djfm_episodes"]),
                     "cpu": cpu_model(), "archived_cpu": cell.get("djfm_bench", {}).get("cpu")})
        print(f"{args.archive.name} seed {args.seed} {args.solver} N={args.n} under MuJoCo {version}: "
              f"{rows[-1]['same_as_archived']}/{len(archived)} episodes as archived", flush=True)
    if args.out is not None:
        previous = json.loads(args.out.read_text()) if args.out.is_file() else []
        tmp = args.out.with_name(args.out.name + ".partial")
        tmp.write_text(json.dumps(previous + rows, indent=2) + "\n")
        tmp.rename(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
