"""benchmarks/pool_seeds.py: two djfm-bench runs of other seeds become one table, or are refused."""

import json

import pytest

from helpers import load_benchmark

pool_seeds = load_benchmark("pool_seeds")


def fake_run(folder, seeds, successes, **plan_changes):
    """A djfm-bench folder with a plan and, per seed and N, an eval_info.json of 4 episodes."""
    plan = {"task": "pen", "env": "adroit/AdroitHandPenSparse-v1", "dataset": str(folder / "data"), "train_episodes": 30,
            "train_frames": 6000, "steps": 100, "batch_size": 8, "epochs": 1.0, "checkpoint_every_steps": 50,
            "seeds": seeds, "models": ["uniform"], "solvers": ["dense_jump"], "n_values": [1, 4], "eval_episodes": 4,
            "train_args": [], "eval_args": [], **plan_changes}
    folder.mkdir(parents=True)
    (folder / "plan.json").write_text(json.dumps(plan))
    for seed, wins in zip(seeds, successes, strict=True):
        for n in (1, 4):
            cell = folder / "eval" / f"uniform_seed{seed}" / f"dense_jump_N{n}"
            cell.mkdir(parents=True)
            flags = [i < wins for i in range(4)]
            (cell / "eval_info.json").write_text(json.dumps({
                "djfm_bench": {"sampler": "uniform", "seed": seed, "solver": "dense_jump", "n": n},
                "overall": {"n_episodes": 4, "avg_sum_reward": float(wins), "pc_success": 25.0 * wins},
                "per_task": [{"metrics": {"sum_rewards": [float(f) for f in flags], "successes": flags}}],
            }))
            (cell / "videos").mkdir()
    return folder


def test_two_runs_become_one_table_of_their_seeds(tmp_path):
    a = fake_run(tmp_path / "a", [0, 1], [4, 2])
    b = fake_run(tmp_path / "b", [2], [0])
    out = tmp_path / "pooled"
    assert pool_seeds.main([str(a), str(b), "--out", str(out)]) == 0
    result = json.loads((out / "results.json").read_text())
    assert result["plan"]["seeds"] == [0, 1, 2] and result["plan"]["pooled_from"] == [str(a), str(b)]
    cell = next(c for c in result["cells"] if c["n"] == 1)
    assert cell["episodes"] == 12 and cell["success_pc"] == pytest.approx(100 * 6 / 12)
    assert "seeds [0, 1, 2]" in (out / "table.md").read_text()
    assert not list(out.glob("eval/*/*/videos")) and (out / "plot.png").is_file()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_runs_made_on_two_cpus_pool_and_the_plan_names_both(tmp_path):
    a = fake_run(tmp_path / "a", [0], [4], cpu="Intel(R) Xeon(R) Processor")
    b = fake_run(tmp_path / "b", [1], [4], cpu="AMD EPYC")
    assert pool_seeds.pooled_plan([a, b])["cpu"] == "AMD EPYC + Intel(R) Xeon(R) Processor"
    assert "cpu" not in pool_seeds.pooled_plan([fake_run(tmp_path / "c", [2], [4])])


@pytest.mark.parametrize(
    ("change", "message"),
    [({"steps": 200}, "differs from .* in its plan's 'steps': 200 against 100"),
     ({"train_args": ["--policy.shortcut_fraction=0.25"]}, "in its plan's 'train_args'"),
     ({"versions": {"mujoco": "4.2.0"}}, r"'versions' \(package versions: the simulator changes the episodes")],
)
def test_runs_that_differ_beyond_their_seeds_are_refused(tmp_path, capsys, change, message):
    a = fake_run(tmp_path / "a", [0], [4])
    b = fake_run(tmp_path / "b", [1], [4], **change)
    assert pool_seeds.main([str(a), str(b), "--out", str(tmp_path / "pooled")]) == 1
    assert capsys.readouterr().err.count("only runs that differ in their seeds can be pooled") == 1
    assert not (tmp_path / "pooled").exists()
    with pytest.raises(ValueError, match=message):
        pool_seeds.pooled_plan([a, b])


