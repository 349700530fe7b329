"""Time-contrastive losses on embeddings, each returning (loss, accuracy).

Accuracy is the fraction of (anchor, positive, negative) comparisons the embedding already gets right,
d(a, p) < d(a, n): a loss-independent number to compare runs with different losses and margins.
"""

import torch
import torch.nn.functional as F  # noqa: N812
from torch import Tensor


def _masked_mean(values: Tensor, mask: Tensor) -> Tensor:
    """Mean over `mask`; 0 (still differentiable) when nothing is valid, e.g. a batch of edge frames."""
    mask = mask.to(values.dtype)
    return (values * mask).sum() / mask.sum().clamp(min=1.0)


def triplet_loss(
    anchor: Tensor,
    positives: Tensor,
    negatives: Tensor,
    positive_mask: Tensor,
    negative_mask: Tensor,
    margin: float,
) -> tuple[Tensor, Tensor]:
    """Hinge on squared distances, averaged over every valid (positive, negative) pair of each anchor.

    anchor (N, D); positives (N, P, D); negatives (N, M, D); masks (N, P) and (N, M) say which
    candidates are real frames (not clamped padding).
    """
    d_pos = (positives - anchor[:, None]).pow(2).sum(-1)  # (N, P)
    d_neg = (negatives - anchor[:, None]).pow(2).sum(-1)  # (N, M)
    gap = d_pos[:, :, None] - d_neg[:, None, :]  # (N, P, M)
    valid = positive_mask[:, :, None] & negative_mask[:, None, :]
    loss = _masked_mean(F.relu(gap + margin), valid)
    accuracy = _masked_mean((gap < 0).float(), valid)
    return loss, accuracy


def npairs_loss(anchor: Tensor, positive: Tensor, temperature: float) -> tuple[Tensor, Tensor]:
    """Multi-view n-pairs: row i's positive is positive[i], every other row of the batch a negative.

    anchor, positive (N, D). Softmax cross-entropy over similarities a_i . p_j / temperature.
    """
    logits = anchor @ positive.T / temperature
    targets = torch.arange(len(anchor), device=anchor.device)
    loss = F.cross_entropy(logits, targets)
    off_diagonal = ~torch.eye(len(anchor), dtype=torch.bool, device=anchor.device)
    accuracy = _masked_mean((logits.diagonal()[:, None] > logits).float(), off_diagonal)
    return loss, accuracy
