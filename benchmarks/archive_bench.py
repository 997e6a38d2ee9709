"""Copies a djfm-bench folder's results into docs/: tables, plots, CSV/JSON, every eval_info.json
(videos dropped) and each model's final pretrained_model, so the grid can be re-reported, extended
with more seeds or episodes (copy it back to runs/ and rerun djfm-bench: finished cells are skipped)
or re-evaluated without retraining.

    python benchmarks/archive_bench.py runs/walker2d_30k docs/results/walker2d_30k
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from lerobot_djfm.bench.runner import numbered_checkpoints

TOP_FILES = ("table.md", "plot.png", "results.csv", "results.json", "plan.json",
             "selection.md", "selection.json", "selection.png")  # the last three: best_checkpoint.py folders


def archive(src: Path, dest: Path, models: bool = True) -> None:
    if not (src / "eval").is_dir():
        raise SystemExit(f"error: {src} has no eval/ folder: not a djfm-bench output")
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name in TOP_FILES:
        if (src / name).is_file():
            shutil.copy2(src / name, tmp / name)
    for info in src.glob("eval/*/*/eval_info.json"):
        target = tmp / info.relative_to(src)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(info, target)
    for done in src.glob("train/*/DONE"):
        run = done.parent
        if run.is_symlink() or not models:  # a linked model (ablation.py's inference-only rows) is archived where it lives
            continue
        target = tmp / run.relative_to(src)
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(done, target / "DONE")
        final = numbered_checkpoints(run)[-1]
        shutil.copytree(final / "pretrained_model", target / "checkpoints" / final.name / "pretrained_model")
    shutil.rmtree(dest, ignore_errors=True)
    tmp.rename(dest)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("src", type=Path)
    parser.add_argument("dest", type=Path)
    parser.add_argument("--no-models", action="store_true", help="results only: skip the trained pretrained_model folders")
    args = parser.parse_args()
    archive(args.src, args.dest, models=not args.no_models)
    print(f"{args.src} -> {args.dest}")


if __name__ == "__main__":
    main()
