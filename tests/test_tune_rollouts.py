"""djfm-tune --method rollouts: the choice rule on known score tables, then the command end to end
through LeRobot's own lerobot-eval on a real env (Walker2d-v5, short episodes)."""

import json

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from helpers import use_cli_env
from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy, make_djfm_pre_post_processors
from lerobot_djfm.analysis import autotune
from lerobot_djfm.analysis.rollouts import cell_name, rollout_cells
from lerobot_djfm.analysis.tune_cli import main


# --- the rule ------------------------------------------------------------------------------------
def test_jump_is_the_best_mean_over_budgets_and_n_the_cheapest_near_the_best():
    scores = {(0.5, 1): 40.0,
              (0.3, 2): 90.0, (0.3, 4): 10.0, (0.3, 16): 20.0,  # one lucky cell, mean 40
              (0.5, 2): 60.0, (0.5, 4): 70.0, (0.5, 16): 71.0,  # mean 67
              (0.7, 2): 50.0, (0.7, 4): 60.0, (0.7, 16): 65.0}  # mean 58.3
    rule = autotune.choose_by_rollouts(scores, tolerance=0.02)
    assert rule["jump_t"] == 0.5 and rule["jump_scores"][0.3] == pytest.approx(40.0)
    assert rule["by_n"] == {1: 40.0, 2: 60.0, 4: 70.0, 16: 71.0}
    assert rule["num_inference_steps"] == 4  # 70 >= 71 - 0.02 * 71; 60 is not
    assert autotune.choose_by_rollouts(scores, tolerance=0.0)["num_inference_steps"] == 16
    assert autotune.choose_by_rollouts(scores, tolerance=0.5)["num_inference_steps"] == 1  # 40 >= 35.5


def test_ties_keep_the_paper_jump_and_negative_scores_work():
    tied = {(0.3, 2): 5.0, (0.5, 2): 5.0, (0.7, 2): 5.0}
    assert autotune.choose_by_rollouts(tied)["jump_t"] == 0.5
    assert autotune.choose_by_rollouts({(0.3, 2): 5.0, (0.7, 2): 5.0})["jump_t"] == 0.3  # equally near: the earlier
    # returns can be negative (Adroit pen): best - tol x |best| still lies below the best
    neg = {(0.5, 1): -10.2, (0.5, 2): -10.0, (0.5, 4): -12.0}
    assert autotune.choose_by_rollouts(neg, tolerance=0.05)["num_inference_steps"] == 1  # -10.2 >= -10.5
    assert autotune.choose_by_rollouts(neg, tolerance=0.01)["num_inference_steps"] == 2
    only_one = autotune.choose_by_rollouts({(0.5, 1): 3.0})
    assert (only_one["jump_t"], only_one["num_inference_steps"]) == (0.5, 1)
    with pytest.raises(ValueError, match="tolerance must be >= 0"):
        autotune.choose_by_rollouts(neg, tolerance=-1)
    with pytest.raises(ValueError, match="empty"):
        autotune.choose_by_rollouts({})


def test_n1_is_evaluated_once():
    assert rollout_cells([0.3, 0.7], [4, 1, 2]) == [(0.5, 1), (0.3, 2), (0.3, 4), (0.7, 2), (0.7, 4)]
    assert rollout_cells([0.3], [2]) == [(0.3, 2)]
    assert cell_name(0.5, 1) == "N1" and cell_name(0.3, 16) == "jump0.3_N16"


# --- the command ---------------------------------------------------------------------------------
def walker_checkpoint(directory):
    """An untrained djfm policy with Walker2d's shapes (17-dim state, 6-dim action): the rule is
    checked against the scores the rollouts recorded, so the policy need not walk."""
    cfg = DenseJumpFlowConfig(device="cpu", obs_encoder_dims=(16,), velocity_dims=(32,))
    cfg.input_features = {"observation.state": PolicyFeature(type=FeatureType.STATE, shape=(17,))}
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(6,))}
    torch.manual_seed(0)
    policy = DenseJumpFlowPolicy(cfg)
    stats = {"observation.state": {"mean": torch.zeros(17), "std": torch.ones(17)},
             "action": {"mean": torch.zeros(6), "std": torch.full((6,), 0.3)}}
    pre, post = make_djfm_pre_post_processors(cfg, stats)
    for obj in (policy, pre, post):
        obj.save_pretrained(directory)
    return directory


