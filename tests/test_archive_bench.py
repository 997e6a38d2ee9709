"""benchmarks/archive_bench.py: what a results archive keeps (cells, top files, each final model) and drops."""

import json
from pathlib import Path

import pytest
from helpers import load_benchmark


def load_script():
    return load_benchmark("archive_bench")


def make_bench(root: Path) -> Path:
    src = root / "bench"
    (src / "table.md").parent.mkdir(parents=True)
    (src / "table.md").write_text("| table |")
    cell = src / "eval" / "uniform_seed0" / "dense_jump_N4"
    (cell / "videos").mkdir(parents=True)
    (cell / "eval_info.json").write_text(json.dumps({"overall": {"pc_success": 50.0}}))
    (cell / "videos" / "ep0.mp4").write_bytes(b"video")
    run = src / "train" / "uniform_seed0"
    for step in ("000900", "001000"):
        (run / "checkpoints" / step / "pretrained_model").mkdir(parents=True)
        (run / "checkpoints" / step / "pretrained_model" / "config.json").write_text(step)
    (run / "DONE").write_text("")
    elsewhere = root / "elsewhere_seed1"  # an inference-only row's linked model: archived where it lives
    (elsewhere / "checkpoints" / "000100" / "pretrained_model").mkdir(parents=True)
    (elsewhere / "DONE").write_text("")
    (src / "train" / "uniform_seed1").symlink_to(elsewhere, target_is_directory=True)
    return src


def test_archive_keeps_cells_and_final_models_and_drops_videos(tmp_path):
    script = load_script()
    src, dest = make_bench(tmp_path), tmp_path / "docs" / "bench"
    script.archive(src, dest)
    kept = sorted(str(p.relative_to(dest)) for p in dest.rglob("*") if p.is_file())
    assert kept == ["eval/uniform_seed0/dense_jump_N4/eval_info.json", "table.md",
                    "train/uniform_seed0/DONE", "train/uniform_seed0/checkpoints/001000/pretrained_model/config.json"]
    script.archive(src, dest, models=False)  # replaces the old archive whole
    assert not (dest / "train").exists() and (dest / "table.md").is_file()
    assert not (tmp_path / "docs" / "bench.tmp").exists()


def test_archive_refuses_a_folder_that_is_not_a_bench(tmp_path):
    with pytest.raises(SystemExit, match=f"{tmp_path} has no eval/ folder: not a djfm-bench output"):
        load_script().archive(tmp_path, tmp_path / "dest")
