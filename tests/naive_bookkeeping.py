"""Plain numpy references for the run loop's bookkeeping kernels (sharpfront._bookkeeping_kernels)."""

import numpy as np


def perimeter_total(points, offsets, shift):
    """Sum over curves of the polygon length, the closing segment ending at first + shift."""
    total = 0.0
    for c in range(offsets.size - 1):
        p = points[offsets[c] : offsets[c + 1]]
        q = np.vstack([p[1:], p[:1] + shift[c]])
        total += float(np.sum(np.linalg.norm(q - p, axis=1)))
    return total
