"""Map grids for the figures: cell edges around the maps' cell centres."""

from __future__ import annotations

import numpy as np

__all__ = ["cell_edges"]


def cell_edges(c: np.ndarray, default: float) -> np.ndarray:
    """Cell edges (G+1,) around centres ``c`` (G,); one centre gets a cell ``default`` wide."""
    c = np.asarray(c, float)
    if len(c) == 1:
        return np.array([c[0] - default / 2, c[0] + default / 2])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
