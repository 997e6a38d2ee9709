"""What the network's output means: a velocity (the paper), the clean action a1 ("action"), or the
velocity plus a_t ("residual").

On the linear path a_t = (1-t) a0 + t a1 the velocity is v = a1 - a0 = (a1 - a_t) / (1 - t), so a
network that predicts a1 from (a_t, t, o) defines a velocity field too. Why predict the action: for
an expert that is deterministic in a state, the best action output is a1(o) itself, the same at
every a_t and t, while the best velocity (a1(o) - a_t) / (1 - t) varies with both and grows without
bound as t -> 1; and every Euler grid's last step (the dense-jump's jump included) then lands
exactly on the network's predicted action, since (t_next - t) / (1 - t) = 1 when t_next = 1. With
noise_scale 0 and N = 1 the policy is plain regression of the action on the state.

"residual" is in between: the network outputs h = v + a_t, so v = h - a_t (a skip connection that
subtracts a_t), and its target (1 + t) a1 - t a0 is the clean action at t = 0 (N = 1 from noise 0 is
again a regression of the action) and depends on the start noise more and more as t grows. Its error
is the velocity's error exactly, so its loss is the paper's velocity loss and, as with a velocity,
each Euler step scales the network's error by dt instead of passing it on whole at the last step.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from lerobot_djfm.flow.time_grids import step_sizes

PREDICTIONS = ("velocity", "action", "residual")
# where a loss measures the error (a residual's error is its velocity's)
LOSS_SPACES = ("velocity", "action")

# velocity() divides by 1 - t; solver grids never evaluate at t = 1, a query there (e.g. a field
# plot) gets the velocity at t = 1 - MIN_REMAINING_TIME instead of a division by zero.
MIN_REMAINING_TIME = 1e-3

# The velocity-space loss of an action-predicting network divides by (1 - t)^2; clipped here, so
# the last 5% of t weighs at most 1 / 0.05^2 = 400 times the action-space error.
LOSS_MIN_REMAINING_TIME = 0.05


def training_target(prediction: str, a0: torch.Tensor, a1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """The regression target of the network's output: a1 - a0 (velocity), a1 (action) or
    a1 - a0 + a_t (residual); `t` broadcasts over the last axis."""
    if prediction == "velocity":
        return a1 - a0
    if prediction == "action":
        return a1
    if prediction == "residual":
        return a1 - a0 + torch.lerp(a0, a1, t[..., None])
    raise ValueError(f"unknown prediction {prediction!r}; valid: {', '.join(PREDICTIONS)}")


def native_loss_space(prediction: str) -> str:
    """The space a prediction's own error lives in: action for "action", velocity otherwise."""
    return "action" if prediction == "action" else "velocity"


def squared_error(
    prediction: str,
    loss_space: str | None,
    output: torch.Tensor,
    a0: torch.Tensor,
    a1: torch.Tensor,
    t: torch.Tensor,
) -> torch.Tensor:
    """The per-element squared error of the network's `output`, measured as a velocity (v_hat
    against a1 - a0) or as an action (a1_hat against a1), whatever the network predicts.

    On the linear path the two differ by a weight in t only, a1_hat - a1 = (1 - t) (v_hat - v), so
    the action-space loss weighs late times less and the velocity-space one more; the latter's
    1 / (1 - t)^2 is clipped at LOSS_MIN_REMAINING_TIME (a perfect prediction still scores 0).
    `loss_space` None: the prediction's own space (`native_loss_space`).
    """
    error = (output - training_target(prediction, a0, a1, t)) ** 2
    native = native_loss_space(prediction)
    if loss_space is None or loss_space == native:
        return error
    if loss_space not in LOSS_SPACES:
        raise ValueError(f"unknown loss space {loss_space!r}; valid: {', '.join(LOSS_SPACES)}")
    remaining = (1.0 - t)[..., None]
    if loss_space == "velocity":  # a predicted action, scored as the velocity it implies
        return error / remaining.clamp_min(LOSS_MIN_REMAINING_TIME) ** 2
    return error * remaining**2  # a predicted velocity (or residual), scored as the action it implies


def velocity_from_action(action: torch.Tensor, a_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """v = (a1_hat - a_t) / (1 - t) for a predicted clean action; `t` broadcasts over the last axis."""
    remaining = (1.0 - t).clamp_min(MIN_REMAINING_TIME)
    return (action - a_t) / remaining[..., None]


def velocity_from_output(
    prediction: str, output: torch.Tensor, a_t: torch.Tensor, t: torch.Tensor
) -> torch.Tensor:
    """The velocity the network's `output` stands for, under `prediction`."""
    if prediction == "action":
        return velocity_from_action(output, a_t, t)
    return output - a_t if prediction == "residual" else output


def action_step_weights(grid: Sequence[float]) -> list[float]:
    """Euler on an action-predicting network, x <- x + dt (a1_hat - x) / (1 - t), is the
    interpolation x <- lerp(x, a1_hat, w) with w = dt / (1 - t): these w, one per step of `grid`.
    The last step of a grid that ends at 1 has w = 1 exactly (it returns the prediction)."""
    return [dt / (1.0 - float(t_now)) for t_now, dt in zip(grid[:-1], step_sizes(grid), strict=True)]


def lerp_weights(prediction: str, grid: Sequence[float]) -> list[float] | None:
    """Euler steps as x <- lerp(x, output, w), one w per step of `grid`: dt / (1 - t) for a
    predicted action, dt for a residual (x + dt (h - x)); None for a velocity (x + dt v)."""
    if prediction == "action":
        return action_step_weights(grid)
    if prediction == "residual":
        return step_sizes(grid)
    return None
