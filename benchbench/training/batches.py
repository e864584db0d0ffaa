"""The detector trainer's batches: crops of a split augmented per sample, in background processes."""

from __future__ import annotations

from typing import Iterator

import numpy as np
import torch

from benchbench.data.augment import Augmenter
from benchbench.nn.detector import to_input
from benchbench.training.splits import Split


class AugmentedBatches(torch.utils.data.Dataset):
    """Batch i of an epoch, augmented; each sample's rng comes from (seed, epoch, index), so the
    result does not depend on the worker that makes it or on where a resumed run starts."""

    def __init__(self, split: Split, augmenter: Augmenter | None, order: list[np.ndarray], seed: int, epoch: int) -> None:
        self.split, self.augmenter, self.order, self.seed, self.epoch = split, augmenter, order, seed, epoch

    def __len__(self) -> int:
        return len(self.order)

    def __getitem__(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        index = self.order[i]
        images, keypoints = self.split.images[index], self.split.keypoints[index]
        if self.augmenter is not None:
            pairs = [self.augmenter.apply(im, kp, np.random.default_rng([self.seed, self.epoch, int(j)]))
                     for im, kp, j in zip(images, keypoints, index)]
            images = np.stack([p[0] for p in pairs])
            keypoints = np.stack([p[1] for p in pairs]).astype(np.float32)
        return images, keypoints


def _worker_init(_: int) -> None:
    """Augmentation workers use one OpenCV thread: the training process owns the other cores."""
    import cv2

    cv2.setNumThreads(1)


def epoch_batches(split: Split, augmenter: Augmenter | None, order: list[np.ndarray], seed: int, epoch: int,
                  workers: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The epoch's (images, keypoints) batches, augmented in `workers` background processes (0: here)."""
    data = AugmentedBatches(split, augmenter, order, seed, epoch)
    if workers <= 0 or augmenter is None:
        return (data[i] for i in range(len(data)))
    loader = torch.utils.data.DataLoader(data, batch_size=None, shuffle=False, num_workers=workers,
                                         worker_init_fn=_worker_init, prefetch_factor=4)
    return ((np.asarray(im), np.asarray(kp)) for im, kp in loader)


def as_batch(images: np.ndarray, channels_last: bool) -> torch.Tensor:
    """uint8 N×H×W×3 -> normalised float32 network input."""
    x = torch.from_numpy(to_input(images))
    return x.contiguous(memory_format=torch.channels_last) if channels_last else x
