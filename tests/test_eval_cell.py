"""The reuse-or-rerun rule every eval-cell runner shares (runner.finished_cell / run_cell), and the
checkpoint listing the checkpoint pickers share (runner.numbered_checkpoints)."""

import json
import sys

import pytest

from lerobot_djfm.bench.runner import finished_cell, numbered_checkpoints, run_cell


def write_cell(out, n_episodes=3):
    out.mkdir(parents=True)
    (out / "eval_info.json").write_text(json.dumps({"overall": {"n_episodes": n_episodes, "pc_success": 50.0}}))


def test_missing_or_interrupted_cell_is_cleared_for_a_rerun(tmp_path):
    assert finished_cell(tmp_path / "never_run") is None
    partial = tmp_path / "partial"
    partial.mkdir()
    (partial / "videos").mkdir()  # lerobot-eval died before writing eval_info.json
    assert finished_cell(partial) is None
    assert not partial.exists()


def test_finished_cell_is_kept_only_when_accepted(tmp_path):
    cell = tmp_path / "cell"
    write_cell(cell, n_episodes=3)
    assert finished_cell(cell, lambda info: info["overall"]["n_episodes"] == 3)["overall"]["pc_success"] == 50.0
    assert (cell / "eval_info.json").is_file()
    assert finished_cell(cell, lambda info: info["overall"]["n_episodes"] == 5) is None  # made for other settings
    assert not cell.exists()


def test_run_cell_runs_the_command_and_stamps_its_result(tmp_path):
    out = tmp_path / "cell"
    script = (f"import json, pathlib; p = pathlib.Path({str(out)!r}); p.mkdir(); "
              "(p / 'eval_info.json').write_text(json.dumps({'overall': {'n_episodes': 2}}))")
    info = run_cell([sys.executable, "-c", script], out, tmp_path / "logs" / "cell.log", "stamp_key", {"seed": 7})
    assert info["stamp_key"]["seed"] == 7 and info["stamp_key"]["wall_s"] >= 0
    assert json.loads((out / "eval_info.json").read_text()) == info  # the stamp is on disk for the next run's check
    assert finished_cell(out, lambda i: i.get("stamp_key", {}).get("seed") == 7) == info


def test_run_cell_failure_names_the_command_and_log(tmp_path):
    log = tmp_path / "fail.log"
    with pytest.raises(RuntimeError, match=r"(?s)exit 3.*fail\.log.*boom"):
        run_cell([sys.executable, "-c", "import sys; print('boom'); sys.exit(3)"], tmp_path / "cell", log)
    assert "boom" in log.read_text()


def test_numbered_checkpoints_are_in_step_order_without_last(tmp_path):
    for name in ("000900", "1000", "005000", "last"):  # lerobot pads to 6 digits; order by value, not by name
        (tmp_path / "checkpoints" / name).mkdir(parents=True)
    assert [p.name for p in numbered_checkpoints(tmp_path)] == ["000900", "1000", "005000"]
    (tmp_path / "empty" / "checkpoints" / "last").mkdir(parents=True)
    for train_dir in (tmp_path / "empty", tmp_path / "never_trained"):
        with pytest.raises(FileNotFoundError, match=f"{train_dir} has no numbered checkpoint"):
            numbered_checkpoints(train_dir)
