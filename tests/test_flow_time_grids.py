from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lerobot_djfm.flow.time_grids import dense_jump_grid, make_time_grid, uniform_grid


def test_uniform_exact():
    assert uniform_grid(1) == [0.0, 1.0]
    assert uniform_grid(4) == [0.0, 0.25, 0.5, 0.75, 1.0]


def test_dense_jump_exact():
    assert dense_jump_grid(1, 0.5) == [0.0, 1.0]  # one jump from 0: same as 1-step Euler
    assert dense_jump_grid(2, 0.5) == [0.0, 0.5, 1.0]
    assert dense_jump_grid(3, 0.5) == [0.0, 0.25, 0.5, 1.0]
    # 0.4 * 3 / 4 rounds to 0.30000000000000004 in binary; the jump point itself is exact.
    assert dense_jump_grid(5, 0.4) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 1.0], abs=1e-15)
    assert dense_jump_grid(5, 0.4)[-2] == 0.4


def test_dense_jump_n4_step_sizes():
    grid = dense_jump_grid(4, 0.5)
    steps = [Fraction(b).limit_denominator(1000) - Fraction(a).limit_denominator(1000) for a, b in zip(grid, grid[1:])]
    assert steps == [Fraction(1, 6)] * 3 + [Fraction(1, 2)]


def test_make_time_grid_dispatch_and_errors():
    assert make_time_grid("euler", 2, 0.9) == [0.0, 0.5, 1.0]  # jump_t ignored by euler
    assert make_time_grid("dense_jump", 2, 0.9) == [0.0, 0.9, 1.0]
    with pytest.raises(ValueError, match="unknown solver 'rk4'; valid: euler, dense_jump"):
        make_time_grid("rk4", 4)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="num_inference_steps must be an integer >= 1"):
            uniform_grid(bad)
    for bad in (0.0, 1.0, -0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match=r"jump_t must lie in the open interval \(0, 1\)"):
            dense_jump_grid(4, bad)


def _check_grid(grid, n):
    assert len(grid) == n + 1  # exactly n velocity evaluations
    assert grid[0] == 0.0 and grid[-1] == 1.0
    assert all(b > a for a, b in zip(grid, grid[1:]))


@given(n=st.integers(1, 512))
def test_uniform_properties(n):
    grid = uniform_grid(n)
    _check_grid(grid, n)
    assert max(b - a for a, b in zip(grid, grid[1:])) == pytest.approx(1 / n)


@given(n=st.integers(1, 512), jump_t=st.floats(1e-3, 1 - 1e-3))
def test_dense_jump_properties(n, jump_t):
    grid = dense_jump_grid(n, jump_t)
    _check_grid(grid, n)
    if n > 1:
        assert grid[-2] == jump_t  # the jump starts exactly at jump_t
        dense = [b - a for a, b in zip(grid[:-2], grid[1:-1])]
        assert all(d == pytest.approx(jump_t / (n - 1)) for d in dense)
        assert grid[-1] - grid[-2] == pytest.approx(1 - jump_t)


def test_step_sizes_exact():
    from lerobot_djfm.flow.time_grids import step_sizes

    assert step_sizes([0.0, 1.0]) == [1.0]
    assert step_sizes([0.0, 0.25, 0.5, 1.0]) == [0.25, 0.25, 0.5]
