"""The in-memory training data path gives exactly what LeRobot's own dataset, sampler and loop give."""

from __future__ import annotations

import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.datasets.sampler import EpisodeAwareSampler
from safetensors.torch import load_file
from torch.utils.data import DataLoader

from helpers import make_tiny_dataset, run_cli
from lerobot_djfm import fast_data
from lerobot_djfm.fast_data import InMemoryLeRobotDataset, PreCollatedBatch

FPS = 50


@pytest.fixture(scope="module")
def tiny_root(tmp_path_factory):
    # Episodes of different lengths so that chunks hit both episode ends at different places.
    root = tmp_path_factory.mktemp("fast_data") / "data"
    return make_tiny_dataset(root, n_episodes=3, episode_len=13, fps=FPS)


def chunk(n: int) -> dict[str, list[float]]:
    return {"action": [i / FPS for i in range(n)]}


def assert_same_item(mine: dict, ref: dict, where: str) -> None:
    assert list(mine) == list(ref), f"{where}: keys {list(mine)} != {list(ref)}"
    for key, value in ref.items():
        if isinstance(value, torch.Tensor):
            other = mine[key]
            assert isinstance(other, torch.Tensor), f"{where}: {key} is {type(other)}"
            assert other.dtype == value.dtype and other.shape == value.shape, (
                f"{where}: {key} {other.dtype}{tuple(other.shape)} != {value.dtype}{tuple(value.shape)}"
            )
            assert torch.equal(other, value), f"{where}: {key} values differ"
        else:
            assert type(mine[key]) is type(value) and mine[key] == value, f"{where}: {key}"


CASES = [
    pytest.param({}, id="horizon1"),
    pytest.param({"delta_timestamps": chunk(4)}, id="chunk4"),
    pytest.param({"delta_timestamps": {"action": [-2 / FPS, 0.0, 1 / FPS], "observation.state": [-1 / FPS, 0.0]}}, id="past_and_future"),
    pytest.param({"delta_timestamps": chunk(3), "episodes": [0, 2]}, id="episode_subset"),
]


@pytest.mark.parametrize("kwargs", CASES)
def test_every_item_equals_lerobot_dataset_getitem(tiny_root, kwargs):
    ref = LeRobotDataset("local/djfm_tiny", root=tiny_root, **kwargs)
    fast = InMemoryLeRobotDataset(ref)
    assert len(fast) == len(ref)
    for idx in range(len(ref)):
        assert_same_item(fast[idx], ref[idx], f"frame {idx}")
    if "delta_timestamps" in kwargs:  # the test must exercise padding on both sides, not only inside episodes
        pads = torch.stack([ref[i]["action_is_pad"] for i in range(len(ref))])
        assert pads.any() and not pads.all()


@pytest.mark.parametrize("kwargs", CASES)
def test_dataloader_batches_equal_the_plain_path_with_lerobots_sampler(tiny_root, kwargs):
    ref = LeRobotDataset("local/djfm_tiny", root=tiny_root, **kwargs)
    fast = InMemoryLeRobotDataset(ref)

    def sampler():  # as lerobot-train builds it
        return EpisodeAwareSampler(
            ref.meta.episodes["dataset_from_index"],
            ref.meta.episodes["dataset_to_index"],
            episode_indices_to_use=ref.episodes,
            shuffle=True,
            seed=7,
            absolute_to_relative_idx=ref.absolute_to_relative_idx,
        )

    plain = list(DataLoader(ref, batch_size=8, sampler=sampler(), num_workers=0))
    served = list(DataLoader(fast, batch_size=8, sampler=sampler(), num_workers=0))
    assert len(plain) == len(served) and len(plain) > 2
    for i, (a, b) in enumerate(zip(plain, served, strict=True)):
        assert_same_item(b, a, f"batch {i}")
    # the order really is shuffled (so the comparison above covers the sampler's permutation)
    assert plain[0]["index"].tolist() != sorted(plain[0]["index"].tolist())


def test_getitems_returns_one_precollated_batch_and_default_collate_passes_it_through(tiny_root):
    from torch.utils.data import default_collate

    fast = InMemoryLeRobotDataset(LeRobotDataset("local/djfm_tiny", root=tiny_root))
    items = fast.__getitems__([3, 1, 4])
    assert len(items) == 1 and isinstance(items[0], PreCollatedBatch)
    batch = default_collate(items)
    assert batch["index"].tolist() == [3, 1, 4] and batch["task"] == ["tiny"] * 3


def test_worker_processes_get_the_same_batches(tiny_root):
    """Spawned workers (LeRobot's default context) unpickle the dataset and still collate it."""
    ref = LeRobotDataset("local/djfm_tiny", root=tiny_root, delta_timestamps=chunk(3))
    fast = InMemoryLeRobotDataset(ref)
    order = torch.randperm(len(ref), generator=torch.Generator().manual_seed(1)).tolist()
    plain = list(DataLoader(ref, batch_size=8, sampler=order))
    served = list(DataLoader(fast, batch_size=8, sampler=order, num_workers=1, multiprocessing_context="spawn"))
    for i, (a, b) in enumerate(zip(plain, served, strict=True)):
        assert_same_item(b, a, f"batch {i}")


def test_delegates_what_the_train_loop_reads(tiny_root):
    ref = LeRobotDataset("local/djfm_tiny", root=tiny_root, episodes=[0, 2])
    fast = InMemoryLeRobotDataset(ref)
    assert fast.meta is ref.meta and fast.episodes == [0, 2]
    assert fast.num_frames == ref.num_frames and fast.num_episodes == 2
    assert fast.absolute_to_relative_idx == ref.absolute_to_relative_idx
    with pytest.raises(IndexError):
        fast[len(ref)]


