"""benchmarks/ensemble_rollouts.py: the action average and the rollout loop, in the benchmark's Walker2d-v5."""

import json

import numpy as np
import pytest
import torch

from helpers import load_benchmark, tiny_flow_checkpoint


@pytest.fixture(scope="module")
def ens():
    return load_benchmark("ensemble_rollouts")


def _checkpoint(folder, seed):
    """An untrained Walker2d-shaped djfm checkpoint (17-D state, 6-D action) with its processors."""
    return tiny_flow_checkpoint(folder, 17, 6, seed=seed)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    base = tmp_path_factory.mktemp("ens")
    return [_checkpoint(base / f"seed{s}", s) for s in (0, 1)]


def test_act_is_the_mean_of_the_members_unnormalised_actions(ens, checkpoints):
    a, b = (ens.load_member(c, "euler", 2, 0.0) for c in checkpoints)
    obs = np.random.default_rng(0).normal(size=(3, 17)).astype(np.float32)
    noise = torch.randn(3, 6)
    one_a, one_b = ens.act([a], obs, noise), ens.act([b], obs, noise)
    assert not np.allclose(one_a, one_b)  # two different members
    np.testing.assert_allclose(ens.act([a, b], obs, noise), (one_a + one_b) / 2, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(ens.act([a, a], obs, noise), one_a, rtol=1e-6, atol=1e-7)
    # noise_scale 0: the start noise does not matter
    np.testing.assert_array_equal(ens.act([a], obs, -noise), one_a)
    # unnormalised: the member's own action = postprocessor(predicted chunk)
    with torch.no_grad():
        expected = a.postprocessor(a.predict_action_chunk(a.preprocessor({"observation.state": torch.as_tensor(obs)}), noise=noise)[:, 0])
    np.testing.assert_allclose(one_a, expected.numpy(), rtol=1e-6)


def test_rollouts_and_the_written_table(ens, checkpoints, tmp_path):
    a = ens.load_member(checkpoints[0], "euler", 1, 0.0)
    single = ens.rollouts([a], "Walker2d-v5", 3, 5, 2, 7, "member")
    twice = ens.rollouts([a, a], "Walker2d-v5", 3, 5, 2, 7, "ensemble")
    assert len(single["returns"]) == 3 and single["returns"] == pytest.approx(twice["returns"])  # same episodes, same actions
    # an untrained policy falls: success (survival) 0 of 3, with its Wilson interval
    assert single["success_pct"] == 0.0 and single["success_ci"][0] == pytest.approx(0.0, abs=1e-9) and 0 < single["success_ci"][1] < 100
    assert ens.main(["--checkpoints", *map(str, checkpoints), "--episodes", "2", "--n", "1", "2", "--members",
                     "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "ensemble.json").read_text())
    assert [(r["label"], r["n"]) for r in summary["rows"]] == [
        (label, n) for n in (1, 2) for label in ("member 0", "member 1", "ensemble of 2")]
    table = (tmp_path / "out" / "ensemble.md").read_text()
    assert "| ensemble of 2 |" in table and "N=2" in table and not list((tmp_path / "out").glob("*.tmp"))


def test_refuses_bad_input(ens, checkpoints, tmp_path):
    with pytest.raises(SystemExit, match=">= 2 checkpoints, got 1"):
        ens.main(["--checkpoints", str(checkpoints[0]), "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit, match="not a djfm pretrained_model folder"):
        ens.main(["--checkpoints", str(checkpoints[0]), str(tmp_path / "missing"), "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit, match="--episodes must be >= 1, got 0"):
        ens.main(["--checkpoints", *map(str, checkpoints), "--episodes", "0", "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit, match=r"reads 17-D states and writes 6-D actions, but Hopper-v5 has 11-D observations and 3-D"):
        ens.main(["--checkpoints", *map(str, checkpoints), "--task", "Hopper-v5", "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit, match="unknown task 'Walker2d-v9'; expected a djfm benchmark task"):
        ens.main(["--checkpoints", *map(str, checkpoints), "--task", "Walker2d-v9", "--out", str(tmp_path / "o")])
    assert not (tmp_path / "o").exists()
