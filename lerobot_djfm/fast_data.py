"""In-memory training frames for `lerobot-train --policy.type=djfm`: LeRobot's loop, without the
per-sample dataset reads.

LeRobotDataset's `__getitem__` costs tens to hundreds of microseconds per frame (an HF/Arrow row
read, tensor conversion, per-key delta-timestamp queries), and the DataLoader then collates a
batch of per-frame dicts. For a state-only policy whose network step takes ~2 ms, that is most of
a training step. `InMemoryLeRobotDataset` reads every column once into tensors and serves a whole
batch with a few vectorised gathers through `__getitems__` (which torch's DataLoader calls with
the batch's indices when it exists). It returns exactly what LeRobotDataset returns, same keys in
the same order, same dtypes and values, `<key>_is_pad` for delta-timestamp keys, `task` strings,
and it leaves the sampler alone: LeRobot's `EpisodeAwareSampler` still draws the indices, so
shuffling and resume are LeRobot's own. Everything else (`meta`, `episodes`, `num_frames`,
`absolute_to_relative_idx`, `hf_dataset`, ...) is delegated to the wrapped dataset.

How `lerobot-train` picks it up: `install_train_hook()` (run when the plugin is imported, which
lerobot-train does before it builds the dataset) wraps `make_train_eval_datasets`. The wrapper
calls LeRobot's own function, then swaps in the in-memory dataset only when the policy is `djfm`
(or its baseline `djfm_ddpm`),
`--policy.in_memory_dataset` is true (the default), and the dataset is supported (no videos,
images or language columns, fixed-shape columns, under `--policy.in_memory_max_gb`). In every
other case LeRobot's datasets pass through untouched.
"""

from __future__ import annotations

import logging
import sys
from typing import Any

import numpy as np
import torch
from torch.utils.data._utils.collate import default_collate_fn_map

logger = logging.getLogger(__name__)


class PreCollatedBatch:
    """A batch that `__getitems__` already assembled; the default collate returns it unchanged.

    torch's fetcher always passes `__getitems__`'s result to the DataLoader's collate function, and
    lerobot-train uses torch's `default_collate` (for datasets without language columns). The
    collate registry maps this type to a pass-through, so the batch is built once, vectorised.
    """

    __slots__ = ("batch",)

    def __init__(self, batch: dict[str, Any]):
        self.batch = batch


def _collate_precollated(batch, *, collate_fn_map=None):
    if len(batch) != 1:
        raise RuntimeError(f"expected one pre-collated batch, got {len(batch)} items")
    return batch[0].batch


default_collate_fn_map[PreCollatedBatch] = _collate_precollated


def _unsupported_reason(dataset) -> str | None:
    """Why `dataset` cannot be served from memory (None when it can)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if not isinstance(dataset, LeRobotDataset):
        return f"{type(dataset).__name__} is not a map-style LeRobotDataset"
    meta = dataset.meta
    if meta.video_keys or meta.image_keys or meta.camera_keys:
        return "the dataset has image/video features"
    if meta.has_language_columns:
        return "the dataset has language columns (lerobot-train then uses its own collate)"
    if getattr(dataset, "image_transforms", None) is not None:
        return "image transforms are set"
    return None


def estimated_bytes(dataset) -> int:
    """Bytes the in-memory copy of `dataset`'s columns will take (numeric columns only)."""
    total = 0
    for key, ft in dataset.meta.features.items():
        if ft.get("dtype") in ("video", "image", "string"):
            continue
        itemsize = np.dtype("float32" if ft["dtype"] == "float32" else ft["dtype"]).itemsize
        total += int(np.prod(ft.get("shape") or (1,))) * itemsize
    return total * dataset.num_frames


