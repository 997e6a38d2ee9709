"""djfm-bench's argument checks: flags it sets itself are refused in --train-arg / --eval-arg (they would win on the
lerobot command line while plan.json and the table state the bench's value)."""

import pytest

from lerobot_djfm.bench.cli import OWNED_EVAL_FLAGS, OWNED_TRAIN_FLAGS, main


def run_args(tmp_path, *extra):
    return ["run", "walker2d", "--out", str(tmp_path / "bench"), "--dataset-root", str(tmp_path / "no_data"),
            "--steps", "10", *extra]


@pytest.mark.parametrize(("option", "flag", "use"), [
    *(("--train-arg", flag, use) for flag, use in OWNED_TRAIN_FLAGS.items()),
    *(("--eval-arg", flag, use) for flag, use in OWNED_EVAL_FLAGS.items()),
])
def test_a_flag_the_bench_sets_is_refused_with_the_option_to_use(tmp_path, capsys, option, flag, use):
    with pytest.raises(SystemExit) as exit_info:
        main(run_args(tmp_path, f"{option}={flag}=7"))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"{option}={flag}=7: djfm-bench sets {flag} itself; use {use}" in err
    assert not (tmp_path / "bench").exists()  # refused before anything is written


def test_the_batch_size_the_archived_b256_runs_passed_through_train_arg_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(run_args(tmp_path, "--train-arg=--batch_size=256"))
    assert "use --batch-size" in capsys.readouterr().err


def test_other_flags_pass_the_check(tmp_path, capsys):
    # past the argument checks, the run stops at the missing dataset (exit 1, not the parser's 2)
    code = main(run_args(tmp_path, "--train-arg=--policy.velocity_dims=[256,256,256]", "--train-arg=--policy.device=cuda",
                         "--eval-arg=--policy.warm_start_t=0.2", "--eval-arg=--env.max_episode_steps=30"))
    assert code == 1
    assert "is not a LeRobotDataset" in capsys.readouterr().err
