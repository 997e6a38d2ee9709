"""When and where the Walker2d policies fall, read from archived bench folders (no new rollouts).

Every Walker2d ensemble in #10 ends at 82-88% survival from N = 4 on, whatever the recipe change. This asks
the archives two questions about the falls behind that plateau:
- when: the hazard per 100-step window (falls in the window / episodes still standing at its start) says
  whether the policies fall at the start, drift and fall later, or fall at a constant rate;
- where: if the same test episodes (the same reset seed, so the same initial state) fall again at another
  N or under another model, some initial states are hard; if the falls do not repeat (phi near 0), a fall
  is a rare event along any trajectory and only a lower per-step hazard helps.
A test episode is identified by its reset seed, TEST_SEED_BASE + training seed + i (the runner's rule), so
episodes of different seeds are matched where they share a reset seed.

    python benchmarks/fall_analysis.py --runs docs/results/ens5_120k_walker2d \
        docs/results/ens5_lr1e3_30k_walker2d --n 2 4 16 64 --out docs/results/fall_analysis
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import shlex
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, table  # noqa: E402

from lerobot_djfm.bench.runner import TEST_SEED_BASE  # noqa: E402

WINDOW = 100
CELL_DIR = re.compile(r"^(?P<solver>[a-z_]+)_N(?P<n>\d+)$")
MODEL_DIR = re.compile(r"^(?P<model>[a-z0-9]+)_seed(?P<seed>\d+)$")


@dataclass(frozen=True)
class Cell:
    """One eval cell's episodes: reset seed, length and whether it stood for the whole horizon."""

    run: str
    model: str
    seed: int
    solver: str
    n: int
    reset_seeds: tuple[int, ...]
    lengths: tuple[int, ...]
    fell: tuple[bool, ...]


def load_cells(run_dir: Path, n_values: set[int] | None = None) -> list[Cell]:
    """The cells of a bench folder whose eval_info.json has per-episode records (djfm_episodes)."""
    if not (run_dir / "eval").is_dir():
        raise SystemExit(f"error: {run_dir} has no eval/ folder; expected a djfm-bench output or its archive")
    cells = []
    for info_path in sorted((run_dir / "eval").glob("*/*/eval_info.json")):
        model_m, cell_m = MODEL_DIR.match(info_path.parent.parent.name), CELL_DIR.match(info_path.parent.name)
        if not model_m or not cell_m:
            continue
        n = int(cell_m["n"])
        if n_values is not None and n not in n_values:
            continue
        episodes = json.loads(info_path.read_text())["per_task"][0]["metrics"].get("djfm_episodes")
        if not episodes:
            raise SystemExit(
                f"error: {info_path} has no per-episode records (djfm_episodes); "
                "it was not written by djfm's eval hooks"
            )
        seed = int(model_m["seed"])
        cells.append(
            Cell(
                run_dir.name,
                model_m["model"],
                seed,
                cell_m["solver"],
                n,
                tuple(TEST_SEED_BASE + seed + i for i in range(len(episodes))),
                tuple(int(e["length"]) for e in episodes),
                tuple(not e["success"] for e in episodes),
            )
        )
    if not cells:
        raise SystemExit(f"error: no eval cells with N in {sorted(n_values or [])} under {run_dir / 'eval'}")
    return cells


def hazard(
    lengths: list[int], fell: list[bool], horizon: int, window: int = WINDOW
) -> tuple[np.ndarray, np.ndarray]:
    """Per window (lo, lo + window] of steps: its falls, and those over the episodes standing at lo.

    An episode of length L that fell, fell at its step L; one that did not fall stood all `horizon` steps.
    """
    starts = range(0, horizon, window)
    falls = np.array(
        [sum(1 for ln, f in zip(lengths, fell) if f and lo < ln <= lo + window) for lo in starts]
    )
    standing = np.array([sum(1 for ln, f in zip(lengths, fell) if ln > lo or not f) for lo in starts])
    return falls, np.where(standing > 0, falls / np.maximum(standing, 1), np.nan)


