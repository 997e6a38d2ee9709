"""The benchmark env wrapper: what LeRobot's rollout needs from a Box-observation gym task.

LeRobot's `preprocess_observation` needs a dict observation (`agent_pos` -> `observation.state`),
its rollout calls `task` / `task_description` (a missing attribute kills an async worker) and
`render()` (videos), and it counts a missing `info["is_success"]` as a success. This wrapper
provides all of that, clips actions to the env bounds, applies the paper's success rule on every
step, ends an Adroit pen-sparse episode on success, and logs each rollout's counted episode
(exact return, stand-up/held, normalised score) for the extra eval metrics.
"""

from __future__ import annotations

import importlib

import gymnasium as gym
import numpy as np
from lerobot.envs.utils import NEW_ROLLOUT_OPTION

from lerobot_djfm.checks import is_int
from lerobot_djfm.envs.metrics import EpisodeTracker, goal_reached

# The env-config families and their gym namespace (ids are `lerobot_djfm/<Task>`).
GYM_NAMESPACE = "lerobot_djfm"
FAMILIES = ("mujoco", "adroit")
# Key in the wrapper's (and so the vector env's) metadata that marks a djfm benchmark env.
METADATA_KEY = "lerobot_djfm"
# MuJoCo tasks that never terminate: "survived the horizon" would always be true, so no rule by default.
NEVER_TERMINATING = ("HalfCheetah", "Swimmer", "Reacher", "Pusher")
# Software GL (Mesa llvmpipe, MUJOCO_GL=egl on a CPU) spends most of a frame on MuJoCo's default
# 4096^2 shadow map and 4x multisampling: a 1024^2 map without multisampling looks the same at
# video sizes and renders 2-5x faster (Walker2d 480x480: ~40 -> ~9 ms; HumanoidStandup ~180 -> ~70 ms).
MAX_SHADOW_SIZE = 1024
OFFSCREEN_SAMPLES = 0

RULE_TEXT = {
    "survive": "survive: not terminated (did not fall) for the whole episode of {horizon} steps",
    "stand_up": "stand_up: torso height obs[0] > 1.2 at some step; held: never < 1.1 after that step",
    "goal": "goal: goal reached at some step ({goal})",
    "none": "none: this task has no success rule (is_success is always False)",
}


def task_base(task: str) -> str:
    """'Walker2d-v5' -> 'Walker2d'."""
    return task.rsplit("-v", 1)[0]


def resolve_success_rule(family: str, task: str, success: str = "auto") -> str:
    """The paper's rule for its tasks ('auto'), or the rule asked for."""
    valid = {"mujoco": ("auto", "survive", "stand_up", "none"), "adroit": ("auto", "goal", "none")}[family]
    if success not in valid:
        raise ValueError(f"unknown success rule {success!r} for env type {family!r}; valid: {', '.join(valid)}")
    if success != "auto":
        return success
    base = task_base(task)
    if family == "adroit":
        return "goal"
    if base == "HumanoidStandup":
        return "stand_up"
    return "none" if base in NEVER_TERMINATING else "survive"


def resolve_terminate_on_success(family: str, task: str, terminate_on_success: bool | None) -> bool:
    """Pen sparse ends on success (the documented semantics the released env lacks); others only if asked."""
    if terminate_on_success is None:
        return family == "adroit" and task_base(task) == "AdroitHandPenSparse"
    return bool(terminate_on_success)


def score_ref_for(task: str) -> str | None:
    """The D4RL reference scores that apply to a task (Walker2d, Adroit pen), else None."""
    base = task_base(task)
    if base == "Walker2d":
        return "walker2d"
    if base in ("AdroitHandPen", "AdroitHandPenSparse"):
        return "pen"
    return None


