"""Plans and runs the benchmark grid as resumable steps: convert -> train (S seeds x model kinds) -> eval
(solvers x N; the Diffusion model has one sampler). Each step's output marks it done, so a rerun skips
finished cells."""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_djfm.bench.tasks import DIFFUSION, Task
from lerobot_djfm.provenance import cpu_model, stack_versions, version_mismatch

log = logging.getLogger("djfm-bench")
EVAL_BATCH_SIZE = 10  # envs per lerobot-eval vector env, unless a plan says otherwise; the archived cells used it
REPO_ROOT = Path(__file__).resolve().parents[2]
# lerobot-eval always writes 10 videos: with these its frames are tiny black images (docs/performance.md).
NO_VIDEO_ARGS = ("--env.render=false", "--env.render_width=16", "--env.render_height=16")
# The benchmark's test episodes of a model trained with seed s are seeded TEST_SEED_BASE + s + i;
# djfm-tune's validation rollouts start far from them (VALIDATION_SEED_BASE).
TEST_SEED_BASE = 100_000
VALIDATION_SEED_BASE = 900_000


@dataclass
class BenchPlan:
    task: Task
    out: Path
    seeds: Sequence[int]
    models: Sequence[str]  # model kinds: time samplers of djfm models and/or DIFFUSION
    solvers: Sequence[str]
    n_values: Sequence[int]
    eval_episodes: int
    episodes: int
    steps: int | None = None  # None: from epochs
    epochs: float | None = None
    batch_size: int | None = None
    save_every_steps: int | None = None
    eval_batch_size: int = EVAL_BATCH_SIZE
    async_envs: bool = False
    videos: bool = False  # lerobot-eval renders 10 episodes per cell by default: slow on a CPU
    jobs: int = 1
    dataset_root: Path | None = None  # an already converted dataset: skip conversion
    minari_id: str | None = None
    config_dir: Path = REPO_ROOT / "configs"
    train_args: Sequence[str] = field(default_factory=tuple)
    eval_args: Sequence[str] = field(default_factory=tuple)

    @property
    def data_dir(self) -> Path:
        return self.dataset_root or self.out / "data"

    @property
    def repo_id(self) -> str:
        return f"local/{self.task.name}_expert_{self.episodes}ep"

    def train_dir(self, model: str, seed: int) -> Path:
        return self.out / "train" / f"{model}_seed{seed}"

    def eval_dir(self, model: str, seed: int, solver: str, n: int) -> Path:
        return self.out / "eval" / f"{model}_seed{seed}" / f"{solver}_N{n}"

    def solvers_for(self, model: str) -> Sequence[str]:
        """A djfm model is evaluated with each solver; the Diffusion model with its own DDPM sampler."""
        return (DIFFUSION,) if model == DIFFUSION else self.solvers


