"""benchmarks/step_gap.py on a checkpoint with a known field: v = g(o) - a_t, whose N Euler steps
from 0 reach g (1 - (1 - 1/N)^N) exactly."""

import json

import numpy as np
import pytest

from helpers import load_benchmark
from test_analysis_velocity_field import affine_dataset, known_field_checkpoint

step_gap = load_benchmark("step_gap")


def test_gaps_and_errors_are_the_known_fields(tmp_path):
    weights, bias, states, actions = affine_dataset(tmp_path / "data")
    field = known_field_checkpoint(tmp_path / "field", weights, bias, states, actions)
    out = tmp_path / "gap"
    args = [str(field), "--labels", "field", "--dataset-root", str(tmp_path / "data"), "--repo-id", "local/affine",
            "--out", str(out), "--state-noise", "0", "0.5"]
    assert step_gap.main(args) == 0
    result = json.loads((out / "results.json").read_text())
    rows = result["rows"]
    assert set(rows) == {"field", "field, states + 0.5 std"} and result["meta"]["frames"] == 75
    # every frame: recorded = mu + sd g, a_N = mu + sd g (1 - c_N), c_N = (1 - 1/N)^N
    recorded = np.concatenate([actions[:25], actions[25:], actions[:25]])
    spread = np.abs(recorded - actions.mean(0)).mean()
    c = {n: (1 - 1 / n) ** n for n in step_gap.N_VALUES}
    for n in step_gap.N_VALUES:
        gap, error = rows["field"][str(n)]
        assert gap == pytest.approx(abs(c[64] - c[n]) * spread, rel=1e-4, abs=1e-6)
        assert error == pytest.approx(c[n] * spread, rel=1e-4, abs=1e-6)
    # moved states: other actions, still the same field, so the same ratios between the gaps
    moved = rows["field, states + 0.5 std"]
    assert moved["1"][1] > rows["field"]["1"][1]
    assert moved["2"][0] / moved["1"][0] == pytest.approx((c[64] - c[2]) / c[64], rel=1e-3)
    assert "| field | " in (out / "table.md").read_text()


def test_bad_arguments_are_named(tmp_path, capsys):
    with pytest.raises(SystemExit):
        step_gap.main(["a", "b", "--labels", "x", "--dataset-root", "d", "--repo-id", "r", "--out", str(tmp_path)])
    assert "--labels needs one name per checkpoint: 2 checkpoints, 1 labels" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        step_gap.main(["a", "--labels", "x", "--dataset-root", "d", "--repo-id", "r", "--out", str(tmp_path),
                       "--state-noise", "-1"])
    assert "--state-noise values must lie in [0, 10)" in capsys.readouterr().err
    assert step_gap.main(["missing", "--labels", "x", "--dataset-root", str(tmp_path / "none"), "--repo-id", "r",
                          "--out", str(tmp_path / "o")]) == 1
    assert "no LeRobotDataset at" in capsys.readouterr().err and not (tmp_path / "o").exists()
