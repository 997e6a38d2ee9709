"""benchmarks/reproduce_cell.py: the episode count it reports, and what it refuses before evaluating."""

import json

import pytest
from helpers import load_benchmark

reproduce_cell = load_benchmark("reproduce_cell")


def test_same_episodes_counts_equal_returns_on_the_same_resets():
    assert reproduce_cell.same_episodes([8.2, -20.0, 5.1], [8.2, -20.0, 5.0]) == 2
    assert reproduce_cell.same_episodes([8.2], [8.2 + 1e-12]) == 1  # float noise of the same episode
    with pytest.raises(ValueError, match="the cells have 2 and 3 episodes"):
        reproduce_cell.same_episodes([1.0, 2.0], [1.0, 2.0, 3.0])


def test_episode_returns_come_from_the_per_episode_records():
    info = {"per_task": [{"metrics": {"djfm_episodes": [{"return": 8.3, "success": True}, {"return": -20, "success": False}]}}]}
    assert reproduce_cell.episode_returns(info) == [8.3, -20.0]


def test_a_missing_archive_model_or_cell_is_named(tmp_path, capsys):
    model = tmp_path / "model"
    base = ["--model", str(model), "--seed", "0", "--n", "1", "--mujoco", "4.0.1"]
    with pytest.raises(SystemExit):
        reproduce_cell.main(["--archive", str(tmp_path / "nowhere"), *base])
    assert "has no plan.json: not a djfm-bench run folder" in capsys.readouterr().err
    archive = tmp_path / "run"
    archive.mkdir()
    (archive / "plan.json").write_text(json.dumps({"task": "pen"}))
    with pytest.raises(SystemExit):
        reproduce_cell.main(["--archive", str(archive), *base])
    assert f"--model {model} is not a saved policy" in capsys.readouterr().err
    model.mkdir()
    (model / "config.json").write_text("{}")
    with pytest.raises(FileNotFoundError, match=r"has no cell uniform seed 0 dense_jump N=1"):
        reproduce_cell.main(["--archive", str(archive), *base])


def test_code_tree_extracts_a_commits_package_and_names_a_bad_commit(tmp_path):
    tree = reproduce_cell.code_tree("HEAD", tmp_path / "code")
    assert (tree / "lerobot_djfm" / "__init__.py").is_file() and (tree / "lerobot_djfm" / "provenance.py").is_file()
    with pytest.raises(ValueError, match=r"--code no-such-commit-djfm: git archive failed"):
        reproduce_cell.code_tree("no-such-commit-djfm", tmp_path / "other")


@pytest.mark.parametrize(("flags", "message"), [(["--episodes", "15"], "--episodes 15: expected a positive multiple of 10"),
                                                (["--episodes", "0"], "--episodes 0: expected a positive multiple"),
                                                (["--env", "MKL_CBWR"], "--env 'MKL_CBWR': expected NAME=VALUE")])
def test_bad_episodes_or_env_are_refused(tmp_path, capsys, flags, message):
    with pytest.raises(SystemExit):
        reproduce_cell.main(["--archive", str(tmp_path), "--model", str(tmp_path), "--seed", "0", "--n", "1",
                             "--mujoco", "4.0.1", *flags])
    assert message in capsys.readouterr().err