@pytest.mark.slow
def test_djfm_tune_rollouts_end_to_end(tmp_path, monkeypatch, capsys):
    use_cli_env(monkeypatch, tmp_path)
    ckpt = walker_checkpoint(tmp_path / "pretrained_model")
    out = tmp_path / "tune"
    args = [str(ckpt), "--method", "rollouts", "--task", "walker2d", "--episodes", "2", "--jump-values", "0.3", "0.5",
            "--n-values", "1", "2", "--metric", "return", "--eval-batch-size", "2", "--validation-seed", "777",
            "--eval-arg=--env.max_episode_steps=15", "--out", str(out)]
    assert main(args) == 0
    summary = json.loads((out / "tune.json").read_text())
    cells = {(r["jump_t"], r["n"]): r for r in summary["rollouts"]}
    assert list(cells) == [(0.5, 1), (0.3, 2), (0.5, 2)]
    assert all(r["n_episodes"] == 2 for r in cells.values())
    assert summary["validation_episodes"] == {"per_cell": 2, "seeds": [777, 778]}
    # the choice is the documented rule applied to the recorded returns
    expected = autotune.choose_by_rollouts({c: r["avg_return"] for c, r in cells.items()}, 0.02)
    chosen = summary["chosen"]
    assert (chosen["jump_t"], chosen["num_inference_steps"]) == (expected["jump_t"], expected["num_inference_steps"])
    config = json.loads((ckpt / "config.json").read_text())
    assert (config["solver"], config["jump_t"], config["num_inference_steps"]) == (
        "dense_jump", chosen["jump_t"], chosen["num_inference_steps"])
    assert (out / "tune.png").stat().st_size > 10_000
    # every cell ran LeRobot's eval with its own solver fields, on the validation seeds
    log = (out / "rollouts" / "logs" / "jump0.3_N2.log").read_text().splitlines()[0]
    for flag in ("--policy.solver=dense_jump", "--policy.jump_t=0.3", "--policy.num_inference_steps=2", "--seed=777"):
        assert flag in log.split()
    printed = capsys.readouterr().out
    assert "jump_t = 0.3, N =   2: validation success" in printed

    # a rerun reuses every finished cell, although the tune rewrote config.json
    infos = sorted(out.glob("rollouts/*/eval_info.json"))
    stamps = {p: p.stat().st_mtime_ns for p in infos}
    assert main([*args, "--dry-run"]) == 0
    assert {p: p.stat().st_mtime_ns for p in infos} == stamps
    # another validation seed is another set of episodes: every cell reruns
    assert main([*args[:-1], str(out), "--validation-seed", "778", "--dry-run"]) == 0
    assert all(p.stat().st_mtime_ns != stamps[p] for p in infos)


@pytest.mark.slow
def test_djfm_tune_rollouts_refuses_bad_input(tmp_path, monkeypatch, capsys):
    use_cli_env(monkeypatch, tmp_path)
    ckpt = walker_checkpoint(tmp_path / "pretrained_model")
    base = [str(ckpt), "--out", str(tmp_path / "out")]
    for flags, message in [
        (["--method", "rollouts"], "--method rollouts needs --task (the env the checkpoint acts in): one of humanoidstandup, pen, walker2d"),
        (["--method", "rollouts", "--task", "walker2d", "--jump-values", "0.5", "1.2"],
         "--jump-values must be distinct numbers in (0, 1), got [0.5, 1.2]"),
        (["--method", "rollouts", "--task", "walker2d", "--episodes", "0"], "--episodes must be >= 1, got 0"),
        (["--method", "rollouts", "--task", "walker2d", "--tolerance", "-1"], "--tolerance must be >= 0"),
        (["--method", "jacobian"], "--method jacobian needs --dataset-root, --repo-id, --heldout-episodes"),
        (["--method", "rollouts", "--task", "atari"], "argument --task: invalid choice: 'atari'"),
    ]:
        with pytest.raises(SystemExit) as exit_info:
            main([*base, *flags])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert message in err, err
    # a checkpoint for another env: LeRobot's eval is refused before any rollout, and nothing is written
    config = json.loads((ckpt / "config.json").read_text())
    assert main([*base, "--method", "rollouts", "--task", "pen", "--episodes", "1", "--n-values", "1"]) == 1
    err = capsys.readouterr().err
    assert "observation.state" in err and "step failed" in err, err[-2000:]
    assert json.loads((ckpt / "config.json").read_text()) == config and not (ckpt / "config.json.orig").exists()