class InMemoryLeRobotDataset(torch.utils.data.Dataset):
    """Serves a LeRobotDataset's frames from tensors read once; same items as `dataset[i]`.

    Args:
        dataset: a finalized, map-style LeRobotDataset (its `delta_timestamps` are honoured).
        verify: compare a few frames against LeRobot's own `__getitem__` at construction and raise
            if any key, dtype or value differs (cheap; on by default).
    """

    def __init__(self, dataset, *, verify: bool = True):
        reason = _unsupported_reason(dataset)
        if reason is not None:
            raise ValueError(f"cannot serve this dataset from memory: {reason}")
        self._base = dataset
        hf = dataset.hf_dataset  # loads the Arrow table if needed
        n = len(hf)
        # The reference item fixes the key order, dtypes and per-frame shapes we must reproduce.
        reference = dataset[0]
        columns: dict[str, torch.Tensor] = {}
        for key in hf.column_names:
            if key not in reference or not isinstance(reference[key], torch.Tensor):
                continue
            ref = reference[key]
            if dataset.delta_timestamps and key in dataset.delta_timestamps:
                frame_shape = ref.shape[1:]
            else:
                frame_shape = ref.shape
            columns[key] = self._read_column(hf, key, n, frame_shape, ref.dtype)
        self._columns = columns
        self._column_order = [k for k in hf.column_names if k in columns]

        # Episode bounds per row, and absolute -> row mapping (episode-filtered datasets).
        ep_from = torch.as_tensor(np.asarray(dataset.meta.episodes["dataset_from_index"]), dtype=torch.int64)
        ep_to = torch.as_tensor(np.asarray(dataset.meta.episodes["dataset_to_index"]), dtype=torch.int64)
        ep_idx = columns["episode_index"]
        self._ep_start = ep_from[ep_idx]
        self._ep_end = ep_to[ep_idx]
        abs_idx = columns["index"]
        self._abs_to_row = torch.full((int(abs_idx.max()) + 1,), -1, dtype=torch.int64)
        self._abs_to_row[abs_idx] = torch.arange(n, dtype=torch.int64)

        self._delta: dict[str, torch.Tensor] = {}
        if dataset.delta_timestamps:
            from lerobot.datasets.feature_utils import get_delta_indices

            for key, deltas in get_delta_indices(dataset.delta_timestamps, dataset.fps).items():
                self._delta[key] = torch.tensor(deltas, dtype=torch.int64)

        tasks = dataset.meta.tasks
        names = {int(row): name for name, row in zip(tasks.index, tasks["task_index"], strict=True)}
        task_index = columns["task_index"]
        self._task_names = [names.get(i, "") for i in range(int(task_index.max()) + 1)]
        self._task_index_list = task_index.tolist()
        if verify:
            self.verify(sorted({0, n // 2, n - 1}))

    @staticmethod
    def _read_column(hf, key: str, n: int, frame_shape, dtype: torch.dtype) -> torch.Tensor:
        """One Arrow column -> a (n, *frame_shape) tensor of `dtype`, without per-row Python work."""
        import pyarrow as pa

        col = hf.data.column(key).combine_chunks()
        while pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type) or pa.types.is_large_list(
            col.type
        ):
            col = col.flatten()
        values = col.to_numpy(zero_copy_only=False)
        if values.size != n * int(np.prod(frame_shape, dtype=np.int64)):
            raise ValueError(f"column {key!r} is not fixed-shape {tuple(frame_shape)} per frame")
        out = torch.from_numpy(np.array(values, copy=True)).reshape(n, *frame_shape)
        return out.to(dtype)

    # --- delegation: everything the train loop reads besides the items ---------------------------
    def __getattr__(self, name: str):
        base = self.__dict__.get("_base")
        if base is None:  # during unpickling, before __dict__ is restored
            raise AttributeError(name)
        return getattr(base, name)

    @property
    def base_dataset(self):
        """The wrapped LeRobotDataset."""
        return self._base

    def __len__(self) -> int:
        return len(self._base)

    def __repr__(self) -> str:
        return f"InMemoryLeRobotDataset({self._base!r})"

    # --- items -----------------------------------------------------------------------------------
    def _gather(self, rows: torch.Tensor) -> dict[str, Any]:
        """The collated batch for row positions `rows` (1-D int64), as default_collate builds it."""
        batch: dict[str, Any] = {key: self._columns[key][rows] for key in self._column_order}
        if self._delta:
            abs_idx = batch["index"]
            start = self._ep_start[rows][:, None]
            end = self._ep_end[rows][:, None]
            padding = {}
            for key, deltas in self._delta.items():
                query = abs_idx[:, None] + deltas[None, :]
                padding[f"{key}_is_pad"] = (query < start) | (query >= end)
                if key in self._columns:
                    clamped = torch.minimum(torch.maximum(query, start), end - 1)
                    batch[key] = self._columns[key][self._abs_to_row[clamped]]
            batch.update(padding)
        task_index = self._task_index_list
        batch["task"] = [self._task_names[task_index[r]] for r in rows.tolist()]
        return batch

    def __getitem__(self, idx: int) -> dict[str, Any]:
        if isinstance(idx, slice):
            return [self[i] for i in range(*idx.indices(len(self)))]
        idx = int(idx)
        if not -len(self) <= idx < len(self):
            raise IndexError(f"index {idx} out of range for {len(self)} frames")
        batch = self._gather(torch.tensor([idx % len(self)], dtype=torch.int64))
        return {key: value[0] for key, value in batch.items()}

    def __getitems__(self, indices) -> list[PreCollatedBatch]:
        rows = torch.as_tensor(list(indices), dtype=torch.int64)
        return [PreCollatedBatch(self._gather(rows))]

    def verify(self, indices) -> None:
        """Raises if any of `indices` differs from LeRobotDataset's own item (keys, dtype, values)."""
        for idx in indices:
            mine, ref = self[idx], self._base[idx]
            if list(mine) != list(ref):
                raise AssertionError(f"frame {idx}: keys {list(mine)} != LeRobotDataset's {list(ref)}")
            for key, value in ref.items():
                other = mine[key]
                if isinstance(value, torch.Tensor):
                    if other.dtype != value.dtype or other.shape != value.shape or not torch.equal(other, value):
                        raise AssertionError(f"frame {idx}: {key!r} differs from LeRobotDataset's")
                elif other != value:
                    raise AssertionError(f"frame {idx}: {key!r} = {other!r} != LeRobotDataset's {value!r}")


def maybe_in_memory(dataset, policy_cfg) -> Any:
    """`InMemoryLeRobotDataset(dataset)` when a djfm / djfm_ddpm config asks for it and the dataset allows it."""
    from lerobot_djfm.policy_common import StateOnlyConfig

    if dataset is None or not isinstance(policy_cfg, StateOnlyConfig):
        return dataset
    if not getattr(policy_cfg, "in_memory_dataset", False):
        return dataset
    reason = _unsupported_reason(dataset)
    if reason is None:
        limit = float(getattr(policy_cfg, "in_memory_max_gb", 0.0)) * 1024**3
        size = estimated_bytes(dataset)
        if size > limit:
            reason = f"it needs ~{size / 1024**3:.2f} GB, over --policy.in_memory_max_gb"
    if reason is not None:
        logger.info("djfm: using LeRobotDataset's per-sample reads (%s)", reason)
        return dataset
    wrapped = InMemoryLeRobotDataset(dataset)
    logger.info(
        "djfm: serving %d frames from memory (%.1f MB; --policy.in_memory_dataset=false to turn off)",
        len(wrapped),
        estimated_bytes(dataset) / 1024**2,
    )
    return wrapped


def _fast_sampler_class():
    """LeRobot's EpisodeAwareSampler with the epoch's index list computed in one vectorised pass.

    The stock sampler maps each shuffled position to a frame with a per-index `np.searchsorted`
    and a tensor `int()` (~7 us per index, ~0.9 ms per batch of 128 on this CPU). This subclass
    yields the same indices in the same order from the same `(seed, epoch)` permutation; state and
    epoch advancement are LeRobot's own. One fix on top: `set_epoch` counts from the epoch a resume
    loaded (docs/reliability.md, row 60), where LeRobot 0.6.1's sampler replays epoch 0.
    """
    from lerobot.datasets.sampler import EpisodeAwareSampler

    class VectorizedEpisodeAwareSampler(EpisodeAwareSampler):
        _epoch_offset = 0  # the epoch a resume loaded (load_state_dict)

        def epoch_indices(self, epoch: int, start: int = 0) -> list[int]:
            """The frame indices `_iter_epoch(epoch, start)` yields, as one list."""
            if self.shuffle:
                order = torch.randperm(self._num_frames, generator=self._epoch_generator(epoch)).numpy()
                positions = order[start:].astype(np.int64)
            else:
                positions = np.arange(start, self._num_frames, dtype=np.int64)
            cum = np.asarray(self._cum_lengths, dtype=np.int64)
            episode = np.searchsorted(cum, positions, side="right")
            before = np.concatenate([np.zeros(1, dtype=np.int64), cum[:-1]])
            absolute = (np.asarray(self._starts, dtype=np.int64)[episode] + positions - before[episode]).tolist()
            if self._absolute_to_relative is not None:
                mapping = self._absolute_to_relative
                return [mapping[idx] for idx in absolute]
            return absolute

        def _iter_epoch(self, epoch: int, start: int):
            yield from self.epoch_indices(epoch, start)

        def load_state_dict(self, state: dict) -> None:
            super().load_state_dict(state)
            self._epoch_offset = state["epoch"]

        def set_epoch(self, epoch: int) -> None:
            """accelerate's DataLoaderShard calls this with its own pass count, which starts at 0 in a resumed
            process; counted from the loaded epoch, a resume continues that epoch's permutation."""
            super().set_epoch(epoch + self._epoch_offset)

    VectorizedEpisodeAwareSampler.__name__ = "EpisodeAwareSampler"
    VectorizedEpisodeAwareSampler.__qualname__ = "EpisodeAwareSampler"
    return VectorizedEpisodeAwareSampler


def _train_modules() -> list:
    """lerobot-train's module, imported as a console script or run with `python -m`."""
    modules = [sys.modules.get("lerobot.scripts.lerobot_train")]
    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None) == "lerobot.scripts.lerobot_train":
        modules.append(main)
    return [m for m in modules if m is not None and hasattr(m, "make_train_eval_datasets")]


def _use_fast_sampler() -> None:
    """Points lerobot-train's `EpisodeAwareSampler` at the vectorised one (same indices)."""
    cls = None
    for module in _train_modules():
        current = getattr(module, "EpisodeAwareSampler", None)
        if current is None or getattr(current, "epoch_indices", None) is not None:
            continue
        cls = cls or _fast_sampler_class()
        module.EpisodeAwareSampler = cls


def _tune_train_config(cfg, policy_cfg) -> None:
    """What the in-memory path changes in the run, each step logged.

    * DataLoader workers: a batch is now one ~30 us gather, so worker processes only add IPC and
      compete with the trainer for cores (LeRobot's default of 4 halved the steps/s on 2 cores):
      `num_workers` is set to 0.
    * Threads: only a warning. On a CPU shared with other jobs, torch's default intra-op threads made
      a step of this small MLP 20x slower than one thread; `OMP_NUM_THREADS=1` is the fix.
    """
    workers = getattr(cfg, "num_workers", 0)
    if workers:
        logger.info(
            "djfm: in-memory dataset: DataLoader workers only add overhead here; using num_workers=0 "
            "instead of %d (--policy.in_memory_dataset=false keeps LeRobot's reader and workers)",
            workers,
        )
        cfg.num_workers = 0
    device = str(getattr(policy_cfg, "device", "cpu") or "cpu")
    if device.startswith("cpu") and torch.get_num_threads() > 1:
        logger.warning(
            "djfm: training on CPU with %d torch threads; on a machine shared with other jobs, "
            "OMP_NUM_THREADS=1 is often many times faster for this small MLP (docs/performance.md)",
            torch.get_num_threads(),
        )


def _wrap_factory(original):
    if getattr(original, "_djfm_wrapped", False):
        return original

    def make_train_eval_datasets(cfg, *args, **kwargs):
        train_ds, eval_ds = original(cfg, *args, **kwargs)
        policy_cfg = getattr(cfg, "policy", None)
        if getattr(cfg, "is_reward_model_training", False):
            return train_ds, eval_ds
        fast_train = maybe_in_memory(train_ds, policy_cfg)
        if fast_train is not train_ds:
            _use_fast_sampler()
            _tune_train_config(cfg, policy_cfg)
        return fast_train, maybe_in_memory(eval_ds, policy_cfg)

    make_train_eval_datasets._djfm_wrapped = True
    make_train_eval_datasets.__wrapped__ = original
    make_train_eval_datasets.__doc__ = original.__doc__
    return make_train_eval_datasets


def install_train_hook() -> None:
    """Wraps `make_train_eval_datasets` in LeRobot's factory and in lerobot-train if it is loaded.

    Idempotent. The wrapper is a pass-through unless the policy is djfm / djfm_ddpm with in_memory_dataset on.
    """
    try:
        from lerobot.datasets import factory
    except Exception:  # noqa: BLE001 - plugin import must never fail
        logger.debug("djfm: lerobot.datasets.factory unavailable; in-memory hook not installed")
        return
    factory.make_train_eval_datasets = _wrap_factory(factory.make_train_eval_datasets)
    for module in _train_modules():  # already imported: it bound the unwrapped name
        module.make_train_eval_datasets = _wrap_factory(module.make_train_eval_datasets)
