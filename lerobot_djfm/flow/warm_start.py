"""Warm start: begin the flow part-way along the path, from a guess of the action.

Along a_t = (1 - t) a0 + t a1, a guess g of a1 gives the point (1 - t_s) a0 + t_s g at time t_s;
the solver then spends its N evaluations on [t_s, 1] instead of [0, 1]. Consecutive actions of
a controller are close, so the previous step's action is the guess: the sampler starts nearer the
data, where the field was trained on points that already carry the action (SDEdit, Meng et al.
2022, starts from a noised guess the same way). t_s = 0 is the cold start of the paper.
"""

from __future__ import annotations

import torch
from torch import Tensor

from lerobot_djfm.checks import is_real


def check_warm_start_t(t_start: float) -> None:
    if not is_real(t_start) or not 0.0 <= t_start < 1.0:
        raise ValueError(
            f"warm_start_t must lie in [0, 1) (0 = start every action from noise at t = 0, the paper), "
            f"got {t_start!r}"
        )


def warm_start_point(guess: Tensor, noise: Tensor, t_start: float) -> Tensor:
    """(1 - t_s) noise + t_s guess: where the straight path from `noise` to `guess` is at t_s."""
    check_warm_start_t(t_start)
    return (1.0 - t_start) * noise + t_start * guess


def scale_grid(grid: list[float], t_start: float) -> list[float]:
    """A grid over [0, 1] mapped onto [t_s, 1]: t -> t_s + (1 - t_s) t (same number of steps).

    A dense-jump grid keeps its shape: its jump starts at t_s + (1 - t_s) jump_t.
    """
    check_warm_start_t(t_start)
    return [t_start + (1.0 - t_start) * float(t) for t in grid[:-1]] + [1.0]


def shifted_chunk(previous: Tensor, shift: int) -> Tensor:
    """The guess of the next chunk (B, H, A) from the last one: its actions `shift` steps later,
    the last action repeated where the last chunk ends (a chunk of H = 1: the last action)."""
    horizon = previous.shape[1]
    if not 0 <= shift <= horizon:
        raise ValueError(f"shift must lie in [0, {horizon}] (the chunk's length), got {shift}")
    if shift == 0:
        return previous
    return torch.cat([previous[:, shift:], previous[:, -1:].expand(-1, shift, -1)], dim=1)
