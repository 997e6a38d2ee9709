"""Package versions recorded beside results, and the bench runner's refusal to mix cells made on others."""

import json
from importlib import metadata

import pytest

from lerobot_djfm.bench import runner
from lerobot_djfm.provenance import NOT_INSTALLED, SIMULATION_STACK, stack_versions, version_mismatch


def test_stack_versions_are_the_installed_ones():
    versions = stack_versions()
    assert list(versions) == list(SIMULATION_STACK)
    assert versions["mujoco"] == metadata.version("mujoco") and versions["torch"] == metadata.version("torch")
    assert stack_versions(("no-such-distribution-djfm",)) == {"no-such-distribution-djfm": NOT_INSTALLED}


@pytest.mark.parametrize(
    ("recorded", "current", "expected"),
    [(None, {"mujoco": "4.2.0"}, []),  # made before versions were kept: nothing to compare
     ({}, {"mujoco": "4.2.0"}, []),
     ({"mujoco": "3.17.0"}, {"mujoco": "3.17.0", "torch": "2.11.0"}, []),  # only recorded names count
     ({"mujoco": "3.17.0", "torch": "2.11.0"}, {"mujoco": "4.2.0", "torch": "2.11.0"}, ["mujoco 3.17.0 -> 4.2.0"]),
     ({"torch": "2.11.0", "mujoco": "3.17.0"}, {}, [f"mujoco 3.17.0 -> {NOT_INSTALLED}", f"torch 2.11.0 -> {NOT_INSTALLED}"])],
)
def test_version_mismatch_names_each_changed_package(recorded, current, expected):
    assert version_mismatch(recorded, current) == expected


def _finished_cell(plan, versions):
    out = plan.eval_dir("uniform", 0, "dense_jump", 1)
    out.mkdir(parents=True)
    stamp = {"sampler": "uniform", "seed": 0, "solver": "dense_jump", "n": 1, **({"versions": versions} if versions else {})}
    (out / "eval_info.json").write_text(json.dumps({"overall": {"n_episodes": 2}, "djfm_bench": stamp}))
    return out


@pytest.fixture
def plan(tmp_path):
    from lerobot_djfm.bench.tasks import TASKS

    return runner.BenchPlan(task=TASKS["pen"], out=tmp_path / "run", seeds=[0], models=["uniform"],
                            solvers=["dense_jump"], n_values=[1], eval_episodes=2, episodes=1)


def test_a_cell_made_on_other_versions_is_refused_not_rerun(plan, monkeypatch):
    monkeypatch.setattr(runner, "run_cell", lambda *a, **k: pytest.fail("a finished cell must not be rerun"))
    old = {**stack_versions(), "mujoco": "3.17.0-other"}
    out = _finished_cell(plan, old)
    with pytest.raises(RuntimeError, match=r"mujoco 3\.17\.0-other -> .*would mix two simulators"):
        runner.eval_one(plan, plan.out / "ckpt", "uniform", 0, "dense_jump", 1)
    assert (out / "eval_info.json").is_file()  # kept as it was


@pytest.mark.parametrize("versions", [None, "current"])
def test_a_cell_made_on_these_versions_or_unrecorded_is_kept(plan, monkeypatch, versions):
    monkeypatch.setattr(runner, "run_cell", lambda *a, **k: pytest.fail("a finished cell must not be rerun"))
    _finished_cell(plan, stack_versions() if versions else None)
    assert runner.eval_one(plan, plan.out / "ckpt", "uniform", 0, "dense_jump", 1).is_file()


def test_a_run_folder_planned_on_other_versions_is_refused_before_any_step(plan, monkeypatch):
    monkeypatch.setattr(runner, "convert", lambda *a: pytest.fail("nothing may run"))
    plan.out.mkdir(parents=True)
    (plan.out / "plan.json").write_text(json.dumps({"versions": {**stack_versions(), "numpy": "0.0-other"}}))
    with pytest.raises(RuntimeError, match=rf"{plan.out} was made with other package versions \(numpy 0\.0-other ->"):
        runner.run(plan)
