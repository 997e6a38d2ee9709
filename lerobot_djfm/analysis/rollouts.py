"""Validation rollouts for djfm-tune's "rollouts" rule: one lerobot-eval run per (jump_t, N) cell.

Each cell is LeRobot's own eval of the checkpoint with the solver fields overridden, on episodes
seeded from `seed` (djfm-tune's default is far from djfm-bench's test seeds, so the choice is not
made on the episodes the benchmark reports). A finished cell is reused when its stamp (model weights,
episodes, seed, env task, extra flags) matches, so an interrupted tune resumes; anything else reruns.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from pathlib import Path

from lerobot_djfm.bench.report import episode_return
from lerobot_djfm.bench.runner import finished_cell, lerobot_eval_command, run_cell
from lerobot_djfm.bench.tasks import Task

# --metric -> the key of a cell's scores that it ranks by
METRIC_KEYS = {"success": "pc_success", "return": "avg_return"}
METRICS = tuple(METRIC_KEYS)
STAMP_KEY = "djfm_tune"


def rollout_cells(jump_values: Sequence[float], n_values: Sequence[int], prefer_jump_t: float = 0.5) -> list[tuple[float, int]]:
    """(jump_t, N) pairs to evaluate: N = 1 once (its grid [0, 1] ignores jump_t), every jump_t for N >= 2."""
    cells = [(float(prefer_jump_t), 1)] if 1 in n_values else []
    return cells + [(float(j), int(n)) for j in jump_values for n in sorted(n_values) if n >= 2]


def cell_name(jump_t: float, n: int) -> str:
    return "N1" if n == 1 else f"jump{jump_t:g}_N{n}"


def weights_digest(checkpoint: Path) -> str:
    return hashlib.sha256((checkpoint / "model.safetensors").read_bytes()).hexdigest()


def dense_jump_args(jump_t: float, n: int) -> list[str]:
    """lerobot-eval flags that evaluate a djfm checkpoint with the dense-jump solver at (jump_t, N)."""
    return ["--policy.solver=dense_jump", f"--policy.jump_t={jump_t}", f"--policy.num_inference_steps={n}"]


def scores(overall: dict) -> dict[str, float]:
    """An eval's scores under METRIC_KEYS: LeRobot's success % and the env's exact mean episode return."""
    return {"pc_success": float(overall["pc_success"]), "avg_return": episode_return(overall)}


def run_cells(
    checkpoint: Path,
    task: Task,
    cells: Sequence[tuple[float, int]],
    out: Path,
    episodes: int,
    seed: int,
    batch_size: int = 10,
    extra: Sequence[str] = (),
    progress: Callable[[str], None] | None = None,
) -> dict[tuple[float, int], dict]:
    """{(jump_t, N): {"pc_success", "avg_return", "n_episodes", "reused"}} from one lerobot-eval per cell."""
    stamp = {"weights_sha256": weights_digest(checkpoint), "episodes": episodes, "seed": seed,
             "env": f"{task.env_type}/{task.env_task}", "extra": list(extra)}
    results = {}
    for i, (jump_t, n) in enumerate(cells, 1):
        cell_dir = out / cell_name(jump_t, n)
        info = finished_cell(cell_dir, lambda info: info.get(STAMP_KEY, {}).get("stamp") == stamp)
        reused = info is not None
        if not reused:  # never run, interrupted, or made for another model / episodes / seed
            cmd = lerobot_eval_command(checkpoint, task, dense_jump_args(jump_t, n), episodes, batch_size, seed, cell_dir,
                                       extra=extra)
            if progress:
                progress(f"rollouts {i}/{len(cells)}: jump_t={jump_t:g} N={n}, {episodes} episodes from seed {seed}")
            info = run_cell(cmd, cell_dir, out / "logs" / f"{cell_name(jump_t, n)}.log", STAMP_KEY,
                            {"stamp": stamp, "jump_t": jump_t, "n": n})
        overall = info["overall"]
        results[(jump_t, n)] = {**scores(overall), "n_episodes": int(overall["n_episodes"]), "reused": reused}
    return results
