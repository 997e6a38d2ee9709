"""Pure flow-matching math: no LeRobot import, each function tested on exact cases.

Convention (the paper's): noise at t=0, data at t=1, linear path a_t = (1-t) a0 + t a1.
"""

from lerobot_djfm.flow.integrate import euler_integrate
from lerobot_djfm.flow.prediction import (
    LOSS_SPACES,
    PREDICTIONS,
    action_step_weights,
    lerp_weights,
    native_loss_space,
    squared_error,
    training_target,
    velocity_from_action,
    velocity_from_output,
)
from lerobot_djfm.flow.shortcut import shortcut_levels, shortcut_target, shortcut_times
from lerobot_djfm.flow.time_grids import (
    SOLVERS,
    dense_jump_grid,
    make_time_grid,
    uniform_grid,
)
from lerobot_djfm.flow.time_sampling import TIME_SAMPLERS, sample_time
from lerobot_djfm.flow.warm_start import scale_grid, shifted_chunk, warm_start_point

__all__ = [
    "LOSS_SPACES",
    "PREDICTIONS",
    "SOLVERS",
    "TIME_SAMPLERS",
    "action_step_weights",
    "dense_jump_grid",
    "euler_integrate",
    "lerp_weights",
    "make_time_grid",
    "native_loss_space",
    "sample_time",
    "scale_grid",
    "shifted_chunk",
    "shortcut_levels",
    "shortcut_target",
    "shortcut_times",
    "squared_error",
    "training_target",
    "uniform_grid",
    "velocity_from_action",
    "velocity_from_output",
    "warm_start_point",
]
