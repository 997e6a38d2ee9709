"""Training-step CPU time: torch's for-loop AdamW (what LeRobot's AdamWConfig builds on the CPU) against
the plugin's preset (`lerobot_djfm.optim.FusedAdamWConfig`, torch's fused kernel), in the same run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_optimizer.py            # table + docs/performance.md
    .venv/bin/python benchmarks/bench_optimizer.py --repeats 1 --steps 50 --no-write   # quick look

The step is the bare loop of bench_train.py (forward, backward, clip_grad_norm, optimizer step,
zero_grad, the policy's `update()`: its EMA) on random normalised Walker2d-shaped batches (17-D state,
6-D action, batch 128) for the Walker2d recipe's network (layer norm, EMA 0.999), one network and the
5-member ensemble preset. The two optimizers alternate repeat by repeat on the same policy weights, and
time is the thread's CPU time, which waiting for a core on a shared machine does not inflate.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import git_rev, machine, median, table, write_section

STATE_DIM, ACTION_DIM, BATCH = 17, 6, 128


def make_policy(ensemble_size: int):
    import torch
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_djfm import DenseJumpFlowConfig, DenseJumpFlowPolicy

    cfg = DenseJumpFlowConfig(
        device="cpu",
        time_sampling="uniform",
        layer_norm=True,
        ema_decay=0.999,
        ensemble_size=ensemble_size,
        input_features={"observation.state": PolicyFeature(FeatureType.STATE, (STATE_DIM,))},
        output_features={"action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,))},
    )
    torch.manual_seed(0)
    return DenseJumpFlowPolicy(cfg).train()


def step_ms(policy, optimizer, clip: float, steps: int) -> dict[str, float]:
    """CPU ms per training step, and of its optimizer.step alone, over `steps` steps (after 10 warm-up)."""
    import torch

    g = torch.Generator().manual_seed(0)
    batches = [
        {
            "observation.state": torch.randn(BATCH, STATE_DIM, generator=g),
            "action": torch.randn(BATCH, ACTION_DIM, generator=g),
        }
        for _ in range(8)
    ]
    total = opt_part = 0.0
    for i in range(steps + 10):
        t0 = time.thread_time()
        loss, _ = policy.forward(batches[i % len(batches)])
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), clip)
        t1 = time.thread_time()
        optimizer.step()
        t2 = time.thread_time()
        optimizer.zero_grad()
        policy.update()
        t3 = time.thread_time()
        if i >= 10:
            total += t3 - t0
            opt_part += t2 - t1
    return {"step": total / steps * 1e3, "optimizer": opt_part / steps * 1e3}


def ema_ms(ensemble_size: int, repeats: int, steps: int) -> dict[str, float]:
    """CPU ms of one EMA update of the policy's averaged weights: two foreach passes (mul, add) against
    `ema_update_`'s one (lerp), alternating repeat by repeat."""
    import torch

    from lerobot_djfm.ema import ema_update_

    policy = make_policy(ensemble_size)
    averaged, trained = list(policy.model.parameters()), list(policy.raw_model.parameters())

    def two_passes():
        torch._foreach_mul_(averaged, 0.999)
        torch._foreach_add_(averaged, trained, alpha=0.001)

    runs: dict[str, list[float]] = {"two passes": [], "lerp": []}
    for _ in range(repeats):
        for name, fn in (("two passes", two_passes), ("lerp", lambda: ema_update_(averaged, trained, 0.999))):
            t0 = time.thread_time()
            for _ in range(steps):
                fn()
            runs[name].append((time.thread_time() - t0) / steps * 1e3)
    return {name: median(v) for name, v in runs.items()}


def measure(ensemble_size: int, repeats: int, steps: int) -> dict[str, dict[str, float]]:
    from lerobot.optim.optimizers import AdamWConfig

    policy = make_policy(ensemble_size)
    preset = policy.config.get_optimizer_preset()
    lerobot_adamw = AdamWConfig(
        lr=preset.lr, betas=preset.betas, eps=preset.eps, weight_decay=preset.weight_decay
    )
    runs: dict[str, list[dict[str, float]]] = {"loop": [], "fused": []}
    for _ in range(repeats):
        for name, opt_cfg in (("loop", lerobot_adamw), ("fused", preset)):
            p = copy.deepcopy(policy)  # the same weights for both, every repeat
            runs[name].append(step_ms(p, opt_cfg.build(p.get_optim_params()), preset.grad_clip_norm, steps))
    return {name: {k: median([r[k] for r in rs]) for k in rs[0]} for name, rs in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=300, help="timed steps per repeat and optimizer")
    parser.add_argument(
        "--no-write", action="store_true", help="print the table, leave docs/performance.md alone"
    )
    args = parser.parse_args()

    import torch

    torch.set_num_threads(1)
    rows = []
    for k in (1, 5):
        r = measure(k, args.repeats, args.steps)
        n_params = sum(p.numel() for p in make_policy(k).get_optim_params())
        loop, fused = r["loop"], r["fused"]
        ema = ema_ms(k, args.repeats, args.steps)
        rows.append(
            [
                "one network" if k == 1 else f"ensemble of {k}",
                f"{n_params:,}",
                f"{loop['optimizer']:.2f}",
                f"{fused['optimizer']:.2f}",
                f"{loop['optimizer'] / fused['optimizer']:.1f}x",
                f"{loop['step']:.2f}",
                f"{fused['step']:.2f}",
                f"{loop['step'] / fused['step']:.2f}x",
                f"{ema['two passes']:.2f}",
                f"{ema['lerp']:.2f}",
            ]
        )
        print(rows[-1], flush=True)
    body = "\n".join(
        [
            (
                f"Machine: {machine()}. Commit {git_rev()}. Batch {BATCH}, Walker2d shapes, "
                "the Walker2d recipe's network (layer norm, EMA 0.999)."
            ),
            (
                f"Command: `OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_optimizer.py --repeats {args.repeats} "
                f"--steps {args.steps}` (thread CPU time, medians of {args.repeats} repeats; the two optimizers "
                "alternate repeat by repeat from the same weights; both whole steps include the one-pass EMA update)."
            ),
            "",
            table(
                [
                    "network",
                    "trained parameters",
                    "optimizer.step, for-loop AdamW (ms)",
                    "optimizer.step, fused (ms)",
                    "speed-up",
                    "whole step, for-loop (ms)",
                    "whole step, fused (ms)",
                    "speed-up",
                    "EMA update, mul + add (ms)",
                    "EMA update, lerp (ms)",
                ],
                rows,
            ),
        ]
    )
    print(body)
    if not args.no_write:
        write_section("optimizer", body)


if __name__ == "__main__":
    main()
