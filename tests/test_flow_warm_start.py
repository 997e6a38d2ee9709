"""flow/warm_start.py on exact cases: the start point, the scaled grid, the shifted chunk."""

import re

import pytest
import torch

from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.time_grids import dense_jump_grid, uniform_grid
from lerobot_djfm.flow.warm_start import check_warm_start_t, scale_grid, shifted_chunk, warm_start_point


@pytest.mark.parametrize("value", [-0.1, 1.0, 1.5, float("nan"), float("inf"), True, "0.5", None])
def test_invalid_warm_start_t_is_refused_naming_the_value(value):
    with pytest.raises(ValueError, match=r"warm_start_t must lie in \[0, 1\) .*got " + re.escape(repr(value))):
        check_warm_start_t(value)


@pytest.mark.parametrize("value", [0, 0.0, 0.5, 0.99])
def test_valid_warm_start_t_passes(value):
    check_warm_start_t(value)


def test_scale_grid_maps_the_unit_grid_onto_the_tail():
    assert scale_grid(uniform_grid(4), 0.5) == [0.5, 0.625, 0.75, 0.875, 1.0]
    assert scale_grid(uniform_grid(1), 0.25) == [0.25, 1.0]
    # dense-jump keeps its shape: 2 dense steps over [0.2, 0.6], the jump from 0.6 to 1
    assert scale_grid(dense_jump_grid(3, 0.5), 0.2) == pytest.approx([0.2, 0.4, 0.6, 1.0], abs=1e-15)
    assert scale_grid(uniform_grid(3), 0.0) == uniform_grid(3)  # t_s = 0: the cold start's grid


def test_warm_start_point_is_on_the_straight_path():
    guess, noise = torch.tensor([[2.0, -4.0]]), torch.tensor([[1.0, 1.0]])
    torch.testing.assert_close(warm_start_point(guess, noise, 0.25), torch.tensor([[1.25, -0.25]]))
    assert torch.equal(warm_start_point(guess, noise, 0.0), noise)


@pytest.mark.parametrize("grid", [uniform_grid(1), uniform_grid(4), dense_jump_grid(5, 0.5)])
@pytest.mark.parametrize("t_start", [0.0, 0.3, 0.5])
def test_a_right_guess_on_the_straight_field_lands_on_the_target(grid, t_start):
    # the field of the straight path from `noise` to `target` is constant (target - noise): Euler
    # from the path's own point at t_s lands on the target over any grid on [t_s, 1]
    target, noise = torch.tensor([[0.7, -1.2, 3.0]]), torch.tensor([[-0.5, 0.4, 1.0]])
    start = warm_start_point(target, noise, t_start)
    end = euler_integrate(lambda x, t: (target - noise).expand_as(x), start, scale_grid(grid, t_start))
    torch.testing.assert_close(end, target)


def test_a_wrong_guess_is_corrected_by_the_ideal_field_of_a_deterministic_target():
    # v(x, t) = (a - x) / (1 - t), the field of a deterministic action a: its last Euler step
    # (dt = 1 - t) lands on a from anywhere, so a guess off by 1 still ends at a
    target = torch.tensor([[0.7, -1.2]])
    start = warm_start_point(target + 1.0, torch.zeros(1, 2), 0.5)
    grid = scale_grid(uniform_grid(3), 0.5)
    end = euler_integrate(lambda x, t: (target - x) / (1.0 - t[:, None]), start, grid)
    torch.testing.assert_close(end, target)
    assert not torch.allclose(start, warm_start_point(target, torch.zeros(1, 2), 0.5))  # it starts off the path


def test_shifted_chunk_moves_the_last_chunk_on_and_repeats_its_last_action():
    chunk = torch.tensor([1.0, 2.0, 3.0, 4.0]).reshape(1, 4, 1)
    assert shifted_chunk(chunk, 1).flatten().tolist() == [2.0, 3.0, 4.0, 4.0]
    assert shifted_chunk(chunk, 3).flatten().tolist() == [4.0, 4.0, 4.0, 4.0]
    assert shifted_chunk(chunk, 4).flatten().tolist() == [4.0, 4.0, 4.0, 4.0]
    assert torch.equal(shifted_chunk(chunk, 0), chunk)
    one = torch.tensor([[[5.0, 6.0]]])  # horizon 1: the last action itself
    assert torch.equal(shifted_chunk(one, 1), one)
    with pytest.raises(ValueError, match=r"shift must lie in \[0, 4\] \(the chunk's length\), got 5"):
        shifted_chunk(chunk, 5)
