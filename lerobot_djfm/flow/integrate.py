"""Explicit Euler over any increasing time grid."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

from lerobot_djfm.flow.time_grids import step_sizes

VelocityFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def check_grid(grid: Sequence[float]) -> None:
    """Rejects grids that would silently integrate less than asked (e.g. a repeated point)."""
    if len(grid) < 2:
        raise ValueError(f"a time grid needs at least 2 points (one step), got {list(grid)}")
    for left, right in zip(grid[:-1], grid[1:], strict=True):
        if not right > left:
            raise ValueError(f"time grid must be strictly increasing, got {list(grid)}")


def euler_integrate(
    velocity_fn: VelocityFn, x0: torch.Tensor, grid: Sequence[float], *, with_step: bool = False
) -> torch.Tensor:
    """Integrates dx/dt = v(x, t) from grid[0] to grid[-1]: x <- x + (t_{i+1} - t_i) v(x, t_i).

    Makes exactly len(grid) - 1 calls to `velocity_fn(x, t)`, where `t` has shape (batch,) and
    the dtype and device of `x0`; with `with_step`, `velocity_fn(x, t, dt)` with dt the step's
    size in the same shape (a shortcut model's average velocity over the step).
    """
    check_grid(grid)
    x = x0
    batch = x0.shape[0]
    for t_now, dt in zip(grid[:-1], step_sizes(grid), strict=True):
        t = torch.full((batch,), float(t_now), dtype=x0.dtype, device=x0.device)
        v = velocity_fn(x, t, torch.full_like(t, dt)) if with_step else velocity_fn(x, t)
        x = x + dt * v
    return x