def phi(a: list[bool], b: list[bool]) -> float:
    """The phi coefficient (Pearson's r of two 0/1 variables); nan when either never or always holds."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.std() == 0 or y.std() == 0:
        return float("nan")
    return float(np.corrcoef(x, y)[0, 1])


def paired_phi(first: Cell, second: Cell) -> float:
    """phi of two cells' falls over the reset seeds both cells ran."""
    a, b = dict(zip(first.reset_seeds, first.fell)), dict(zip(second.reset_seeds, second.fell))
    shared = sorted(set(a) & set(b))
    return phi([a[s] for s in shared], [b[s] for s in shared]) if len(shared) >= 2 else float("nan")


def agreement(cells: list[Cell]) -> dict[str, float]:
    """Mean phi over pairs of cells of one model at two N, and over pairs of two models at the same N."""
    same_model, other_model = [], []
    for first, second in itertools.combinations(cells, 2):
        one_model = (first.run, first.model, first.seed) == (second.run, second.model, second.seed)
        if one_model and first.solver == second.solver:
            same_model.append(paired_phi(first, second))
        elif not one_model and (first.solver, first.n) == (second.solver, second.n):
            other_model.append(paired_phi(first, second))
    return {
        "same_model_other_n": float(np.nanmean(same_model)) if same_model else float("nan"),
        "same_model_pairs": int(np.isfinite(same_model).sum()),
        "other_model_same_n": float(np.nanmean(other_model)) if other_model else float("nan"),
        "other_model_pairs": int(np.isfinite(other_model).sum()),
    }


def summarize(name: str, cells: list[Cell], horizon: int) -> dict:
    lengths = [ln for c in cells for ln in c.lengths]
    fell = [f for c in cells for f in c.fell]
    falls, rate = hazard(lengths, fell, horizon)
    return {
        "run": name,
        "cells": len(cells),
        "episodes": len(fell),
        "falls": int(sum(fell)),
        "falls_per_window": falls.tolist(),
        "hazard_per_window": [None if np.isnan(r) else float(r) for r in rate],
        "median_fall_step": float(np.median([ln for ln, f in zip(lengths, fell) if f]))
        if any(fell)
        else None,
        **agreement(cells),
    }


FORWARD_SPEED = (
    8  # Walker2d-v5's observation: qpos[1:] (8 values), then qvel, whose first entry is the x speed
)


def expert_profile(dataset_id: str, episodes: int, horizon: int) -> dict:
    """The expert's mean forward speed per window over its first `episodes` Minari episodes, and its falls."""
    import minari

    data = sorted(minari.load_dataset(dataset_id).iterate_episodes(), key=lambda e: int(e.id))[:episodes]
    if len(data) < episodes:
        raise SystemExit(
            f"error: {dataset_id} has {len(data)} episodes; --expert-episodes asked for {episodes}"
        )
    speeds = []
    for lo in range(0, horizon, WINDOW):
        window = [e.observations[lo : lo + WINDOW, FORWARD_SPEED] for e in data if len(e.actions) > lo]
        speeds.append(float(np.mean(np.concatenate(window))) if window else None)
    falls = [{"episode": int(e.id), "length": len(e.actions)} for e in data if e.terminations[-1]]
    return {
        "dataset_id": dataset_id,
        "episodes": episodes,
        "forward_speed_per_window": speeds,
        "falls": falls,
    }


