"""`djfm-prep`: convert Minari datasets and D4RL files into LeRobotDataset v3 for `lerobot-train`.

    djfm-prep minari mujoco/walker2d/expert-v0 --episodes 8 --output data/walker2d_8ep
    djfm-prep d4rl pen-expert-v1.hdf5 --env AdroitHandPen-v1 --episodes 30 --output data/pen_30ep
    djfm-prep minari mujoco/walker2d/expert-v0 --episodes 8 --mirror --output data/walker2d_8ep_mirror
    djfm-prep minari mujoco/walker2d/expert-v0 --episodes 8 --min-return 3000 --output data/walker2d_8ep_kept

User errors print `error: ...` on stderr and exit 2; Ctrl-C exits 130; neither leaves an output behind.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from datasets_prep import __version__
from datasets_prep.errors import DatasetPrepError
from datasets_prep.rollouts import DEFAULT_SEED as DEFAULT_ROLLOUT_SEED
from datasets_prep.rollouts import Rollouts

EXIT_USER_ERROR = 2
EXIT_PUSH_FAILED = 1
EXIT_INTERRUPTED = 130


def _positive_int(text: str) -> int:
    """argparse type: an int >= 0 (0 is rejected later as an empty selection, with that message)."""
    try:
        value = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from exc
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative; expected a count >= 1")
    return value


def _add_common(p: argparse.ArgumentParser, env_required: bool) -> None:
    """Options shared by both sources (output, selection, hub), so they read the same everywhere."""
    p.add_argument("--output", "-o", required=True, type=Path, help="dataset folder to create")
    p.add_argument("--repo-id", help="LeRobot repo id (default: local/<output folder name>)")
    p.add_argument(
        "--env",
        required=env_required,
        help="gymnasium env id the data belongs to"
        + ("" if env_required else " (default: the dataset's own)"),
    )
    sel = p.add_mutually_exclusive_group()
    sel.add_argument("--episodes", type=_positive_int, metavar="K", help="convert the first K episodes")
    sel.add_argument(
        "--max-frames", type=_positive_int, metavar="M", help="convert the first M steps (last episode cut)"
    )
    p.add_argument(
        "--min-return",
        type=float,
        metavar="R",
        help="of the selected episodes keep those whose return is >= R (filtered BC: drop the expert's "
        "failures); the dropped ids and returns are recorded in meta/djfm_source.json",
    )
    p.add_argument(
        "--trim-failed",
        type=_positive_int,
        metavar="K",
        help="drop the last K steps of each selected episode that ended in a termination (a fall), keeping "
        "the rest of it; the trimmed ids are recorded in meta/djfm_source.json",
    )
    p.add_argument(
        "--repeat-failed",
        type=_positive_int,
        nargs=2,
        metavar=("K", "C"),
        help="append C copies of the last K steps of each selected episode that ended in a termination, "
        "each as an episode after the others (oversampling the approach to a fall); recorded in "
        "meta/djfm_source.json",
    )
    p.add_argument(
        "--corrective",
        nargs=2,
        metavar=("C", "NOISE"),
        help="append C copies of the kept episodes whose states are perturbed by NOISE x each observation "
        "dim's std and labelled through the simulator with the correction that returns to the expert's "
        "state --corrective-horizon steps later (Walker2d-v5; for horizon-1 policies); recorded in "
        "meta/djfm_source.json",
    )
    p.add_argument(
        "--corrective-horizon",
        type=_positive_int,
        metavar="H",
        help="with --corrective: steps ahead of the expert state the correction aims at (default 8)",
    )
    p.add_argument("--corrective-seed", type=int, help="with --corrective: perturbation seed (default 0)")
    p.add_argument(
        "--rollouts",
        nargs=2,
        metavar=("CHECKPOINT", "K"),
        help="append the successful ones of K rollouts of a trained djfm policy (its pretrained_model folder, "
        "with the solver, N and noise_scale saved there) in the env, by the task's success rule: one round "
        "of filtered self-imitation; recorded in meta/djfm_source.json",
    )
    p.add_argument(
        "--rollouts-seed",
        type=int,
        help=f"with --rollouts: the first reset seed (default {DEFAULT_ROLLOUT_SEED}; the others follow it)",
    )
    p.add_argument("--task", help="task string stored with every frame (default: the env id)")
    p.add_argument(
        "--mirror",
        action="store_true",
        help="also write each episode's left-right mirror, after the originals (Walker2d-v5: its legs swapped)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --output")
    p.add_argument("--push-to-hub", action="store_true", help="upload with LeRobotDataset.push_to_hub after")
    p.add_argument("--private", action="store_true", help="with --push-to-hub: create a private repo")
    p.add_argument("--license", help="with --push-to-hub: license id for the dataset card (e.g. mit)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="djfm-prep", description="Convert expert trajectories into a LeRobotDataset v3 (state-only)."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="source", required=True)
    m = sub.add_parser("minari", help="a Minari dataset id (looked up under MINARI_DATASETS_PATH)")
    m.add_argument("dataset_id", help="e.g. mujoco/walker2d/expert-v0")
    _add_common(m, env_required=False)
    d = sub.add_parser("d4rl", help="a D4RL .hdf5 file or a decision-transformer .pkl file")
    d.add_argument("file", type=Path, help="path to the .hdf5 / .pkl file")
    _add_common(d, env_required=True)
    return parser


def _open_source(args: argparse.Namespace):
    """Imports only the reader asked for (minari and h5py are slow to import)."""
    if args.source == "minari":
        from datasets_prep.sources.minari_source import MinariSource

        return MinariSource(args.dataset_id)
    from datasets_prep.sources.d4rl_source import D4RLSource

    return D4RLSource(args.file)


def _corrective(args: argparse.Namespace):
    """The --corrective settings, checked before any source is opened; None without --corrective."""
    from datasets_prep.corrective import Corrective

    given = {"horizon": args.corrective_horizon, "seed": args.corrective_seed}
    given = {k: v for k, v in given.items() if v is not None}
    if args.corrective is None:
        if given:
            raise DatasetPrepError(
                "--corrective-horizon and --corrective-seed only make sense with --corrective"
            )
        return None
    copies, noise = args.corrective
    try:
        copies, noise = int(copies), float(noise)
    except ValueError as exc:
        raise DatasetPrepError(
            f"--corrective {args.corrective[0]} {args.corrective[1]}; expected an integer count and a number"
        ) from exc
    return Corrective(copies, noise, **given)


def _rollouts(args: argparse.Namespace):
    """The --rollouts settings, checked before any source is opened; None without --rollouts."""
    if args.rollouts is None:
        if args.rollouts_seed is not None:
            raise DatasetPrepError("--rollouts-seed only makes sense with --rollouts")
        return None
    seed = {} if args.rollouts_seed is None else {"seed": args.rollouts_seed}
    return Rollouts.parse(*args.rollouts, **seed)


def run(args: argparse.Namespace) -> int:
    """Converts, prints a one-line summary, and pushes when asked."""
    from datasets_prep.writer import convert, push_to_hub

    if args.private and not args.push_to_hub:
        raise DatasetPrepError("--private only makes sense with --push-to-hub")
    corrective = _corrective(args)
    rollouts = _rollouts(args)
    source = _open_source(args)
    if args.env and source.env_id and args.env != source.env_id:
        print(
            f"note: the data were recorded in {source.env_id}; checking and recording them as {args.env}",
            file=sys.stderr,
        )
    result = convert(
        source,
        args.output,
        repo_id=args.repo_id,
        env_id=args.env,
        episodes=args.episodes,
        max_frames=args.max_frames,
        task=args.task,
        overwrite=args.overwrite,
        progress=not args.quiet,
        mirror=args.mirror,
        min_return=args.min_return,
        trim_failed=args.trim_failed,
        repeat_failed=tuple(args.repeat_failed) if args.repeat_failed else None,
        corrective=corrective,
        rollouts=rollouts,
    )
    if result.dropped:
        print(
            f"--min-return {args.min_return:g} dropped {len(result.dropped)} episode(s): source ids "
            + ", ".join(map(str, result.dropped)),
            file=sys.stderr,
        )
    if result.trimmed:
        print(
            f"--trim-failed {args.trim_failed} trimmed {len(result.trimmed)} episode(s) that ended in a "
            "termination: source ids " + ", ".join(map(str, result.trimmed)),
            file=sys.stderr,
        )
    if result.repeated:
        k, c = args.repeat_failed
        print(
            f"--repeat-failed {k} {c} appended {c} copies of the last {k} steps of {len(result.repeated)} "
            "episode(s) that ended in a termination: source ids " + ", ".join(map(str, result.repeated)),
            file=sys.stderr,
        )
    if result.corrective:
        c = result.corrective
        print(
            f"--corrective {c['copies']} {c['noise']:g}: {c['labels']} labels in {c['num_episodes']} episode(s) "
            f"({c['recovered']} of {c['steps']} steps recovered; mean |correction| {c['mean_abs_change']:.3f}, "
            f"error left {c['mean_error_ratio']:.0%})",
            file=sys.stderr,
        )
    if result.rollouts:
        r = result.rollouts
        print(
            f"--rollouts: {r['succeeded']} of {r['rollouts']} episodes succeeded ({r['solver']}, N = "
            f"{r['num_inference_steps']}, noise_scale {r['noise_scale']:g}); appended as {r['episodes']}",
            file=sys.stderr,
        )
    print(
        f"wrote {result.num_frames} frames in {result.num_episodes} episodes to {result.root} "
        f"(repo_id {result.repo_id}, {result.frames_per_second:,.0f} frames/s)"
    )
    if args.push_to_hub:
        try:
            push_to_hub(result.root, result.repo_id, private=args.private, license=args.license)
        except Exception as exc:  # network/auth: the dataset itself is fine and stays
            print(
                f"error: push to the Hub failed ({type(exc).__name__}: {exc}); dataset kept at {result.root}",
                file=sys.stderr,
            )
            return EXIT_PUSH_FAILED
        print(f"pushed {result.repo_id} to the Hugging Face Hub")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code (2 for user errors, 130 for Ctrl-C)."""
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except DatasetPrepError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("error: interrupted; no output was written", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