class BenchmarkEnvWrapper(gym.Wrapper):
    """Dict `agent_pos` observations (float32), clipped actions, `is_success` on every step."""

    def __init__(
        self,
        env: gym.Env,
        *,
        task: str,
        rule: str,
        terminate_on_success: bool = False,
        goal_signal: str = "reward",
        score_ref: str | None = None,
        render: bool = True,
        width: int = 480,
        height: int = 480,
    ):
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"{task}: only tasks with a 1-D Box observation are supported, got {space}")
        if not isinstance(env.action_space, gym.spaces.Box) or len(env.action_space.shape) != 1:
            raise ValueError(f"{task}: only tasks with a 1-D Box action are supported, got {env.action_space}")
        if goal_signal not in ("reward", "info"):
            raise ValueError(f"goal_signal must be 'reward' or 'info', got {goal_signal!r}")
        self.observation_space = gym.spaces.Dict(
            {"agent_pos": gym.spaces.Box(space.low.astype(np.float32), space.high.astype(np.float32), dtype=np.float32)}
        )
        self.task = task
        self.task_description = task
        self.rule = rule
        self.terminate_on_success = terminate_on_success
        self.goal_signal = goal_signal
        self.score_ref = score_ref
        self._render = render
        self._frame_shape = (height, width, 3)
        self._max_episode_steps = int(env.get_wrapper_attr("_max_episode_steps"))
        self._low = env.action_space.low
        self._high = env.action_space.high
        goal = "reward >= 10, which ends the episode" if terminate_on_success else (
            "reward >= 10" if goal_signal == "reward" else 'info["success"]'
        )
        self.success_rule = RULE_TEXT[rule].format(horizon=self._max_episode_steps, goal=goal)
        self.metadata = {**env.metadata, METADATA_KEY: {"task": task, "success_rule": self.success_rule}}
        if render:
            model = getattr(env.unwrapped, "model", None)
            if model is not None:
                model.vis.quality.shadowsize = min(int(model.vis.quality.shadowsize), MAX_SHADOW_SIZE)
                model.vis.quality.offsamples = OFFSCREEN_SAMPLES
        self._tracker = self._new_tracker()
        self._tracker.done = True  # no episode until the first reset
        self._rollout_episodes: list[dict | None] = []

    def _new_tracker(self) -> EpisodeTracker:
        return EpisodeTracker(rule=self.rule, horizon=self._max_episode_steps, score_ref=self.score_ref)

    def reset(self, *, seed=None, options=None):
        """A reset carrying LeRobot's NEW_ROLLOUT_OPTION starts a rollout; an autoreset continues it."""
        options = dict(options or {})
        if options.pop(NEW_ROLLOUT_OPTION, False) or not self._rollout_episodes:
            self._rollout_episodes.append(None)
        obs, info = self.env.reset(seed=seed, options=options or None)
        self._tracker = self._new_tracker()
        info = dict(info)
        info["is_success"] = False
        return {"agent_pos": np.asarray(obs, dtype=np.float32)}, info

    def step(self, action):
        action = np.asarray(action)
        if action.shape != self._low.shape:
            raise ValueError(
                f"{self.task} expects actions of shape {self._low.shape}, got {action.shape}: "
                "the policy's action dimension does not match this env"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(f"{self.task}: non-finite action {action.tolist()}")
        if self._tracker.done:
            raise RuntimeError(f"{self.task}: step() after the episode ended; call reset() first")
        action = np.clip(action, self._low, self._high).astype(self._low.dtype)
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.goal_signal == "reward":
            goal = goal_reached(float(reward))
        else:
            goal = bool(info.get("success", False))
        goal = goal and self.rule == "goal"
        if self.terminate_on_success and goal:
            terminated = True
        success = self._tracker.step(obs, float(reward), bool(terminated), bool(truncated), goal)
        info = dict(info)
        info["is_success"] = bool(success)
        if self._tracker.done and self._rollout_episodes and self._rollout_episodes[-1] is None:
            self._rollout_episodes[-1] = self._tracker.summary()
        return {"agent_pos": np.asarray(obs, dtype=np.float32)}, reward, terminated, truncated, info

    def render(self):
        """An RGB frame; a black frame of the configured size when rendering is off (LeRobot always asks)."""
        if not self._render:
            return np.zeros(self._frame_shape, dtype=np.uint8)
        return self.env.render()

    def djfm_episode_log(self) -> list[dict]:
        """One summary per rollout since creation: its first episode (the one LeRobot counts).

        A rollout whose first episode is still running reports it with `completed: False`.
        """
        log = list(self._rollout_episodes)
        if log and log[-1] is None:
            log[-1] = self._tracker.summary()
        return [entry for entry in log if entry is not None]


def use_tracking_camera(env: gym.Env) -> bool:
    """Renders through the model's `track` camera (it follows the body) where the model has one.

    Gymnasium 1.4's default offscreen view is a free camera that ignores its own `trackbodyid`, so a
    Walker2d walks out of the picture after a few metres; the model's `track` camera follows it.
    """
    import mujoco

    renderer = getattr(env.unwrapped, "mujoco_renderer", None)
    model = getattr(env.unwrapped, "model", None)
    if renderer is None or model is None:
        return False
    camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
    if camera_id < 0:
        return False
    renderer.camera_id = camera_id
    return True


def make_state_env(
    task: str,
    family: str,
    horizon: int | None = None,
    success: str = "auto",
    terminate_on_success: bool | None = None,
    render: bool = True,
    width: int = 480,
    height: int = 480,
    **task_kwargs,
) -> BenchmarkEnvWrapper:
    """Entry point of the `lerobot_djfm/<Task>` gym ids: the task with its own TimeLimit, wrapped.

    The TimeLimit sits inside the wrapper so the wrapper sees truncation (the survive rule needs it);
    `task_kwargs` go to the task itself (e.g. `reset_noise_scale` for MuJoCo tasks).
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown env family {family!r}; valid: {', '.join(FAMILIES)}")
    if horizon is not None and (not is_int(horizon) or horizon < 1):
        raise ValueError(f"max_episode_steps must be a positive integer or None (the task's own), got {horizon!r}")
    if family == "adroit":
        importlib.import_module("gymnasium_robotics")  # registers the Adroit ids; imported only when needed
    rule = resolve_success_rule(family, task, success)
    inner = gym.make(
        task,
        max_episode_steps=horizon,
        disable_env_checker=True,
        render_mode="rgb_array" if render else None,
        width=width,
        height=height,
        **task_kwargs,
    )
    if render and family == "mujoco":
        use_tracking_camera(inner)
    return BenchmarkEnvWrapper(
        inner,
        task=task,
        rule=rule,
        terminate_on_success=resolve_terminate_on_success(family, task, terminate_on_success),
        goal_signal="reward" if "Sparse" in task_base(task) else "info",
        score_ref=score_ref_for(task),
        render=render,
        width=width,
        height=height,
    )
