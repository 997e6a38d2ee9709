"""Narrow wrappers around LeRobot's eval functions: extra per-episode metrics and a shape check.

LeRobot's eval aggregates only reward and `is_success`. For our envs (vector envs whose metadata
carries METADATA_KEY) the wrappers add, without touching LeRobot's own numbers:

* `run_one` (one task's eval, env still open): each sub-env's wrapper logged the first episode of
  every rollout (the one LeRobot counts), with its exact return, length, success and, per task,
  stood_up / held / normalized_score. They are read with `env.call` (sync and async alike), put in
  LeRobot's order (batch by batch, env by env, cut at n_episodes) and stored in the task's metrics
  as `djfm_episodes`, which LeRobot copies into eval_info.json's `per_task`.
* `eval_policy_all`: adds `avg_return`, `avg_episode_length`, `pc_stand_up`, `pc_held` and
  `avg_normalized_score` (where they apply) to `per_group` and `overall`.
* `make_policy` / `make_env_pre_post_processors` / `eval_policy_all`: a djfm (or djfm_ddpm) policy whose
  observation.state / action shapes differ from the env's is refused before any rollout, naming both.

Every wrapper is a pass-through for other envs and policies. Installed at plugin import (patching
the script modules already loaded) and again when one of our envs is created.
"""

from __future__ import annotations

import functools
import inspect
import logging
import sys

from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_djfm.envs.metrics import aggregate_episodes
from lerobot_djfm.envs.wrappers import METADATA_KEY

logger = logging.getLogger(__name__)

EPISODES_KEY = "djfm_episodes"
RULE_KEY = "djfm_success_rule"
_MARK = "__djfm_eval_hook__"
# The plugin's policy types (state-only, one state vector and one action vector): the shape check's scope.
POLICY_TYPES = ("djfm", "djfm_ddpm")


def is_benchmark_env(env) -> bool:
    """True for a vector env built from our wrapper (its metadata carries METADATA_KEY)."""
    return METADATA_KEY in (getattr(env, "metadata", None) or {})


def collect_episodes(env, n_episodes: int) -> list[dict]:
    """Per-episode summaries in LeRobot's episode order: rollout b, sub-env i -> episode b * num_envs + i."""
    logs = [list(log) for log in env.call("djfm_episode_log")]
    num_envs = len(logs)
    n_batches = n_episodes // num_envs + int(n_episodes % num_envs != 0)
    short = [i for i, log in enumerate(logs) if len(log) < n_batches]
    if short:
        raise RuntimeError(
            f"sub-envs {short} logged fewer than {n_batches} rollouts ({[len(log) for log in logs]}); "
            "was the env reset outside LeRobot's rollout?"
        )
    logs = [log[len(log) - n_batches :] for log in logs]
    return [logs[i][b] for b in range(n_batches) for i in range(num_envs)][:n_episodes]


def _shape(features: dict | None, key: str):
    ft = (features or {}).get(key)
    return None if ft is None else tuple(ft.shape)


def _mismatch_message(kind: str, source: str, policy_state, policy_action, env_name: str, env_state, env_action) -> str:
    return (
        f"{kind} policy{source} expects {OBS_STATE} {policy_state} and {ACTION} {policy_action}, but env "
        f"{env_name} has {OBS_STATE} {env_state} and {ACTION} {env_action}: evaluate it on the task it was "
        "trained for (or train on data from this task)"
    )


def check_policy_config_matches_env(policy_cfg, env_cfg, rename_map: dict | None = None) -> None:
    """Raises ValueError when a djfm / djfm_ddpm config's state/action shapes differ from one of our envs'."""
    from lerobot_djfm.envs.configs import BenchmarkEnvConfig

    kind = getattr(policy_cfg, "type", None)
    if not isinstance(env_cfg, BenchmarkEnvConfig) or kind not in POLICY_TYPES:
        return
    env_state = tuple(env_cfg.features["agent_pos"].shape)
    env_action = tuple(env_cfg.features[ACTION].shape)
    inputs = policy_cfg.input_features or {}
    # A rename map maps env keys onto the policy's: the env's state arrives under the mapped name.
    policy_state = _shape(inputs, (rename_map or {}).get(OBS_STATE, OBS_STATE))
    policy_action = _shape(policy_cfg.output_features, ACTION)
    env_name = f"--env.type={env_cfg.type} --env.task={env_cfg.task}"
    source = f" {policy_cfg.pretrained_path}" if getattr(policy_cfg, "pretrained_path", None) else ""
    if _shape(inputs, OBS_ENV_STATE) is not None:
        raise ValueError(
            f"{kind} policy{source} needs {OBS_ENV_STATE} {_shape(inputs, OBS_ENV_STATE)}, which env {env_name} "
            f"does not provide (it gives {OBS_STATE} {env_state} only)"
        )
    bad_state = policy_state is not None and policy_state != env_state
    bad_action = policy_action is not None and policy_action != env_action
    if bad_state or bad_action:
        raise ValueError(_mismatch_message(kind, source, policy_state, policy_action, env_name, env_state, env_action))


