"""benchmarks/fall_analysis.py: the hazard per window, the phi of two cells' falls, reading bench folders."""

import json
import math
from pathlib import Path

import pytest
from helpers import load_benchmark

from lerobot_djfm.bench.runner import TEST_SEED_BASE


@pytest.fixture(scope="module")
def fa():
    return load_benchmark("fall_analysis")


def write_cell(run: Path, seed: int, n: int, lengths: list[int], horizon: int = 1000) -> None:
    cell = run / "eval" / f"uniform_seed{seed}" / f"euler_N{n}"
    cell.mkdir(parents=True)
    episodes = [{"return": 1.0, "length": ln, "success": ln == horizon} for ln in lengths]
    info = {"per_task": [{"metrics": {"djfm_episodes": episodes}}], "overall": {}}
    (cell / "eval_info.json").write_text(json.dumps(info))


def test_hazard_counts_each_fall_in_its_window_over_those_still_standing(fa):
    # falls at steps 50, 100 (the end of the first window) and 101; two episodes stand to the end
    falls, rate = fa.hazard([50, 100, 101, 1000, 1000], [True, True, True, False, False], horizon=1000)
    assert falls.tolist() == [2, 1] + [0] * 8
    assert rate[0] == pytest.approx(2 / 5) and rate[1] == pytest.approx(1 / 3)
    assert rate[2:].tolist() == [0.0] * 8


def test_phi_is_one_for_the_same_falls_minus_one_for_the_opposite_and_nan_when_constant(fa):
    assert fa.phi([True, True, False, False], [True, True, False, False]) == pytest.approx(1.0)
    assert fa.phi([True, True, False, False], [False, False, True, True]) == pytest.approx(-1.0)
    assert fa.phi([True, False, True, False], [True, True, False, False]) == pytest.approx(0.0)
    assert math.isnan(fa.phi([False] * 4, [True, False, True, False]))


def test_cells_are_paired_by_reset_seed_and_grouped_by_model(fa, tmp_path):
    run = tmp_path / "bench"
    # seed 0 runs reset seeds B+0..B+3, seed 1 runs B+1..B+4: they share B+1..B+3
    write_cell(run, 0, 4, [1000, 300, 1000, 400])
    write_cell(run, 0, 16, [1000, 350, 1000, 1000])
    write_cell(run, 1, 4, [200, 1000, 500, 1000])
    write_cell(run, 1, 1, [10, 10, 10, 10])  # N = 1: not asked for
    cells = fa.load_cells(run, {4, 16})
    assert [(c.seed, c.n) for c in cells] == [(0, 16), (0, 4), (1, 4)]
    seed0_n4 = next(c for c in cells if (c.seed, c.n) == (0, 4))
    assert seed0_n4.reset_seeds == tuple(TEST_SEED_BASE + i for i in range(4))
    assert seed0_n4.fell == (False, True, False, True)
    seed1_n4 = cells[2]
    # shared reset seeds B+1, B+2, B+3: seed 0 falls (T, F, T), seed 1 falls (T, F, T): the same episodes
    assert fa.paired_phi(seed0_n4, seed1_n4) == pytest.approx(1.0)
    agree = fa.agreement(cells)
    assert agree["same_model_pairs"] == 1 and agree["other_model_pairs"] == 1
    assert agree["same_model_other_n"] == pytest.approx(
        fa.phi([False, True, False, True], [False, True, False, False])
    )
    assert agree["other_model_same_n"] == pytest.approx(1.0)
    row = fa.summarize("bench", cells, 1000)
    assert row["episodes"] == 12 and row["falls"] == 5 and row["median_fall_step"] == 350


def test_main_writes_the_table_and_refuses_folders_without_episodes(fa, tmp_path):
    run = tmp_path / "bench"
    write_cell(run, 0, 4, [1000, 300, 1000, 400])
    out = tmp_path / "out"
    fa.main(["--runs", str(run), "--n", "4", "--out", str(out)])
    table = (out / "table.md").read_text()
    assert (
        "| bench | 4 | 2 | 350 | 0.0 | 0.0 | 25.0 | 33.3 | 0.0 |" in table
    )  # falls at 300 and 400: (200, 300], (300, 400]
    assert (out / "plot.png").stat().st_size > 0
    assert json.loads((out / "results.json").read_text())["rows"][0]["falls_per_window"][2:4] == [1, 1]
    with pytest.raises(SystemExit, match="has no eval/ folder"):
        fa.main(["--runs", str(tmp_path / "missing"), "--out", str(out)])
    with pytest.raises(SystemExit, match="longer than --horizon 500"):
        fa.main(["--runs", str(run), "--n", "4", "--horizon", "500", "--out", str(out)])
    bare = tmp_path / "bare" / "eval" / "uniform_seed0" / "euler_N4"
    bare.mkdir(parents=True)
    (bare / "eval_info.json").write_text(json.dumps({"per_task": [{"metrics": {}}]}))
    with pytest.raises(SystemExit, match="no per-episode records"):
        fa.main(["--runs", str(tmp_path / "bare"), "--n", "4", "--out", str(out)])


def test_expert_profile_reads_the_first_episodes_speed_per_window_and_their_falls(fa, tmp_path, monkeypatch):
    import gymnasium as gym
    import minari
    import numpy as np

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    collector = minari.DataCollector(gym.make("Walker2d-v5", max_episode_steps=150))
    collector.action_space.seed(0)
    policies = [lambda: np.zeros(6), lambda: collector.action_space.sample()]  # standing still, then flailing
    for seed, act in zip(range(2), policies, strict=True):
        collector.reset(seed=seed)
        done = False
        while not done:
            _, _, term, trunc, _ = collector.step(act())
            done = term or trunc
    collector.create_dataset("test/walker2d/profile-v0", author="djfm tests")
    collector.close()
    data = {int(e.id): e for e in minari.load_dataset("test/walker2d/profile-v0").iterate_episodes()}
    profile = fa.expert_profile("test/walker2d/profile-v0", 2, horizon=200)
    first = np.concatenate([data[k].observations[:100, 8] for k in (0, 1)])
    assert profile["forward_speed_per_window"][0] == pytest.approx(float(first.mean()))
    second = [data[k].observations[100:200, 8] for k in (0, 1) if len(data[k].actions) > 100]
    assert second and any(data[k].terminations[-1] for k in (0, 1))  # one stands past step 100, one falls
    assert profile["forward_speed_per_window"][1] == pytest.approx(float(np.concatenate(second).mean()))
    assert profile["falls"] == [
        {"episode": k, "length": len(data[k].actions)} for k in (0, 1) if data[k].terminations[-1]
    ]
    with pytest.raises(SystemExit, match="has 2 episodes; --expert-episodes asked for 3"):
        fa.expert_profile("test/walker2d/profile-v0", 3, horizon=200)