def write_outputs(rows: list[dict], out: Path, horizon: int, meta: dict, expert: dict | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    windows = [f"{lo}-{lo + WINDOW}" for lo in range(0, horizon, WINDOW)]
    head = [
        "run",
        "episodes",
        "falls",
        "median fall step",
        *[f"hazard {w} (%)" for w in windows],
        "phi, one model at two N",
        "phi, two models at one N",
    ]
    cells = [
        [
            r["run"],
            r["episodes"],
            r["falls"],
            "" if r["median_fall_step"] is None else f"{r['median_fall_step']:.0f}",
            *("" if h is None else f"{100 * h:.1f}" for h in r["hazard_per_window"]),
            f"{r['same_model_other_n']:.2f} ({r['same_model_pairs']})",
            f"{r['other_model_same_n']:.2f} ({r['other_model_pairs']})",
        ]
        for r in rows
    ]
    lines = [table(head, cells)]
    if expert is not None:
        speeds = " | ".join("" if v is None else f"{v:.2f}" for v in expert["forward_speed_per_window"])
        falls = ", ".join(f"episode {f['episode']} at step {f['length']}" for f in expert["falls"]) or "none"
        lines += [
            "",
            f"The expert ({expert['dataset_id']}, first {expert['episodes']} episodes), mean forward speed "
            f"(m/s) per window {', '.join(windows)}: {speeds}. Its falls: {falls}.",
        ]
    lines += [
        "",
        "hazard a-b: falls at steps a+1..b / episodes standing after step a. phi: the correlation of two "
        "cells' falls over the test episodes (reset seeds) both ran, averaged over pairs (their number in "
        "brackets); 0 is independence, 1 the same episodes falling.",
        "",
        f"Command: `{meta['command']}`",
        f"Date: {meta['date']}; machine: {meta['machine']}; git {meta['git']}",
    ]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    (out / "results.json").write_text(
        json.dumps({"meta": meta, "window": WINDOW, "rows": rows, "expert": expert}, indent=1) + "\n"
    )
    fig, ax = plt.subplots(figsize=(7, 4))
    mids = np.arange(0, horizon, WINDOW) + WINDOW / 2
    for r in rows:
        ax.plot(
            mids,
            [np.nan if h is None else 100 * h for h in r["hazard_per_window"]],
            marker="o",
            label=r["run"],
        )
    if expert is not None:
        speed_ax = ax.twinx()
        speeds = [np.nan if v is None else v for v in expert["forward_speed_per_window"]]
        speed_ax.plot(mids, speeds, color="grey", linestyle="--", label="expert forward speed")
        speed_ax.set_ylabel("expert forward speed (m/s), dashed")
        for f in expert["falls"]:
            ax.axvline(f["length"], color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("episode step")
    ax.set_ylabel(f"falls per {WINDOW} steps (% of those standing)")
    ax.set_title("Walker2d: when the policies fall")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "plot.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--runs", nargs="+", type=Path, required=True, help="djfm-bench folders or their archives"
    )
    parser.add_argument("--n", nargs="+", type=int, default=[2, 4, 16, 64], help="the N of the cells to read")
    parser.add_argument(
        "--horizon", type=int, default=1000, help="the env's episode length (Walker2d: 1,000)"
    )
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument(
        "--expert-minari-id", help="also profile the expert's first episodes (a Walker2d Minari id)"
    )
    parser.add_argument(
        "--expert-episodes", type=int, default=8, help="how many expert episodes (the goal's 8)"
    )
    args = parser.parse_args(argv)
    if args.horizon < 1:
        parser.error(f"--horizon must be >= 1, got {args.horizon}")
    rows = []
    for run in args.runs:
        cells = load_cells(run, set(args.n))
        too_long = [ln for c in cells for ln in c.lengths if ln > args.horizon]
        if too_long:
            raise SystemExit(
                f"error: {run} has episodes of {max(too_long)} steps, longer than --horizon {args.horizon}"
            )
        rows.append(summarize(run.name, cells, args.horizon))
    meta = {
        "command": shlex.join(
            ["python", "benchmarks/fall_analysis.py", *(argv if argv is not None else sys.argv[1:])]
        ),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": machine(),
        "git": git_rev(),
    }
    expert = None
    if args.expert_minari_id:
        expert = expert_profile(args.expert_minari_id, args.expert_episodes, args.horizon)
    write_outputs(rows, args.out, args.horizon, meta, expert)
    print((args.out / "table.md").read_text())


if __name__ == "__main__":
    main()
