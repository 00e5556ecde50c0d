"""The quasimetric heads by name: the one registry from which the ``quasimetric.head`` choices are derived.

Example:
    >>> sorted(HEADS)
    ['asym_norm', 'iqe', 'mrn', 'sum']
    >>> type(make_head("sum", dim=16, components=4)).__name__
    'SumHead'
"""

from __future__ import annotations

from collections.abc import Callable

from quasinav.quasimetrics.asymmetric_norm import AsymmetricNormHead
from quasinav.quasimetrics.base import QuasimetricHead
from quasinav.quasimetrics.iqe import IQEHead
from quasinav.quasimetrics.mrn import MRNHead
from quasinav.quasimetrics.sum_head import SumHead

__all__ = ["HEADS", "make_head"]

# name -> builder(dim, components)
HEADS: dict[str, Callable[[int, int], QuasimetricHead]] = {
    "asym_norm": lambda dim, components: AsymmetricNormHead(dim),  # the paper's d_H
    "iqe": lambda dim, components: IQEHead(dim, components=components),
    "mrn": lambda dim, components: MRNHead(dim),
    "sum": lambda dim, components: SumHead(AsymmetricNormHead(dim), IQEHead(dim, components=components)),  # d_H + IQE
}


def make_head(name: str, dim: int, components: int = 8) -> QuasimetricHead:
    """The head called ``name`` (a key of :data:`HEADS`) on ``dim``-dimensional embeddings."""
    if name not in HEADS:
        raise ValueError(f"unknown quasimetric head {name!r}; expected one of {sorted(HEADS)}")
    return HEADS[name](dim, components)
