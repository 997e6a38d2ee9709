"""Hub travel for djfm checkpoints: the files a checkpoint needs, and its model card.

A djfm policy without its processors acts on unnormalised inputs and returns normalised actions,
which looks like a working policy and is not: loading refuses a checkpoint that lacks them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from huggingface_hub import ModelCard, ModelCardData

PROCESSOR_CONFIGS = ("policy_preprocessor.json", "policy_postprocessor.json")

_VARIANT_TEXT = {
    "FM": "vanilla flow matching: uniform training times, uniform Euler sampling",
    "FM-beta": "Beta(alpha, alpha) training times, uniform Euler sampling",
    "FM-DJ": "uniform training times, dense-jump sampling",
    "FM-DJbeta": "Beta(alpha, alpha) training times, dense-jump sampling (the paper's method)",
}


def load_eval_results(eval_info: str | Path | dict | None) -> dict | None:
    """The `overall` block of a lerobot-eval `eval_info.json` (a path or the parsed dict)."""
    if eval_info is None:
        return None
    if not isinstance(eval_info, dict):
        path = Path(eval_info)
        if not path.is_file():
            raise FileNotFoundError(f"eval_info {path} does not exist (expected lerobot-eval's eval_info.json)")
        eval_info = json.loads(path.read_text())
    return eval_info.get("overall", eval_info)


def _results_table(results: dict) -> str:
    rows = [(k, v) for k, v in results.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if not rows:
        return ""
    lines = ["| metric | value |", "|---|---|"] + [f"| {k} | {v:.4g} |" for k, v in rows]
    return "\n".join(lines)


def card_metadata(
    license: str | None, tags: list[str] | None, own_tags: set[str], model_name: str, dataset_repo_id: str | None
) -> ModelCardData:
    """The YAML header every djfm-family card carries: library lerobot, tags, dataset, license."""
    return ModelCardData(
        license=license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted(set(tags or []) | {"robotics", "lerobot", "djfm"} | own_tags),
        model_name=model_name,
        datasets=dataset_repo_id,
    )


def make_model_card(
    config: Any,
    *,
    repo_id: str | None = None,
    dataset_repo_id: str | None = None,
    license: str | None = None,
    tags: list[str] | None = None,
    train_cfg: Any = None,
    dataset_meta: Any = None,
    eval_results: dict | None = None,
) -> ModelCard:
    """A README.md with YAML metadata (library lerobot, tags, dataset, license) and what the model is."""
    variant = config.variant
    card_data = card_metadata(license, tags, {"flow-matching", variant}, f"djfm ({variant})", dataset_repo_id)
    name = repo_id or "PATH_OR_REPO_ID"
    sampler = "uniform" if config.time_sampling == "uniform" else f"Beta({config.beta_alpha}, {config.beta_alpha})"
    solver = (
        f"dense-jump, jump_t = {config.jump_t}" if config.solver == "dense_jump" else "uniform Euler"
    )
    lines = [
        f"# djfm policy: {variant}",
        "",
        f"A state-only Dense-Jump Flow Matching policy ({_VARIANT_TEXT[variant]}), trained with "
        "[lerobot_djfm](https://pypi.org/project/lerobot_policy_djfm/) on LeRobot.",
        "",
        "| setting | value |",
        "|---|---|",
        f"| training time sampler | {sampler} |",
        f"| solver | {solver} |",
        f"| velocity evaluations per action (N) | {config.num_inference_steps} |",
        f"| chunk_size / n_action_steps | {config.chunk_size} / {config.n_action_steps} |",
    ]
    if getattr(config, "ensemble_size", 1) > 1:
        lines.append(f"| ensemble | {config.ensemble_size} networks; acts with the mean of their actions |")
    if getattr(config, "shortcut_fraction", 0.0) > 0:
        queried = "each step's size" if config.shortcut_solver else "step size 0 (the instantaneous field)"
        lines.append(f"| shortcut | {config.shortcut_fraction} of each batch trained for self-consistency "
                     f"(steps down to 1/{config.shortcut_max_steps}); the solver queries {queried} |")
    use = [
        f"lerobot-eval --policy.path={name} --env.type=... --env.task=...",
        "# another solver or step budget, same weights:",
        f"lerobot-eval --policy.path={name} --policy.solver=euler --policy.num_inference_steps=16 ...",
    ]
    return render_model_card(
        card_data, lines, config, policy_class="DenseJumpFlowPolicy", repo_or_path=name, cli_lines=use,
        dataset_repo_id=dataset_repo_id, train_cfg=train_cfg, dataset_meta=dataset_meta, eval_results=eval_results,
    )


def render_model_card(
    card_data: ModelCardData,
    lines: list[str],
    config: Any,
    *,
    policy_class: str,
    repo_or_path: str,
    cli_lines: list[str],
    dataset_repo_id: str | None = None,
    train_cfg: Any = None,
    dataset_meta: Any = None,
    eval_results: dict | None = None,
) -> ModelCard:
    """The part of a card every policy type of this plugin shares, after its own title and settings
    rows (`lines`): network, dataset and training rows, lerobot-eval results, and a Use section."""
    lines = list(lines) + [
        f"| network | obs encoder {list(config.obs_encoder_dims)}, velocity MLP {list(config.velocity_dims)}, {config.activation} |",
    ]
    if dataset_repo_id:
        lines.append(f"| dataset | {dataset_repo_id} |")
    if dataset_meta is not None:
        lines.append(f"| dataset size | {dataset_meta.total_episodes} episodes, {dataset_meta.total_frames} frames at {dataset_meta.fps} fps |")
    env = getattr(train_cfg, "env", None)
    if env is not None and getattr(env, "task", None):
        lines.append(f"| task | {env.type} / {env.task} |")
    if train_cfg is not None:
        lines.append(f"| training | {train_cfg.steps} steps, batch {train_cfg.batch_size}, seed {train_cfg.seed} |")
    if eval_results:
        table = _results_table(eval_results)
        if table:
            lines += ["", "## Evaluation (lerobot-eval)", "", table]
    lines += [
        "",
        "## Use",
        "",
        "```bash",
        "pip install lerobot_policy_djfm",
        *cli_lines,
        "```",
        "",
        "```python",
        f"from lerobot_djfm import {policy_class}",
        f'policy = {policy_class}.from_pretrained("{repo_or_path}")  # loads the processors too',
        "action = policy.postprocessor(policy.select_action(policy.preprocessor(observation)))",
        "```",
    ]
    return ModelCard(f"---\n{card_data.to_yaml()}\n---\n\n" + "\n".join(lines) + "\n")


def load_processors_for(config: Any, pretrained_name_or_path: str | Path, revision: str | None = None):
    """Loads a checkpoint's saved pre/post processors, or says plainly that they are missing."""
    from lerobot.policies.factory import make_pre_post_processors

    try:
        return make_pre_post_processors(
            config,
            pretrained_path=str(pretrained_name_or_path),
            pretrained_revision=revision,
            # Run where the policy runs, whatever device the checkpoint was trained on (as lerobot-eval does).
            preprocessor_overrides={"device_processor": {"device": str(config.device)}},
        )
    except (FileNotFoundError, OSError) as err:
        raise FileNotFoundError(
            f"{pretrained_name_or_path} has no usable processors ({', '.join(PROCESSOR_CONFIGS)} and their "
            "normaliser .safetensors state): without them the policy would act on unnormalised inputs. "
            "Save them with the checkpoint (lerobot-train does), or load the bare network with "
            f"from_pretrained(..., load_processors=False). Cause: {err}"
        ) from err
