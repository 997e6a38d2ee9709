"""`--env.type=mujoco` and `--env.type=adroit`: LeRobot env configs for the paper's benchmark tasks.

Features come from the task's own spaces (one cached build per task), and every task is registered
as the gym id `lerobot_djfm/<Task>` at plugin import, so LeRobot's default `create_envs` (sync and
async, whose forkserver workers re-import the plugin) makes the wrapped env with `gym.make`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_djfm.checks import is_int
from lerobot_djfm.envs.wrappers import GYM_NAMESPACE, make_state_env, resolve_success_rule

ENTRY_POINT = "lerobot_djfm.envs.wrappers:make_state_env"

# Every Gymnasium MuJoCo task on the `mujoco` bindings (v4, v5; v2/v3 need the retired mujoco-py).
MUJOCO_TASKS: tuple[str, ...] = tuple(
    sorted(
        env_id
        for env_id, spec in gym.registry.items()
        if spec.namespace is None
        and isinstance(spec.entry_point, str)
        and spec.entry_point.startswith("gymnasium.envs.mujoco.")
    )
)
# gymnasium-robotics' Adroit hand tasks; listed by name so the plugin need not import it up front.
ADROIT_TASKS: tuple[str, ...] = tuple(
    f"AdroitHand{name}{suffix}-v1" for name in ("Door", "Hammer", "Pen", "Relocate") for suffix in ("Sparse", "")
)
TASKS = {"mujoco": MUJOCO_TASKS, "adroit": ADROIT_TASKS}


def task_family(task: str) -> str | None:
    """The env family ('mujoco', 'adroit') whose wrapper steps `task`, or None for a task outside TASKS."""
    return next((family for family, tasks in TASKS.items() if task in tasks), None)


def register_gym_ids() -> None:
    """Registers `lerobot_djfm/<Task>` for every supported task (idempotent, cheap: nothing is built)."""
    for family, tasks in TASKS.items():
        for task in tasks:
            env_id = f"{GYM_NAMESPACE}/{task}"
            if env_id not in gym.registry:
                # No max_episode_steps here: the task's own TimeLimit sits inside the wrapper.
                gym.register(env_id, entry_point=ENTRY_POINT, kwargs={"task": task, "family": family})


def check_task(family: str, task: str | None) -> str:
    """The task name, or a ValueError listing the valid ones."""
    valid = TASKS[family]
    if task not in valid:
        hint = " (pass the bare task name, without the 'lerobot_djfm/' prefix)" if str(task).startswith(
            f"{GYM_NAMESPACE}/"
        ) else ""
        raise ValueError(f"unknown {family} task {task!r}{hint}; valid: {', '.join(valid)}")
    return task


@dataclass(frozen=True)
class TaskSpec:
    """What LeRobot needs to know about a task before making it."""

    state_shape: tuple[int, ...]
    action_shape: tuple[int, ...]
    max_episode_steps: int
    fps: int


@functools.cache
def task_spec(family: str, task: str) -> TaskSpec:
    """Builds the wrapped task once (no rendering) and reads its spaces, horizon and frame rate."""
    env = make_state_env(check_task(family, task), family, render=False)
    try:
        return TaskSpec(
            state_shape=tuple(env.observation_space["agent_pos"].shape),
            action_shape=tuple(env.action_space.shape),
            max_episode_steps=int(env.get_wrapper_attr("_max_episode_steps")),
            fps=int(round(env.metadata.get("render_fps", 30))),
        )
    finally:
        env.close()


@dataclass
class BenchmarkEnvConfig(EnvConfig):
    """Shared fields of the `mujoco` and `adroit` env types (state-only: `agent_pos` -> observation.state)."""

    task: str | None = None
    # Video / recording frame rate; None = the task's own (1 / control timestep).
    fps: int | None = None
    # Episode length; None = the task's own (1000 for Walker2d / HumanoidStandup, 200 for Adroit).
    # Shorter runs are judged on the shorter horizon (Walker2d: "survived max_episode_steps").
    max_episode_steps: int | None = None
    # Success rule: "auto" = the paper's rule for the task (see docs/envs.md).
    success: str = "auto"
    # Render RGB frames for LeRobot's videos (MuJoCo offscreen; MUJOCO_GL=egl headless). False gives
    # black frames, which skips the rendering cost when videos are not wanted.
    render: bool = True
    render_width: int = 480
    render_height: int = 480

    def __post_init__(self):
        family = self.type
        check_task(family, self.task)
        resolve_success_rule(family, self.task, self.success)
        for name in ("render_width", "render_height"):
            value = getattr(self, name)
            if not is_int(value) or value < 16:
                raise ValueError(f"{name} must be an integer >= 16, got {value!r}")
        if self.max_episode_steps is not None and (not is_int(self.max_episode_steps) or self.max_episode_steps < 1):
            raise ValueError(f"max_episode_steps must be a positive integer or None, got {self.max_episode_steps!r}")
        spec = task_spec(family, self.task)
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=spec.action_shape),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=spec.state_shape),
        }
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE}
        if self.fps is None:
            self.fps = spec.fps

    @property
    def package_name(self) -> str:
        return GYM_NAMESPACE

    @property
    def gym_kwargs(self) -> dict:
        return {
            "horizon": self.max_episode_steps,
            "success": self.success,
            "render": self.render,
            "width": self.render_width,
            "height": self.render_height,
        }

    def create_envs(self, n_envs: int, use_async_envs: bool = False):
        """LeRobot's own vector envs; makes sure the eval-metric hooks are in place first."""
        from lerobot_djfm.envs.eval_hooks import install_eval_hooks

        register_gym_ids()
        install_eval_hooks()
        return super().create_envs(n_envs=n_envs, use_async_envs=use_async_envs)


@EnvConfig.register_subclass("mujoco")
@dataclass
class MujocoEnvConfig(BenchmarkEnvConfig):
    """Gymnasium MuJoCo tasks: `--env.task=Walker2d-v5`, `HumanoidStandup-v5`, or any other in MUJOCO_TASKS."""

    task: str | None = "Walker2d-v5"


@EnvConfig.register_subclass("adroit")
@dataclass
class AdroitEnvConfig(BenchmarkEnvConfig):
    """gymnasium-robotics Adroit hand tasks: `--env.task=AdroitHandPenSparse-v1`, `AdroitHandPen-v1`, ..."""

    task: str | None = "AdroitHandPenSparse-v1"
    # End the episode when the goal is reached; None = yes for AdroitHandPenSparse-v1 (the paper), else no.
    terminate_on_success: bool | None = None

    @property
    def gym_kwargs(self) -> dict:
        return {**super().gym_kwargs, "terminate_on_success": self.terminate_on_success}
