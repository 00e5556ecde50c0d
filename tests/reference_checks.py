"""Independent references the tests compare against: a textbook Dijkstra and a deep equality of states."""

import heapq
import math

import numpy as np
import torch
from tensordict import TensorDictBase


def heap_dijkstra(edges: dict[tuple[int, int], float], n: int, source: int) -> np.ndarray:
    """Costs from ``source`` to every node over the directed ``edges`` ``{(u, v): w}`` (inf where unreachable)."""
    adj = [[] for _ in range(n)]
    for (u, v), w in edges.items():
        adj[u].append((v, w))
    dist = [math.inf] * n
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for v, w in adj[u]:
            if d + w < dist[v]:
                dist[v] = d + w
                heapq.heappush(heap, (dist[v], v))
    return np.array(dist)


def assert_same(a, b, path=""):
    """``a == b`` exactly, recursing through dicts, lists, tensors and TensorDicts; the failing path is named."""
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), path
    elif isinstance(a, TensorDictBase):
        assert a.shape == b.shape and bool((a == b).all()), path
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b, path