def _bin(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("MKL_NUM_THREADS", "1")
    env.setdefault("HF_HUB_OFFLINE", "1")
    env.setdefault("WANDB_MODE", "disabled")
    env.setdefault("MUJOCO_GL", "egl")
    return env


def run_logged(cmd: list[str], log_path: Path) -> None:
    """Runs a step with its output in a log file; a failure raises with the log's tail."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "w") as fh:
        fh.write("$ " + " ".join(cmd) + "\n")
        fh.flush()
        proc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=_child_env())
    if proc.returncode != 0:
        tail = log_path.read_text()[-3000:]
        raise RuntimeError(f"step failed (exit {proc.returncode}): {' '.join(cmd)}\nlog {log_path}:\n{tail}")


def total_frames(data_dir: Path) -> int:
    info = data_dir / "meta" / "info.json"
    if not info.is_file():
        raise FileNotFoundError(f"{data_dir} is not a LeRobotDataset (no meta/info.json)")
    return int(json.loads(info.read_text())["total_frames"])


def train_steps(plan: BenchPlan) -> tuple[int, int]:
    """(optimizer steps, checkpoint interval) from --steps or from epochs of the converted data."""
    batch = plan.batch_size or plan.task.batch_size
    per_epoch = max(1, math.ceil(total_frames(plan.data_dir) / batch))
    steps = plan.steps if plan.steps is not None else math.ceil((plan.epochs or plan.task.epochs) * per_epoch)
    save = plan.save_every_steps or min(steps, plan.task.checkpoint_every_epochs * per_epoch)
    return steps, save


def convert(plan: BenchPlan) -> None:
    if plan.dataset_root is not None or (plan.data_dir / "meta" / "info.json").is_file():
        log.info("data: %s (exists, not converted again)", plan.data_dir)
        return
    cmd = [_bin("djfm-prep"), "minari", plan.minari_id or plan.task.minari_id, "--episodes", str(plan.episodes),
           "--output", str(plan.data_dir), "--repo-id", plan.repo_id]
    log.info("converting %s (first %d episodes)", plan.minari_id or plan.task.minari_id, plan.episodes)
    run_logged(cmd, plan.out / "logs" / "convert.log")


def numbered_checkpoints(train_dir: Path) -> list[Path]:
    """A lerobot-train output's step-numbered checkpoint folders, oldest first (`last` is a link to one)."""
    folder = train_dir / "checkpoints"
    numbered = [p for p in folder.iterdir() if p.name.isdigit()] if folder.is_dir() else []
    steps = sorted(numbered, key=lambda p: int(p.name))
    if not steps:
        raise FileNotFoundError(f"{train_dir} has no numbered checkpoint (expected {folder}/<step>/)")
    return steps


def _final_checkpoint(train_dir: Path, steps: int) -> Path:
    return train_dir / "checkpoints" / f"{steps:06d}" / "pretrained_model"


def train_one(plan: BenchPlan, model: str, seed: int, steps: int, save_freq: int) -> Path:
    """Trains one model, resuming an interrupted run from its last checkpoint; skips a finished one."""
    out = plan.train_dir(model, seed)
    final = _final_checkpoint(out, steps)
    if (out / "DONE").is_file() and final.is_dir():
        return final
    last = out / "checkpoints" / "last" / "pretrained_model"
    log_path = plan.out / "logs" / f"train_{model}_seed{seed}.log"
    if last.is_dir():
        cmd = [_bin("lerobot-train"), f"--config_path={last / 'train_config.json'}", "--resume=true"]
        log.info("train %s seed %d: resuming from %s", model, seed, last.resolve().parent.name)
    else:
        if out.exists():
            shutil.rmtree(out)  # started but never checkpointed: nothing to keep
        config = plan.config_dir / f"{plan.task.name}_{model}.json"
        if not config.is_file():
            raise FileNotFoundError(f"no training config {config} for task {plan.task.name} and model {model}")
        cmd = [
            _bin("lerobot-train"), f"--config_path={config}", f"--dataset.repo_id={plan.repo_id}",
            f"--dataset.root={plan.data_dir}", f"--seed={seed}", f"--steps={steps}", f"--save_freq={save_freq}",
            f"--output_dir={out}", f"--job_name={plan.task.name}_{model}_seed{seed}", "--policy.device=cpu",
            *([f"--batch_size={plan.batch_size}"] if plan.batch_size else []), *plan.train_args,
        ]
        log.info("train %s seed %d: %d steps", model, seed, steps)
    start = time.time()
    run_logged(cmd, log_path)
    if not final.is_dir():
        raise RuntimeError(f"lerobot-train finished without a checkpoint at step {steps}: see {log_path}")
    (out / "DONE").write_text(json.dumps({"steps": steps, "wall_s": time.time() - start}))
    return final


def lerobot_eval_command(checkpoint: Path, task: Task, policy_args: Sequence[str], n_episodes: int, batch_size: int,
                         seed: int, out: Path, async_envs: bool = False, videos: bool = False,
                         extra: Sequence[str] = ()) -> list[str]:
    """One lerobot-eval run of a checkpoint on a task's env, on the CPU; episode i is seeded seed + i."""
    return [
        _bin("lerobot-eval"), f"--policy.path={checkpoint}", *policy_args, "--policy.device=cpu",
        f"--env.type={task.env_type}", f"--env.task={task.env_task}", f"--eval.n_episodes={n_episodes}",
        f"--eval.batch_size={min(batch_size, n_episodes)}", f"--eval.use_async_envs={str(async_envs).lower()}",
        f"--seed={seed}", f"--output_dir={out}", *([] if videos else NO_VIDEO_ARGS), *extra,
    ]


def solver_args(model: str, solver: str, n: int) -> list[str]:
    """lerobot-eval flags for one cell: the solver and budget N (the Diffusion model has only N: its own sampler)."""
    return [*([] if model == DIFFUSION else [f"--policy.solver={solver}"]), f"--policy.num_inference_steps={n}"]


def finished_cell(out: Path, keep: Callable[[dict], bool] = lambda info: True) -> dict | None:
    """A cell's eval_info.json when it is finished and `keep` accepts it; otherwise None, with whatever
    `out` holds (an interrupted eval, or one made for other settings) removed so the cell reruns whole."""
    result = out / "eval_info.json"
    if result.is_file():
        info = json.loads(result.read_text())
        if keep(info):
            return info
    shutil.rmtree(out, ignore_errors=True)
    return None


def run_cell(cmd: list[str], out: Path, log_path: Path, key: str | None = None, stamp: dict | None = None) -> dict:
    """Runs one lerobot-eval into `out` and returns its eval_info.json; with `key`, `stamp` and the run's
    wall time are written into it under that key (what a later run checks before reusing the cell)."""
    start = time.time()
    run_logged(cmd, log_path)
    result = out / "eval_info.json"
    info = json.loads(result.read_text())
    if key is not None:
        info[key] = {**(stamp or {}), "wall_s": time.time() - start}
        result.write_text(json.dumps(info, indent=2))
    return info


def check_same_versions(recorded: dict | None, what: str | Path) -> None:
    """Refuses to add results to `what` when it was made on other package versions: MuJoCo 4.0.1 and 4.2.0
    give different episodes for the same weights, so a table mixing them compares physics, not policies."""
    changed = version_mismatch(recorded, stack_versions())
    if changed:
        raise RuntimeError(
            f"{what} was made with other package versions ({'; '.join(changed)}): its cells would mix two "
            "simulators. Install the recorded versions (make setup pins them) or use a new --out."
        )


def eval_one(plan: BenchPlan, checkpoint: Path, model: str, seed: int, solver: str, n: int) -> Path:
    """One test cell of the grid; a finished one is kept as it is (if made on these package versions)."""
    out = plan.eval_dir(model, seed, solver, n)
    done = finished_cell(out)
    if done is not None:
        check_same_versions(done.get("djfm_bench", {}).get("versions"), out)
    else:
        cmd = lerobot_eval_command(checkpoint, plan.task, solver_args(model, solver, n), plan.eval_episodes,
                                   plan.eval_batch_size, TEST_SEED_BASE + seed, out, plan.async_envs, plan.videos,
                                   plan.eval_args)
        log.info("eval %s seed %d %s N=%d", model, seed, solver, n)
        # "sampler" is the model kind (the key predates the Diffusion model; finished cells keep it).
        run_cell(cmd, out, plan.out / "logs" / f"eval_{model}_seed{seed}_{solver}_N{n}.log", "djfm_bench",
                 {"sampler": model, "seed": seed, "solver": solver, "n": n, "checkpoint": str(checkpoint),
                  "versions": stack_versions(), "cpu": cpu_model()})
    return out / "eval_info.json"


def run(plan: BenchPlan) -> None:
    """Every step of the plan; finished ones are skipped. Jobs run `plan.jobs` at a time."""
    plan.out.mkdir(parents=True, exist_ok=True)
    if (plan.out / "plan.json").is_file():
        before = json.loads((plan.out / "plan.json").read_text())
        recorded = before.get("versions")
        cpu = cpu_model()
        if before.get("cpu", cpu) != cpu:
            log.warning("%s was made on a %s, this is a %s: new cells are comparable, but episodes of a cell made "
                        "on one kind of CPU do not all repeat on the other", plan.out, before["cpu"], cpu)
        if recorded is None:
            log.warning("%s predates recorded package versions: its finished cells are kept unchecked "
                        "(docs/results/mujoco_versions.json says which MuJoCo archived runs used)", plan.out)
        check_same_versions(recorded, plan.out)
    convert(plan)
    steps, save_freq = train_steps(plan)
    models = [(model, seed) for model in plan.models for seed in plan.seeds]
    with ThreadPoolExecutor(max_workers=plan.jobs) as pool:
        checkpoints = dict(zip(models, pool.map(lambda m: train_one(plan, *m, steps, save_freq), models)))
        cells = [(m, solver, n) for m in models for solver in plan.solvers_for(m[0]) for n in plan.n_values]
        list(pool.map(lambda c: eval_one(plan, checkpoints[c[0]], *c[0], c[1], c[2]), cells))
    (plan.out / "plan.json").write_text(json.dumps(describe(plan, steps, save_freq), indent=2))


def describe(plan: BenchPlan, steps: int, save_freq: int) -> dict:
    """The budget the table states."""
    frames = total_frames(plan.data_dir)
    batch = plan.batch_size or plan.task.batch_size
    return {
        "task": plan.task.name, "env": f"{plan.task.env_type}/{plan.task.env_task}",
        "dataset": str(plan.data_dir), "train_episodes": plan.episodes, "train_frames": frames,
        "steps": steps, "batch_size": batch, "epochs": round(steps * batch / frames, 1),
        "checkpoint_every_steps": save_freq, "seeds": list(plan.seeds), "models": list(plan.models),
        "solvers": list(plan.solvers), "n_values": list(plan.n_values), "eval_episodes": plan.eval_episodes,
        "train_args": list(plan.train_args), "eval_args": list(plan.eval_args), "versions": stack_versions(),
        "cpu": cpu_model(),
    }