def test_verify_catches_a_corrupted_column(tiny_root):
    fast = InMemoryLeRobotDataset(LeRobotDataset("local/djfm_tiny", root=tiny_root))
    fast._columns["action"][5, 0] += 1.0
    with pytest.raises(AssertionError, match="action"):
        fast.verify([5])


# --- the vectorised sampler -----------------------------------------------------------------------
SAMPLER_CASES = [
    dict(shuffle=True, seed=3),
    dict(shuffle=False),
    dict(shuffle=True, seed=0, drop_n_last_frames=2, drop_n_first_frames=1),
    dict(shuffle=True, seed=5, episode_indices_to_use=[0, 2]),
]


@pytest.mark.parametrize("kwargs", SAMPLER_CASES)
def test_vectorised_sampler_yields_lerobots_indices(kwargs):
    fast_cls = fast_data._fast_sampler_class()
    starts, ends = [0, 13, 20, 41], [13, 20, 41, 50]
    stock, fast = EpisodeAwareSampler(starts, ends, **kwargs), fast_cls(starts, ends, **kwargs)
    for _ in range(3):  # three epochs: the permutation depends on (seed, epoch)
        assert list(iter(fast)) == list(iter(stock))
    state = {"epoch": 7, "start_index": 11}  # resume mid-epoch
    stock.load_state_dict(state)
    fast.load_state_dict(state)
    assert list(iter(fast)) == list(iter(stock))
    assert len(fast) == len(stock) and fast.state_dict() == stock.state_dict()


def test_vectorised_sampler_maps_absolute_to_relative_indices():
    fast_cls = fast_data._fast_sampler_class()
    mapping = {i: i - 13 for i in range(13, 41)}
    kwargs = dict(episode_indices_to_use=[1, 2], shuffle=True, seed=2, absolute_to_relative_idx=mapping)
    stock = EpisodeAwareSampler([0, 13, 20], [13, 20, 41], **kwargs)
    fast = fast_cls([0, 13, 20], [13, 20, 41], **kwargs)
    assert list(iter(fast)) == list(iter(stock))


# --- the lerobot-train hook -----------------------------------------------------------------------
class _Cfg:
    def __init__(self, policy, num_workers=4):
        self.policy, self.num_workers, self.is_reward_model_training = policy, num_workers, False


def _djfm_cfg(**kw):
    from lerobot_djfm import DenseJumpFlowConfig

    return DenseJumpFlowConfig(device="cpu", **kw)


def test_hook_swaps_in_memory_data_only_for_djfm_policies_with_the_flag_on(tiny_root):
    from lerobot.datasets import factory

    assert getattr(factory.make_train_eval_datasets, "_djfm_wrapped", False), "installed at plugin import"
    ref = LeRobotDataset("local/djfm_tiny", root=tiny_root)
    wrapped = fast_data._wrap_factory(lambda cfg: (ref, None))

    cfg = _Cfg(_djfm_cfg())
    train_ds, eval_ds = wrapped(cfg)
    assert isinstance(train_ds, InMemoryLeRobotDataset) and eval_ds is None
    assert cfg.num_workers == 0  # workers only add IPC to an in-memory gather

    cfg = _Cfg(_djfm_cfg(in_memory_dataset=False))
    assert wrapped(cfg)[0] is ref and cfg.num_workers == 4
    cfg = _Cfg(_djfm_cfg(in_memory_max_gb=1e-9))  # too big for the cap: LeRobot's reader
    assert wrapped(cfg)[0] is ref and cfg.num_workers == 4

    from lerobot_djfm.ddpm import DDPMBaselineConfig

    cfg = _Cfg(DDPMBaselineConfig(device="cpu"))  # the Diffusion baseline trains from memory too
    assert isinstance(wrapped(cfg)[0], InMemoryLeRobotDataset) and cfg.num_workers == 0
    cfg = _Cfg(DDPMBaselineConfig(device="cpu", in_memory_dataset=False))
    assert wrapped(cfg)[0] is ref and cfg.num_workers == 4

    class OtherPolicy:
        type = "diffusion"
        in_memory_dataset = True

    cfg = _Cfg(OtherPolicy())
    assert wrapped(cfg)[0] is ref and cfg.num_workers == 4


def test_config_validates_the_new_fields():
    with pytest.raises(ValueError, match="in_memory_dataset"):
        _djfm_cfg(in_memory_dataset="yes")
    with pytest.raises(ValueError, match="in_memory_max_gb"):
        _djfm_cfg(in_memory_max_gb=0)


@pytest.mark.slow
def test_lerobot_train_learns_the_same_weights_in_memory_and_from_lerobots_reader(tmp_path, tiny_root):
    """Same seed -> bit-identical weights: the same samples, in the same order, with the same chunks."""
    weights = {}
    for flag in ("true", "false"):
        out = tmp_path / f"train_{flag}"
        proc = run_cli(
            [
                "lerobot-train", "--policy.type=djfm", "--dataset.repo_id=local/djfm_tiny", f"--dataset.root={tiny_root}",
                "--steps=12", "--batch_size=8", "--num_workers=0", "--log_freq=4", "--save_freq=12",
                f"--output_dir={out}", "--policy.device=cpu", "--policy.chunk_size=3", "--policy.n_action_steps=2",
                f"--policy.in_memory_dataset={flag}",
            ],
            tmp_path,
        )
        assert ("serving" in proc.stderr + proc.stdout) == (flag == "true")
        weights[flag] = load_file(out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors")
    assert weights["true"].keys() == weights["false"].keys()
    for key, value in weights["false"].items():
        assert torch.equal(weights["true"][key], value), key
