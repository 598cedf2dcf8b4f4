"""Compiled kernels for :mod:`sharpfront.scenes` (random sequential addition on the torus).

Private: called only through :func:`sharpfront.scenes.place_circles`, which validates inputs.
The plain reference implementation is ``tests/naive_scenes.py``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit

__all__ = ["place_rsa"]


@njit
def _rsa_kernel(L, radii, cand, min_gap, max_tries, i0, tries0, centers, head, nxt, ncell):
    """Place circles ``i0, i0+1, ...`` (radii descending) at the first non-overlapping candidates.

    ``head`` (ncell*ncell,) / ``nxt`` (n,) hold a linked-list cell grid of the placed circles
    (cell side ``L / ncell >= 2 max(r) + min_gap``); with ``ncell < 3`` every placed circle is
    checked. Returns ``(i, tries, status)``: status 0 all placed, 1 candidates used up,
    2 ``max_tries`` reached for circle ``i``.
    """
    n = radii.shape[0]
    i = i0
    tries = tries0
    c = 0
    h = L / ncell
    while i < n:
        if c >= cand.shape[0]:
            return i, tries, 1
        if tries >= max_tries:
            return i, tries, 2
        x = cand[c, 0]
        y = cand[c, 1]
        c += 1
        tries += 1
        ok = True
        if ncell >= 3:
            cx = min(int(x / h), ncell - 1)
            cy = min(int(y / h), ncell - 1)
            for ox in range(-1, 2):
                if not ok:
                    break
                for oy in range(-1, 2):
                    if not ok:
                        break
                    cell = ((cx + ox) % ncell) * ncell + (cy + oy) % ncell
                    j = head[cell]
                    while j >= 0:
                        dx = centers[j, 0] - x
                        dy = centers[j, 1] - y
                        dx -= L * np.rint(dx / L)
                        dy -= L * np.rint(dy / L)
                        if math.sqrt(dx * dx + dy * dy) < radii[j] + radii[i] + min_gap:
                            ok = False
                            break
                        j = nxt[j]
        else:
            for j in range(i):
                dx = centers[j, 0] - x
                dy = centers[j, 1] - y
                dx -= L * np.rint(dx / L)
                dy -= L * np.rint(dy / L)
                if math.sqrt(dx * dx + dy * dy) < radii[j] + radii[i] + min_gap:
                    ok = False
                    break
        if not ok:
            continue
        centers[i, 0] = x
        centers[i, 1] = y
        if ncell >= 3:
            cell = min(int(x / h), ncell - 1) * ncell + min(int(y / h), ncell - 1)
            nxt[i] = head[cell]
            head[cell] = i
        i += 1
        tries = 0
    return i, tries, 0


class _Grid:
    """Cell grid state carried between kernel calls (one placement)."""

    def __init__(self, L, radii, min_gap):
        reach = 2.0 * float(radii.max()) + min_gap
        self.ncell = max(1, int(L // reach)) if reach > 0 else 1
        self.head = np.full(self.ncell * self.ncell, -1, np.int64)
        self.nxt = np.full(radii.shape[0], -1, np.int64)


def place_rsa(L, radii, cand, min_gap, max_tries, i0, tries0, centers, grid=None):
    """Run the kernel on one batch of candidates; ``grid`` carries the cell lists between calls.

    Parameters
    ----------
    L : float
    radii : ndarray, shape (n,), float64, descending
    cand : ndarray, shape (K, 2), float64 in [0, L)
    min_gap : float
    max_tries, i0, tries0 : int
    centers : ndarray, shape (n, 2), float64 (rows < i0 already placed; written in place)
    grid : _Grid, optional (created when None; pass the same one for the next batch)

    Returns
    -------
    (i, tries, status, grid)
    """
    if grid is None:
        grid = _Grid(L, radii, min_gap)
    i, tries, status = _rsa_kernel(
        float(L),
        np.ascontiguousarray(radii, dtype=np.float64),
        np.ascontiguousarray(cand, dtype=np.float64),
        float(min_gap),
        int(max_tries),
        int(i0),
        int(tries0),
        centers,
        grid.head,
        grid.nxt,
        int(grid.ncell),
    )
    return int(i), int(tries), int(status), grid
