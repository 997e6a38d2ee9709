"""benchmarks/expert_bar.py: experts on the bench's test episodes, and policies paired with them per episode."""

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import load_benchmark

from lerobot_djfm.bench.runner import TEST_SEED_BASE


@pytest.fixture(scope="module")
def eb():
    return load_benchmark("expert_bar")


def write_cell(run: Path, seed: int, n: int, successes: list[bool]) -> None:
    cell = run / "eval" / f"uniform_seed{seed}" / f"dense_jump_N{n}"
    cell.mkdir(parents=True)
    episodes = [{"return": 1.0, "length": 10, "success": ok} for ok in successes]
    (cell / "eval_info.json").write_text(json.dumps({"per_task": [{"metrics": {"djfm_episodes": episodes}}]}))


def expert_rows(per_seed: dict[int, list[bool]]) -> list[dict]:
    return [
        {"seed": s, "reset_seed": TEST_SEED_BASE + s + i, "success": ok, "return": 2.0 * ok, "length": 10}
        for s, oks in per_seed.items() for i, ok in enumerate(oks)
    ]


def test_compare_pairs_each_policy_episode_with_the_experts_on_the_same_seed_and_reset_seed(eb, tmp_path):
    run = tmp_path / "bench"
    write_cell(run, 0, 1, [True, False, False, True])
    write_cell(run, 1, 1, [True, True, False, True])
    expert = expert_rows({0: [True, True, False, True], 1: [False, True, True, True]})
    (row,) = eb.compare(run, "pen", expert)
    assert (row["solver"], row["n"], row["episodes"]) == ("dense_jump", 1, 8)
    assert row["policy_successes"] == 5 and row["expert_successes"] == 6
    # the expert fails seed 0's episode 2 (so does the policy) and seed 1's episode 0 (the policy succeeds)
    assert row["expert_failed"] == 2 and row["policy_ok_where_expert_failed"] == 1
    # the expert succeeds on 6; the policy fails seed 0's episode 1 and seed 1's episode 2 of those
    assert row["expert_ok"] == 6 and row["policy_failed_where_expert_ok"] == 2
    policy_fail = [False, True, True, False, False, False, True, False]
    expert_fail = [False, False, True, False, True, False, False, False]
    assert row["phi_failures"] == pytest.approx(float(np.corrcoef(policy_fail, expert_fail)[0, 1]))
    assert row["paired_p"] == pytest.approx(2 * (1 + 3) / 8)  # discordant 1 vs 2: exact McNemar


def test_compare_refuses_a_policy_episode_the_expert_did_not_run(eb, tmp_path):
    run = tmp_path / "bench"
    write_cell(run, 2, 4, [True, True])
    with pytest.raises(SystemExit, match="seed 2 has test episode 100002"):
        eb.compare(run, "walker", expert_rows({0: [True, True]}))


def test_main_reuses_expert_episodes_and_writes_both_tables(eb, tmp_path):
    run = tmp_path / "pen_bench"
    write_cell(run, 0, 2, [True, False])
    earlier = tmp_path / "earlier.json"
    experts = {"walker": expert_rows({0: [True, True]}), "pen_stochastic": expert_rows({0: [False, False]}),
               "pen": expert_rows({0: [True, False]})}
    rolled = {"command": "python benchmarks/expert_bar.py --seeds 0", "date": "2026-01-01", "machine": "m", "git": "abc"}
    earlier.write_text(json.dumps({"experts": experts, "meta": {**rolled, "rollouts": rolled}}))
    out = tmp_path / "out"
    eb.main(["--experts-from", str(earlier), "--pen-runs", str(run), "--out", str(out)])
    table = (out / "table.md").read_text()
    assert "| pen_stochastic | 2 | 0.0% [0, 66] |" in table
    assert "| pen_bench | pen_stochastic | dense_jump N=2 | 50.0% [9, 91] | 0.0% [0, 66] | 1/2 (50%) | 0/0 | nan | 1 |" in table
    saved = json.loads((out / "results.json").read_text())
    assert saved["experts"] == experts and saved["rows"][0]["policy_successes"] == 1
    assert saved["meta"]["rollouts"] == rolled and "rolled out by `python benchmarks/expert_bar.py --seeds 0`" in table
    with pytest.raises(SystemExit):
        eb.main(["--experts-from", str(tmp_path / "missing.json"), "--out", str(out)])
    with pytest.raises(SystemExit):  # no expert weights there: refused before any rollout
        eb.main(["--experts-dir", str(tmp_path), "--out", str(out)])


def test_expert_episodes_roll_a_scripted_pen_actor_through_lerobots_eval_on_the_test_seeds(eb, tmp_path):
    # a random DAPG-shaped network (45 observations -> 24 actions): a real env run, not the real expert
    rng = np.random.default_rng(0)
    hidden = 8
    weights = {
        "w0": rng.normal(size=(hidden, 45)), "b0": np.zeros(hidden), "w1": rng.normal(size=(hidden, hidden)),
        "b1": np.zeros(hidden), "w2": rng.normal(size=(24, hidden)), "b2": np.zeros(24),
        "in_shift": np.zeros(45), "in_scale": np.ones(45), "out_shift": np.zeros(24), "out_scale": np.ones(24),
        "log_std": np.full(24, -1.0),
    }
    np.savez(tmp_path / "pen_dapg.npz", **weights)
    rows = eb.expert_episodes("pen_stochastic", tmp_path, seeds=[3], episodes=2, batch_size=2)
    assert [r["reset_seed"] for r in rows] == [TEST_SEED_BASE + 3, TEST_SEED_BASE + 4]
    assert all(r["seed"] == 3 and 1 <= r["length"] <= 200 for r in rows)
    with pytest.raises(ValueError, match="unknown expert 'hopper'"):
        eb.run_expert("hopper", tmp_path, 1, 1, 0)
