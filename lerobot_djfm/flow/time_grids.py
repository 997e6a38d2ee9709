"""Time grids for the solvers: a grid of N+1 increasing points from 0 to 1 costs N velocity calls.

`euler`: N equal steps over [0, 1].
`dense_jump`: N-1 equal steps over [0, jump_t], then one jump from jump_t to 1. N = 1 is one
step from 0 to 1, the same as 1-step Euler.
"""

from __future__ import annotations

from lerobot_djfm.checks import is_int, is_real

SOLVERS = ("euler", "dense_jump")


def check_num_steps(num_steps: int) -> None:
    if not is_int(num_steps) or num_steps < 1:
        raise ValueError(
            f"num_inference_steps must be an integer >= 1 (velocity evaluations per action), got {num_steps!r}"
        )


def check_jump_t(jump_t: float) -> None:
    if not is_real(jump_t) or not 0.0 < jump_t < 1.0:
        raise ValueError(f"jump_t must lie in the open interval (0, 1) (the paper uses 0.5), got {jump_t!r}")


def uniform_grid(num_steps: int) -> list[float]:
    """[0, 1/N, ..., 1]: N Euler steps of size 1/N."""
    check_num_steps(num_steps)
    return [i / num_steps for i in range(num_steps)] + [1.0]


def dense_jump_grid(num_steps: int, jump_t: float = 0.5) -> list[float]:
    """[0, jump_t/(N-1), ..., jump_t, 1]: N-1 dense steps, then one jump to 1."""
    check_num_steps(num_steps)
    check_jump_t(jump_t)
    if num_steps == 1:
        return [0.0, 1.0]
    dense = num_steps - 1
    return [jump_t * i / dense for i in range(dense)] + [float(jump_t), 1.0]


def step_sizes(grid) -> list[float]:
    """dt of each step of an increasing time grid, as Python floats."""
    return [float(t_next) - float(t_now) for t_now, t_next in zip(grid[:-1], grid[1:], strict=True)]


def make_time_grid(solver: str, num_steps: int, jump_t: float = 0.5) -> list[float]:
    """The grid for a solver name; `jump_t` is ignored by `euler`."""
    if solver == "euler":
        return uniform_grid(num_steps)
    if solver == "dense_jump":
        return dense_jump_grid(num_steps, jump_t)
    raise ValueError(f"unknown solver {solver!r}; valid: {', '.join(SOLVERS)}")
