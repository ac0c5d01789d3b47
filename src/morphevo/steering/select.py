"""Choosing diverse agents to test (docs/paper-notes.md section 8), as a pure function of measure vectors.

Diversity of an agent = its mean Euclidean distance to all the others. The ``top`` most diverse are
scanned from the most diverse down; an agent is kept unless it lies closer than ``min_distance`` to one
already kept; the first ``n`` kept are returned. Ties in diversity (equal floats, e.g. duplicate
vectors) go to the agent given first, so the result depends on the input order only through ties.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.distance import pdist, squareform

from morphevo.errors import MorphevoError
from morphevo.limits import MAX_SELECTION_CANDIDATES, check_at_most

T = TypeVar("T")

Scaling = Literal["raw", "standardised"]
SCALINGS: tuple[str, ...] = ("raw", "standardised")


def scale(vectors: ArrayLike, scaling: Scaling = "raw") -> np.ndarray:
    """The vectors as a float array, raw or standardised per column (z-scores, population std).

    A column that is constant carries no information and becomes 0 when standardised.
    """
    array = np.asarray(vectors, dtype=float)
    if scaling == "raw":
        return array
    if scaling != "standardised":
        raise MorphevoError(f"scaling {scaling!r} is not one of {list(SCALINGS)}")
    std = array.std(axis=0)
    centred = array - array.mean(axis=0)
    return np.divide(centred, std, out=np.zeros_like(centred), where=std > 0)


def diversity(vectors: np.ndarray) -> np.ndarray:
    """Mean Euclidean distance of each row to every other row (0 for a single row)."""
    count = len(vectors)
    if count < 2:
        return np.zeros(count)
    return squareform(pdist(vectors)).sum(axis=1) / (count - 1)


def _check(ids: Sequence[object], vectors: np.ndarray, n: int, top: int, min_distance: float) -> None:
    if vectors.ndim != 2:
        raise MorphevoError(
            f"measure vectors must be a table of agents x measures, not shape {vectors.shape}"
        )
    if len(ids) != len(vectors):
        raise MorphevoError(f"{len(ids)} ids but {len(vectors)} measure vectors")
    if not np.isfinite(vectors).all():
        bad = sorted({int(i) for i in np.argwhere(~np.isfinite(vectors))[:, 0]})
        raise MorphevoError(f"measure vectors of agents {[ids[i] for i in bad]} are not finite")
    if n < 1 or top < 1:
        raise MorphevoError(f"n ({n}) and top ({top}) must be >= 1")
    check_at_most("candidates compared pairwise", len(vectors), MAX_SELECTION_CANDIDATES)
    if not np.isfinite(min_distance) or min_distance < 0:
        raise MorphevoError(f"min_distance must be a finite number >= 0, got {min_distance}")


def select_diverse(
    ids: Sequence[T] | None,
    vectors: ArrayLike,
    *,
    n: int = 10,
    top: int = 30,
    min_distance: float = 0.5,
    scaling: Scaling = "raw",
) -> list[T] | list[int]:
    """Up to ``n`` diverse agents, most diverse first: the ids given (row indices when ``ids`` is None).

    ``vectors`` is agents x measures (e.g. ``PAPER_MEASURES`` per agent). Distances, diversity and
    ``min_distance`` are all taken after ``scaling``. Two agents returned are never closer than
    ``min_distance``; one at exactly ``min_distance`` is kept (the paper's code dropped only closer ones).
    """
    raw = np.asarray(vectors, dtype=float)
    labels: Sequence = range(len(raw)) if ids is None else ids
    if raw.size == 0 and len(labels) == 0:
        return []
    _check(labels, raw, n, top, min_distance)
    array = scale(raw, scaling)
    order = np.argsort(-diversity(array), kind="stable")[:top]
    kept: list[int] = []
    for candidate in order:
        if all(np.linalg.norm(array[candidate] - array[k]) >= min_distance for k in kept):
            kept.append(int(candidate))
            if len(kept) == n:
                break
    return [labels[k] for k in kept]
