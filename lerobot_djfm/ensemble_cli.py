"""djfm-ensemble: packs K trained djfm checkpoints of one config into one ensemble checkpoint.

    djfm-ensemble --out runs/walker2d_ensemble CKPT_1 CKPT_2 ... CKPT_K
    lerobot-eval --policy.path=runs/walker2d_ensemble --env.type=...

The result is a plain djfm checkpoint with `ensemble_size` K (see DenseJumpFlowConfig): the members'
weights as `model.members.<k>.*`, the members' shared processors, and `ensemble_members.json`
naming where each member came from. It acts with the mean of the members' actions, which is what
training K seeds separately and averaging their actions gives (benchmarks/ensemble_rollouts.py), now
usable wherever one checkpoint goes: lerobot-eval, from_pretrained, push_to_hub, fine-tuning.

The members must agree on everything that shapes the network and how it acts (their config fields,
except those in MAY_DIFFER_FIELDS) and on their processors (the same
normalisation stats: the mean is taken in one normalised space); a difference is named, not packed.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import torch
from safetensors import safe_open

log = logging.getLogger("djfm-ensemble")

# Fields that shape neither the network nor how it acts (training options, where it runs, Hub
# metadata): members may differ in them; the pack takes member 1's, which matter only if the
# ensemble is trained further.
MAY_DIFFER_FIELDS = frozenset({
    "time_sampling", "beta_alpha", "obs_noise_std", "optimizer_lr", "optimizer_betas", "optimizer_eps",
    "optimizer_weight_decay", "optimizer_grad_clip_norm", "scheduler", "scheduler_warmup_steps",
    "scheduler_decay_steps", "scheduler_min_lr", "in_memory_dataset", "in_memory_max_gb", "push_to_hub",
    "repo_id", "private", "tags", "license", "pretrained_path", "pretrained_revision", "device", "use_amp",
    "loss_space",
})
MEMBERS_FILE = "ensemble_members.json"
_MEMBER_KEY = re.compile(r"^(.*)members\.(\d+)\.(.*)$")


def _processor_files(path: Path) -> list[Path]:
    return sorted(p for p in path.iterdir() if p.name.startswith("policy_") and "processor" in p.name)


def check_members(paths: list[Path]) -> list[dict]:
    """The members' config.json dicts, after checking they can be packed; raises ValueError naming
    the first member and field (or processor file) that differs from member 1's."""
    if len(paths) < 2:
        raise ValueError(f"an ensemble needs at least 2 checkpoints, got {len(paths)}")
    configs = []
    for path in paths:
        config_file = path / "config.json"
        if not config_file.is_file():
            raise ValueError(f"{path} is not a pretrained_model folder (no config.json)")
        try:
            config = json.loads(config_file.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"config.json in {path} is not valid JSON ({err})") from err
        if config.get("type") != "djfm":
            raise ValueError(f"{path} is a {config.get('type')!r} checkpoint; djfm-ensemble packs 'djfm' checkpoints")
        if config.get("ensemble_size", 1) != 1:
            raise ValueError(
                f"{path} is already an ensemble (ensemble_size {config['ensemble_size']}); pack the single "
                f"checkpoints it was made from (its {MEMBERS_FILE} names them)"
            )
        configs.append(config)
    first, first_files = configs[0], _processor_files(paths[0])
    if not first_files:
        raise ValueError(f"{paths[0]} has no policy_*processor* files (the normalisation stats it acts with)")
    for path, config in zip(paths[1:], configs[1:], strict=True):
        for name in sorted(set(first) | set(config)):
            if name not in MAY_DIFFER_FIELDS and name != "ensemble_size" and first.get(name) != config.get(name):
                raise ValueError(
                    f"{path} has {name} = {json.dumps(config.get(name))} but {paths[0]} has "
                    f"{json.dumps(first.get(name))}: ensemble members must share the network and how it acts "
                    "(set inference fields such as solver or num_inference_steps at eval time instead)"
                )
        files = _processor_files(path)
        if [p.name for p in files] != [p.name for p in first_files]:
            raise ValueError(f"{path} has processor files {[p.name for p in files]} but {paths[0]} has "
                             f"{[p.name for p in first_files]}")
        for mine, theirs in zip(files, first_files, strict=True):
            if mine.read_bytes() != theirs.read_bytes():
                raise ValueError(
                    f"{mine.name} differs between {path} and {paths[0]}: the members were trained on different "
                    "data or processors (other normalisation stats), and an ensemble averages actions in one "
                    "normalised space; pack models trained on the same dataset"
                )
    return configs


def packed_state_dict(target: dict[str, torch.Tensor], members: list[dict[str, torch.Tensor]]) -> dict:
    """The ensemble's state dict: `<prefix>members.<k>.<name>` is member k's `<prefix><name>`. A tensor
    outside the members (the EMA's update count `ema_step`) takes the members' largest value."""
    packed = {}
    for key in target:
        match = _MEMBER_KEY.match(key)
        if match:
            prefix, k, rest = match.groups()
            packed[key] = members[int(k)][prefix + rest]
        else:
            values = [member[key] for member in members]
            packed[key] = torch.stack(values).amax(0) if key == "ema_step" else values[0]
            if key != "ema_step" and any(not torch.equal(v, values[0]) for v in values):
                raise ValueError(f"the members' '{key}' differ; it is not a per-member tensor")
    return packed


def pack(paths: list[Path], out: Path) -> Path:
    """Writes the ensemble checkpoint of `paths` to `out` (which must not exist); returns `out`."""
    from lerobot_djfm import DenseJumpFlowPolicy
    from lerobot_djfm.modeling_djfm import DIGEST_KEY, WEIGHTS_FILE

    if out.exists():
        raise FileExistsError(f"{out} already exists; choose another --out or remove it first")
    check_members(paths)
    members = []
    for path in paths:
        log.info("loading %s", path)
        members.append(DenseJumpFlowPolicy.from_pretrained(path, load_processors=False))  # strict, digest-checked
    config = members[0].config
    config.ensemble_size = len(members)
    torch.manual_seed(0)  # the init is overwritten; seeded so building the pack takes no one else's draws
    ensemble = DenseJumpFlowPolicy(config)
    ensemble.load_state_dict(
        packed_state_dict(ensemble.state_dict(), [m.state_dict() for m in members]), strict=True
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp's folder is private (0700); the pack is a plain folder
    try:
        ensemble.save_pretrained(tmp)
        for file in _processor_files(paths[0]):
            shutil.copy2(file, tmp / file.name)
        record = {"ensemble_size": len(paths), "members": []}
        for path in paths:
            with safe_open(str(path / WEIGHTS_FILE), framework="pt") as f:
                digest = (f.metadata() or {}).get(DIGEST_KEY)
            record["members"].append({"path": str(path.resolve()), DIGEST_KEY: digest})
        (tmp / MEMBERS_FILE).write_text(json.dumps(record, indent=2) + "\n")
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    log.info("wrote %s: an ensemble of %d (%s)", out, len(paths), ", ".join(str(p) for p in paths))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="djfm-ensemble", description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoints", type=Path, nargs="+", help="djfm pretrained_model folders, trained with one config")
    p.add_argument("--out", type=Path, required=True, help="the ensemble checkpoint folder to write (must not exist)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    try:
        pack(args.checkpoints, args.out)
    except (ValueError, FileExistsError) as err:
        print(f"djfm-ensemble: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
