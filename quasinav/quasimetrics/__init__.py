"""Quasimetric heads and embeddings.

Every head maps two ``(..., dim)`` embeddings to distances ``(...)`` and has ``pairwise``:

* :class:`AsymmetricNormHead`: the paper's ``d_H`` (symmetric half-L1 plus a potential);
* :class:`IQEHead`: Interval Quasimetric Embedding (sum or max-mean reduction);
* :class:`MRNHead`: Metric Residual Network, fixed p = 1 variant;
* :class:`SumHead`: sum of heads, e.g. ``d_H + IQE``.

Heads by name: :data:`HEADS` / :func:`make_head`. :class:`StateActionEmbedding` gives ``psi(s)`` and ``e(s, a) = T(psi(s), a)``.
"""

from quasinav.quasimetrics.asymmetric_norm import AsymmetricNormHead
from quasinav.quasimetrics.base import QuasimetricHead
from quasinav.quasimetrics.embedding import StateActionEmbedding, latent_dynamics_loss
from quasinav.quasimetrics.iqe import IQEHead, interval_union_length
from quasinav.quasimetrics.mrn import MRNHead
from quasinav.quasimetrics.negatives import negative_indices
from quasinav.quasimetrics.registry import HEADS, make_head
from quasinav.quasimetrics.sum_head import SumHead

__all__ = [
    "HEADS",
    "make_head",
    "AsymmetricNormHead",
    "IQEHead",
    "MRNHead",
    "QuasimetricHead",
    "StateActionEmbedding",
    "SumHead",
    "interval_union_length",
    "latent_dynamics_loss",
    "negative_indices",
]
