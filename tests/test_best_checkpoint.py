"""benchmarks/best_checkpoint.py: the candidate and choice rules on exact cases, then the script end to end
on a tiny djfm-bench folder through the real lerobot-train / lerobot-eval."""

import json

import pytest

from helpers import load_benchmark, make_tiny_dataset, use_cli_env
from lerobot_djfm.bench.cli import main as bench_main


def load_script():
    return load_benchmark("best_checkpoint")


def test_candidates_count_back_from_the_last(tmp_path):
    script = load_script()
    for step in (100, 200, 300, 400, 500):
        (tmp_path / "checkpoints" / f"{step:06d}").mkdir(parents=True)
    (tmp_path / "checkpoints" / "last").mkdir()
    names = lambda every: [int(p.name) for p in script.candidates(tmp_path, every)]  # noqa: E731
    assert names(1) == [100, 200, 300, 400, 500]
    assert names(2) == [100, 300, 500]
    assert names(3) == [200, 500]
    assert names(9) == [500]
    empty = tmp_path / "empty"
    (empty / "checkpoints" / "last").mkdir(parents=True)
    with pytest.raises(FileNotFoundError, match="no numbered checkpoint"):
        script.candidates(empty, 1)


def test_choice_is_the_best_score_and_ties_go_to_the_later_step():
    script = load_script()
    assert script.choose({100: 1.0, 200: 3.0, 300: 2.0}) == 200
    assert script.choose({100: 3.0, 200: 3.0, 300: -1.0}) == 200
    assert script.choose({100: -5.0, 200: -7.0}) == 100


def test_select_cells_are_checked():
    script = load_script()
    assert script.parse_select("dense_jump:16") == ("dense_jump", 16)
    for bad in ("rk4:4", "euler:0", "euler", "euler:x"):
        with pytest.raises(Exception, match="expected SOLVER:N"):
            script.parse_select(bad)


@pytest.mark.slow
def test_script_selects_evaluates_and_reports(tmp_path, monkeypatch):
    use_cli_env(monkeypatch, tmp_path)
    data = make_tiny_dataset(tmp_path / "data", repo_id="local/walker2d_expert_2ep", n_episodes=2, state_dim=17, action_dim=6)
    bench = tmp_path / "bench"
    assert bench_main([
        "run", "walker2d", "--out", str(bench), "--dataset-root", str(data), "--episodes", "2", "--seeds", "0",
        "--steps", "20", "--save-every-steps", "10", "--batch-size", "8", "--models", "uniform", "--n-values", "2",
        "--eval-episodes", "2", "--eval-batch-size", "2", "--eval-arg=--env.max_episode_steps=30",
    ]) == 0
    script = load_script()
    # Force the earlier checkpoint so the test cells are run, not copied (the real rule is tested above).
    monkeypatch.setattr(script, "choose", lambda by_step: min(by_step))
    out = tmp_path / "best"
    args = ["--bench", str(bench), "--task", "walker2d", "--out", str(out), "--episodes", "2", "--metric", "return",
            "--select", "dense_jump:2"]
    assert script.main(args) == 0
    selection = json.loads((out / "selection.json").read_text())
    (row,) = selection["rows"]
    assert (row["chosen_step"], row["last_step"]) == (10, 20) and set(row["validation"]) == {"10", "20"}
    validation = json.loads((out / "validation" / "uniform_seed0" / "000010" / "dense_jump_N2" / "eval_info.json").read_text())
    assert validation["overall"]["n_episodes"] == 2
    for solver in ("euler", "dense_jump"):
        cell = json.loads((out / "eval" / "uniform_seed0" / f"{solver}_N2" / "eval_info.json").read_text())
        assert cell["djfm_bench"]["checkpoint"].endswith("checkpoints/000010/pretrained_model")
        assert cell["overall"]["n_episodes"] == 2
    for name in ("table.md", "plot.png", "results.csv", "selection.md", "selection.png"):
        assert (out / name).is_file(), name
    assert "best of 2 checkpoints (every 10 steps)" in (out / "table.md").read_text()

    stamps = {p: p.stat().st_mtime_ns for p in out.glob("**/eval_info.json")}
    monkeypatch.setattr(script, "choose", lambda by_step: max(by_step))  # now the last: the bench's cells are copied
    assert script.main(args) == 0
    assert all(p.stat().st_mtime_ns == stamps[p] for p in out.glob("validation/**/eval_info.json"))  # not rerun
    cell = json.loads((out / "eval" / "uniform_seed0" / "euler_N2" / "eval_info.json").read_text())
    assert cell == json.loads((bench / "eval" / "uniform_seed0" / "euler_N2" / "eval_info.json").read_text())

    monkeypatch.setattr(script, "choose", lambda by_step: min(by_step))  # back to the earlier one: the copies are stale
    assert script.main(args) == 0
    cell = json.loads((out / "eval" / "uniform_seed0" / "euler_N2" / "eval_info.json").read_text())
    assert cell["djfm_bench"]["checkpoint"].endswith("checkpoints/000010/pretrained_model")
