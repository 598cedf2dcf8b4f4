"""Plain numpy references for the scenes kernels (obviously correct, slow)."""

import numpy as np


def rsa_naive(L, radii, cand, min_gap, max_tries):
    """Random sequential addition with a brute-force minimum-image check over all placed circles.

    Consumes the candidate rows in order exactly like ``sharpfront._scenes_kernels._rsa_kernel``.
    Returns ``(centers (n, 2) with NaN rows for unplaced circles, i, status)``.
    """
    n = radii.shape[0]
    centers = np.full((n, 2), np.nan)
    i = tries = c = 0
    while i < n:
        if c >= cand.shape[0]:
            return centers, i, 1
        if tries >= max_tries:
            return centers, i, 2
        x = cand[c]
        c += 1
        tries += 1
        d = centers[:i] - x
        d -= L * np.rint(d / L)
        if i and np.any(np.sqrt((d**2).sum(axis=1)) < radii[:i] + radii[i] + min_gap):
            continue
        centers[i] = x
        i += 1
        tries = 0
    return centers, i, 0


def torus_min_gaps(L, centers, radii):
    """Smallest rim-to-rim distance over all pairs, brute force over the 9 periodic images."""
    best = np.inf
    n = len(radii)
    for i in range(n):
        for j in range(i + 1, n):
            for sx in (-1, 0, 1):
                for sy in (-1, 0, 1):
                    d = np.hypot(*(centers[j] + L * np.array([sx, sy]) - centers[i]))
                    best = min(best, d - radii[i] - radii[j])
    return best
