"""benchmarks/ablation.py: every row's lerobot-train / lerobot-eval flags, applied to the paper preset
the way LeRobot's parser applies them, change exactly the fields they name (a misspelt or stale flag
would otherwise only fail half-way through an hour of training), and the rows that name a preset find it."""

import json
from pathlib import Path

import draccus
import pytest
from helpers import load_benchmark
from lerobot.configs.policies import PreTrainedConfig

import lerobot_djfm  # noqa: F401 - registers djfm

ROOT = Path(__file__).resolve().parents[1]
ablation = load_benchmark("ablation")


def _parse(preset: Path, flags, tmp_path):
    """The preset's policy section with the flags on top, through draccus as lerobot-train does."""
    raw = json.loads(preset.read_text())["policy"]
    base = draccus.decode(PreTrainedConfig, raw)
    body = tmp_path / "policy.json"
    body.write_text(json.dumps({k: v for k, v in raw.items() if k != "type"}))
    args = [f.replace("--policy.", "--", 1) for f in flags]
    return base, draccus.parse(type(base), config_path=str(body), args=args)


def _changed(base, cfg) -> set[str]:
    return {k for k in vars(base) if getattr(base, k) != getattr(cfg, k)}


def _named(flags) -> set[str]:
    return {f.removeprefix("--policy.").split("=", 1)[0] for f in flags}


@pytest.mark.parametrize("task", ["walker2d", "pen"])
@pytest.mark.parametrize("name", [n for n, r in ablation.ROWS.items() if r.train_args or r.eval_args])
def test_row_flags_change_exactly_the_fields_they_name(name, task, tmp_path):
    row = ablation.ROWS[name]
    flags = row.train_args + row.eval_args
    base, cfg = _parse(row.preset(task), flags, tmp_path)
    # chunk4's n_action_steps=1 is already the preset's value: a flag may restate a field, never miss one
    changed = _changed(base, cfg)
    assert changed <= _named(flags), name
    # every row changes something, but the recipe row's noise_scale 1 pin restates the pen preset's own value
    assert changed or flags == (ablation.SAMPLE_N01,), name
    if row.config == "recipe":
        assert cfg.noise_scale == 1.0, name  # measured from N(0, I), whatever the preset samples with now
    assert all(f.startswith("--policy.") for f in flags), "ablation rows change the policy only"


@pytest.mark.parametrize("task", ["walker2d", "pen"])
def test_rows_naming_a_preset_find_it(task):
    for name, row in ablation.ROWS.items():
        if row.config:
            path = row.preset(task)
            assert path.is_file(), f"row {name!r} needs {path}"
            assert json.loads(path.read_text())["policy"]["type"] == "djfm"


def test_a_misspelt_row_flag_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        _parse(ROOT / "configs" / "walker2d_beta.json", ["--policy.ema_decy=0.999"], tmp_path)
    assert "unrecognized arguments: --ema_decy=0.999" in capsys.readouterr().err


def test_tuned_row_takes_the_jump_point_djfm_tune_chose(tmp_path):
    tune = tmp_path / "tune.json"
    tune.write_text(json.dumps({"method": "jacobian", "chosen": {"solver": "dense_jump", "jump_t": 0.578125,
                                                                 "num_inference_steps": 2}}))
    ablation.add_tuned_row(tune)
    try:
        row = ablation.ROWS["tuned"]
        assert not row.retrain and row.model == "beta"
        base, cfg = _parse(ROOT / "configs" / "walker2d_beta.json", row.eval_args, tmp_path)
        assert _changed(base, cfg) == {"jump_t"} and cfg.jump_t == 0.578125
    finally:
        del ablation.ROWS["tuned"]
