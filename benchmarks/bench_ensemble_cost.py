"""What `ensemble_size` K costs: one training step (forward, backward, AdamW, EMA update) and one action
(batch 1) of the Walker2d recipe's policy at K = 1 and K members, measured in the same run, on the CPU
with one thread. Ratios are the result; absolute times depend on the machine and its load.
`--velocity-dims` adds other velocity MLPs (the first is the baseline), e.g. a deeper one;
`--batch-sizes` other training batches (the first is the baseline; an action does not depend on it).

    python benchmarks/bench_ensemble_cost.py --sizes 1 3 5 --out docs/results/ensemble_cost
    python benchmarks/bench_ensemble_cost.py --sizes 1 5 --velocity-dims 256,256 256,256,256 --out docs/results/deep_cost
    python benchmarks/bench_ensemble_cost.py --sizes 1 5 --batch-sizes 128 256 --out docs/results/batch_cost
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, median  # noqa: E402

from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy  # noqa: E402
from lerobot_djfm.policy_common import check_dims  # noqa: E402


def recipe_policy(k: int, n: int, velocity_dims: tuple[int, ...] = (256, 256)) -> DenseJumpFlowPolicy:
    """configs/walker2d_recipe.json's network and options on Walker2d's sizes (17-D state, 6-D action)."""
    torch.manual_seed(0)
    return DenseJumpFlowPolicy(DenseJumpFlowConfig(
        device="cpu", input_features={"observation.state": PolicyFeature(FeatureType.STATE, (17,))},
        output_features={"action": PolicyFeature(FeatureType.ACTION, (6,))}, ensemble_size=k, layer_norm=True,
        velocity_dims=velocity_dims, ema_decay=0.999, time_sampling="uniform", solver="euler", num_inference_steps=n,
        noise_scale=0.0))


def train_step_s(policy: DenseJumpFlowPolicy, steps: int, warmup: int = 30, batch_size: int = 128) -> float:
    """Seconds per lerobot-train-like step at `batch_size` (data excluded)."""
    g = torch.Generator().manual_seed(0)
    batch = {"observation.state": torch.randn(batch_size, 17, generator=g),
             "action": torch.randn(batch_size, 6, generator=g)}
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=3e-4)
    policy.train()
    for i in range(warmup + steps):
        if i == warmup:
            start = time.perf_counter()
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.get_optim_params(), 10.0)
        optimizer.step()
        policy.update()
    return (time.perf_counter() - start) / steps


def action_s(policy: DenseJumpFlowPolicy, calls: int, warmup: int = 50) -> float:
    """Seconds per predict_action_chunk at batch 1 (one env step of lerobot-eval's policy work)."""
    policy.eval()
    state = {"observation.state": torch.randn(1, 17, generator=torch.Generator().manual_seed(1))}
    for i in range(warmup + calls):
        if i == warmup:
            start = time.perf_counter()
        policy.predict_action_chunk(state)
    return (time.perf_counter() - start) / calls


def dims_arg(text: str) -> tuple[int, ...]:
    """One --velocity-dims value, "256,256,256", as the widths it names."""
    try:
        return check_dims("--velocity-dims", (int(w) for w in text.split(",")))
    except ValueError:  # not an integer, or check_dims's refusal
        raise argparse.ArgumentTypeError(f"expected comma-separated positive widths such as 256,256, got {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 3, 5], help="ensemble sizes K (1 is the baseline)")
    p.add_argument("--n", type=int, default=16, help="velocity evaluations per action (N)")
    p.add_argument("--train-steps", type=int, default=300)
    p.add_argument("--actions", type=int, default=500)
    p.add_argument("--repeats", type=int, default=3, help="interleaved rounds; the median round is reported")
    p.add_argument("--velocity-dims", type=dims_arg, nargs="+", default=[(256, 256)], metavar="W,W,...",
                   help="velocity MLP hidden widths, one network per value; the first is the baseline")
    p.add_argument("--batch-sizes", type=int, nargs="+", default=[128],
                   help="training batch sizes, one row per value; the first is the baseline")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    if 1 not in args.sizes or any(k < 1 for k in args.sizes):
        raise SystemExit(f"error: --sizes must be integers >= 1 and include the baseline 1, got {args.sizes}")
    if any(b < 1 for b in args.batch_sizes):
        raise SystemExit(f"error: --batch-sizes must be integers >= 1, got {args.batch_sizes}")
    if (len(set(args.sizes)) < len(args.sizes) or len(set(args.velocity_dims)) < len(args.velocity_dims)
            or len(set(args.batch_sizes)) < len(args.batch_sizes)):
        raise SystemExit(f"error: --sizes, --velocity-dims and --batch-sizes must not repeat a value, got {args.sizes}, "
                         f"{[','.join(map(str, d)) for d in args.velocity_dims]} and {args.batch_sizes}")
    torch.set_num_threads(1)
    policies = {(dims, k): recipe_policy(k, args.n, dims) for dims in args.velocity_dims for k in args.sizes}
    keys = [(dims, k, b) for dims, k in policies for b in args.batch_sizes]
    rounds = {key: {"train": [], "act": []} for key in keys}
    for _ in range(args.repeats):  # interleaved, so a change in the machine's load hits every network alike
        for dims, k, b in keys:
            policy = policies[(dims, k)]
            rounds[(dims, k, b)]["train"].append(train_step_s(policy, args.train_steps, batch_size=b))
            rounds[(dims, k, b)]["act"].append(action_s(policy, args.actions))
    medians = {key: {what: median(v) for what, v in r.items()} for key, r in rounds.items()}
    base = medians[(args.velocity_dims[0], 1, args.batch_sizes[0])]
    rows = [{"velocity_dims": list(dims), "ensemble_size": k, "batch_size": b, "train_step_ms": 1e3 * m["train"],
             "action_ms": 1e3 * m["act"], "train_ratio": m["train"] / base["train"], "action_ratio": m["act"] / base["act"]}
            for (dims, k, b), m in medians.items()]
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {"command": "python " + shlex.join([sys.argv[0], *(argv if argv is not None else sys.argv[1:])]),
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "machine": f"{machine()}; 1 torch thread", "git": git_rev(), "n": args.n}
    (args.out / "cost.json").write_text(json.dumps({**meta, "rows": rows}, indent=2) + "\n")
    lines = [(f"| velocity MLP | ensemble_size K | training batch | training step | ratio | action at N = {args.n}, "
              "batch 1 | ratio |"), "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['velocity_dims']} | {r['ensemble_size']} | {r['batch_size']} | {r['train_step_ms']:.2f} ms | "
              f"{r['train_ratio']:.2f}x | {r['action_ms']:.3f} ms | {r['action_ratio']:.2f}x |" for r in rows]
    lines += ["", f"Command: `{meta['command']}`  ", f"Machine: {meta['machine']}; git {meta['git']}; {meta['date']}"]
    (args.out / "cost.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