def check_policy_matches_envs(policy, envs: dict) -> None:
    """The same check on a built policy and built vector envs (the last line before stepping)."""
    cfg = getattr(policy, "config", None)
    kind = getattr(cfg, "type", None)
    if kind not in POLICY_TYPES:
        return
    for group, tasks in (envs or {}).items():
        for task_id, env in tasks.items():
            if not is_benchmark_env(env):
                continue
            env_state = tuple(env.single_observation_space["agent_pos"].shape)
            env_action = tuple(env.single_action_space.shape)
            policy_state = _shape(cfg.input_features, OBS_STATE)
            policy_action = _shape(cfg.output_features, ACTION)
            if (policy_state is not None and policy_state != env_state) or (
                policy_action is not None and policy_action != env_action
            ):
                task = env.metadata[METADATA_KEY]["task"]
                raise ValueError(
                    _mismatch_message(kind, "", policy_state, policy_action, f"{task} ({group}/{task_id})", env_state, env_action)
                )


def add_aggregates(info: dict) -> dict:
    """Adds our aggregates to eval_policy_all's result in place (per_group, and overall when every task is ours)."""
    per_task = info.get("per_task") or []
    by_group: dict[str, list[dict]] = {}
    all_ours = bool(per_task)
    for entry in per_task:
        episodes = (entry.get("metrics") or {}).get(EPISODES_KEY)
        if episodes is None:
            all_ours = False
            continue
        by_group.setdefault(entry["task_group"], []).extend(episodes)
    for group, episodes in by_group.items():
        if group in info.get("per_group", {}):
            info["per_group"][group].update(aggregate_episodes(episodes))
    if all_ours and "overall" in info:
        info["overall"].update(aggregate_episodes([ep for eps in by_group.values() for ep in eps]))
    return info


def _wrap_run_one(orig):
    @functools.wraps(orig)
    def run_one(task_group, task_id, env, *args, **kwargs):
        result = orig(task_group, task_id, env, *args, **kwargs)
        if not is_benchmark_env(env):
            return result
        tg, tid, metrics = result
        n_episodes = kwargs.get("n_episodes", len(metrics.get("sum_rewards", [])))
        try:
            episodes = collect_episodes(env, n_episodes)
        except Exception as err:  # noqa: BLE001 - never lose LeRobot's own metrics over ours
            logger.warning("djfm: per-episode env metrics unavailable for %s/%s: %s", tg, tid, err)
            return result
        ours = [ep["success"] for ep in episodes]
        theirs = [bool(s) for s in metrics.get("successes", [])]
        if ours != theirs:
            logger.warning("djfm: per-episode success differs from LeRobot's: ours %s, LeRobot %s", ours, theirs)
        metrics[EPISODES_KEY] = episodes
        metrics[RULE_KEY] = env.metadata[METADATA_KEY]["success_rule"]
        return tg, tid, metrics

    setattr(run_one, _MARK, True)
    return run_one


def _checked(check, after=None):
    """A wrapper factory: `check` sees the call's bound arguments before `orig` runs (a mismatch fails before any work),
    `after`, if given, gets its result."""

    def factory(orig):
        signature = inspect.signature(orig)

        @functools.wraps(orig)
        def wrapper(*args, **kwargs):
            check(signature.bind_partial(*args, **kwargs).arguments)
            result = orig(*args, **kwargs)
            return result if after is None else after(result)

        setattr(wrapper, _MARK, True)
        return wrapper

    return factory


_wrap_eval_policy_all = _checked(lambda a: check_policy_matches_envs(a.get("policy"), a.get("envs")), add_aggregates)
_wrap_make_policy = _checked(lambda a: check_policy_config_matches_env(a.get("cfg"), a.get("env_cfg"), a.get("rename_map")))
_wrap_make_env_processors = _checked(lambda a: check_policy_config_matches_env(a.get("policy_cfg"), a.get("env_cfg")))


# module -> {attribute: wrapper factory}. Script modules bound these names at their own import.
_TARGETS = {
    "lerobot.scripts.lerobot_eval": {
        "run_one": _wrap_run_one,
        "eval_policy_all": _wrap_eval_policy_all,
        "make_policy": _wrap_make_policy,
        "make_env_pre_post_processors": _wrap_make_env_processors,
    },
    "lerobot.scripts.lerobot_train": {
        "eval_policy_all": _wrap_eval_policy_all,
        "make_policy": _wrap_make_policy,
        "make_env_pre_post_processors": _wrap_make_env_processors,
    },
    "lerobot.policies.factory": {"make_policy": _wrap_make_policy},
    "lerobot.policies": {"make_policy": _wrap_make_policy},
    "lerobot.envs.factory": {"make_env_pre_post_processors": _wrap_make_env_processors},
    "lerobot.envs": {"make_env_pre_post_processors": _wrap_make_env_processors},
}


def install_eval_hooks() -> list[str]:
    """Wraps the targets in the modules already imported (idempotent); returns what was wrapped now."""
    done = []
    for module_name, attrs in _TARGETS.items():
        module = sys.modules.get(module_name)
        if module is None:
            continue
        for attr, factory in attrs.items():
            current = getattr(module, attr, None)
            if current is None or getattr(current, _MARK, False):
                continue
            setattr(module, attr, factory(current))
            done.append(f"{module_name}.{attr}")
    return done