def test_a_shared_seed_an_existing_out_and_a_missing_plan_are_refused(tmp_path, capsys):
    a = fake_run(tmp_path / "a", [0, 1], [4, 4])
    b = fake_run(tmp_path / "b", [1], [0])
    assert pool_seeds.main([str(a), str(b), "--out", str(tmp_path / "p")]) == 1
    assert "seed 1 is in both" in capsys.readouterr().err
    (tmp_path / "exists").mkdir()
    c = fake_run(tmp_path / "c", [2], [1])
    assert pool_seeds.main([str(a), str(c), "--out", str(tmp_path / "exists")]) == 1
    assert "exists; pick a new --out" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert pool_seeds.main([str(a), str(tmp_path / "empty"), "--out", str(tmp_path / "q")]) == 1
    assert "has no plan.json" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "c", "empty", "exists"]


def test_seeds_keeps_only_those_seeds_of_one_or_more_runs(tmp_path, capsys):
    a = fake_run(tmp_path / "a", [0, 1, 2], [4, 2, 0])
    out = tmp_path / "first_two"
    assert pool_seeds.main([str(a), "--seeds", "0", "1", "--out", str(out)]) == 0
    result = json.loads((out / "results.json").read_text())
    assert result["plan"]["seeds"] == [0, 1]
    cell = next(c for c in result["cells"] if c["n"] == 1)
    assert cell["episodes"] == 8 and cell["success_pc"] == pytest.approx(100 * 6 / 8)
    assert sorted(p.name for p in (out / "eval").iterdir()) == ["uniform_seed0", "uniform_seed1"]
    b = fake_run(tmp_path / "b", [3], [4])  # a run none of whose seeds is kept is left out
    assert pool_seeds.main([str(a), str(b), "--seeds", "2", "--out", str(tmp_path / "third")]) == 0
    assert json.loads((tmp_path / "third" / "results.json").read_text())["plan"]["pooled_from"] == [str(a)]
    assert pool_seeds.main([str(a), "--seeds", "1", "5", "--out", str(tmp_path / "bad")]) == 1
    assert "--seeds [5] are in none of" in capsys.readouterr().err and not (tmp_path / "bad").exists()
    with pytest.raises(SystemExit):
        pool_seeds.main([str(a), "--out", str(tmp_path / "one")])  # one run without --seeds: nothing to pool


def test_per_seed_data_pools_runs_trained_on_datasets_of_their_own_size(tmp_path, capsys):
    a = fake_run(tmp_path / "a", [0], [4], train_frames=54000, epochs=71.1)
    b = fake_run(tmp_path / "b", [1], [2], train_frames=52400, epochs=73.3)
    assert pool_seeds.main([str(a), str(b), "--out", str(tmp_path / "refused")]) == 1
    assert "in its plan's 'epochs': 73.3 against 71.1" in capsys.readouterr().err
    out = tmp_path / "pooled"
    assert pool_seeds.main([str(a), str(b), "--per-seed-data", "--out", str(out)]) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["seeds"] == [0, 1] and plan["train_frames"] == "52400-54000" and plan["epochs"] == "71.1-73.3"
    assert plan["per_seed"] == {
        "0": {"dataset": str(a / "data"), "train_frames": 54000, "epochs": 71.1, "checkpoint_every_steps": 50},
        "1": {"dataset": str(b / "data"), "train_frames": 52400, "epochs": 73.3, "checkpoint_every_steps": 50}}
    assert "52400-54000 frames" in (out / "table.md").read_text()
    c = fake_run(tmp_path / "c", [2], [1], steps=200)  # everything else must still agree
    assert pool_seeds.main([str(a), str(c), "--per-seed-data", "--out", str(tmp_path / "q")]) == 1
    assert "in its plan's 'steps': 200 against 100" in capsys.readouterr().err and not (tmp_path / "q").exists()
