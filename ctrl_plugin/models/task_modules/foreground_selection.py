"""FSD's per-class foreground selection with its training warm-up (docs/design.md "FSD"), pure
torch (no registry; the schedule is driven by ``FSDWarmupHook``).

``scores (P, C)`` are per-point class probabilities (sigmoid of the segmentation logits) of
all samples of a batch, ``batch (P,)`` the sample of each point. Modes:

* **warm-up** (iteration < ``enable_after``): per class the ``topk[c]`` highest-scored points
  over the **whole batch** are foreground;
* **buffered thresholds** (``enable_after`` ≤ iteration < ``enable_after + buffer_iters``):
  ``score > thr[c] + buffer``, the buffer falling linearly from ``threshold_buffer`` to 0;
* **thresholds** afterwards (and at test): ``score > thr[c]``.

Then every sample without a foreground point of class ``c`` gets its first point (lowest
index) as foreground for ``c``, so every sample reaches the heads. FSD forces one point of
**every** sample of the batch as soon as one sample is starved (in CUDA-atomic order); we force
only the starved samples, deterministically, so that at test a sample's result does not depend
on the other samples of its batch.
"""
from typing import NamedTuple, Optional, Sequence

import torch


class ForegroundSchedule(NamedTuple):
    """Where training is in the warm-up: ``topk`` mode, or the thresholds to apply."""

    topk: bool
    thresholds: tuple


def foreground_schedule(iteration: Optional[int], thresholds: Sequence[float],
                        enable_after: int = 4000, threshold_buffer: float = 0.3,
                        buffer_iters: int = 8000) -> ForegroundSchedule:
    """The mode at training ``iteration`` (None: test — plain thresholds)."""
    thr = tuple(float(t) for t in thresholds)
    if iteration is None:
        return ForegroundSchedule(False, thr)
    if iteration < enable_after:
        return ForegroundSchedule(True, thr)
    left = max(0.0, 1.0 - (iteration - enable_after) / max(buffer_iters, 1))
    return ForegroundSchedule(False, tuple(t + threshold_buffer * left for t in thr))


def select_foreground(scores: torch.Tensor, batch: torch.Tensor, num_samples: int,
                      schedule: ForegroundSchedule, topk: Sequence[int] = (600, 200, 200)
                      ) -> torch.Tensor:
    """``(P, C)`` bool foreground mask of every point and class (see module docstring)."""
    p, c = scores.shape
    mask = torch.zeros((p, c), dtype=torch.bool, device=scores.device)
    if p == 0:
        return mask
    for k in range(c):
        if schedule.topk:
            n = min(int(topk[k]), p)
            mask[torch.topk(scores[:, k], n).indices, k] = True
        else:
            mask[:, k] = scores[:, k] > schedule.thresholds[k]
    counts = torch.zeros((num_samples, c), dtype=torch.int64, device=scores.device)
    counts.index_add_(0, batch.long(), mask.long())
    pos = torch.arange(p, device=scores.device)
    first = torch.full((num_samples,), p, dtype=torch.int64, device=scores.device)
    first.scatter_reduce_(0, batch.long(), pos, reduce='amin')
    sample, cls = torch.nonzero((counts == 0) & (first < p)[:, None], as_tuple=True)
    mask[first[sample], cls] = True
    return mask
