"""Package versions recorded beside results, and the bench runner's refusal to mix cells made on others."""

import json
import platform
from importlib import metadata

import pytest

from lerobot_djfm.bench import runner
from lerobot_djfm.provenance import (
    NOT_INSTALLED,
    SIMULATION_STACK,
    cpu_model,
    stack_versions,
    version_mismatch,
)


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


def test_cpu_model_is_cpuinfos_model_name(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 9B14\n\nprocessor\t: 1\n"
                    "model name\t: AMD EPYC 9B14\n")
    assert cpu_model(info) == "AMD EPYC 9B14"
    assert cpu_model(tmp_path / "missing") == (platform.processor() or "unknown CPU")


def test_a_new_cell_records_the_versions_and_the_cpu(plan, monkeypatch):
    stamps = []
    monkeypatch.setattr(runner, "run_cell", lambda cmd, out, log, key, stamp: stamps.append(stamp))
    runner.eval_one(plan, plan.out / "ckpt", "uniform", 0, "dense_jump", 1)
    assert stamps[0]["versions"] == stack_versions() and stamps[0]["cpu"] == cpu_model()


class _Stop(Exception):
    pass


def test_a_run_folder_made_on_another_cpu_warns_and_goes_on(plan, monkeypatch, caplog):
    def stop(*_):
        raise _Stop  # the checks passed: the run would go on to convert

    monkeypatch.setattr(runner, "convert", stop)
    plan.out.mkdir(parents=True)
    (plan.out / "plan.json").write_text(json.dumps({"versions": stack_versions(), "cpu": "Some Other CPU"}))
    with pytest.raises(_Stop):
        runner.run(plan)
    assert f"was made on a Some Other CPU, this is a {cpu_model()}" in caplog.text
    caplog.clear()
    (plan.out / "plan.json").write_text(json.dumps({"versions": stack_versions(), "cpu": cpu_model()}))
    with pytest.raises(_Stop):
        runner.run(plan)
    assert "was made on a" not in caplog.text
