"""Plain numpy references for the speed work of issue #8 (segment table, step displacement)."""

import numpy as np


def segment_table(front):
    """The segment table of ``sharpfront._spatial.segment_table``, vectorised numpy (the
    implementation before it was compiled): same keys and shapes."""
    pts = front.points
    off = front.offsets
    n = front.n_curves
    m = pts.shape[0]
    sizes = np.diff(off)
    curve = np.repeat(np.arange(n, dtype=np.int64), sizes)
    b = np.empty_like(pts)
    if m:
        b[:-1] = pts[1:]
        last = off[1:] - 1
        b[last] = pts[off[:-1]] + front.L * front.winding
    d = b - pts
    length = np.hypot(d[:, 0], d[:, 1])
    cs = np.cumsum(length)
    first_cs = np.zeros(n)
    if n:
        first_cs = np.concatenate([[0.0], cs])[off[:-1]]
    s0 = np.concatenate([[0.0], cs[:-1]]) - np.repeat(first_cs, sizes) if m else np.zeros(0)
    s1 = s0 + length
    perimeter = np.zeros(n)
    if n:
        perimeter = s1[off[1:] - 1]
    return {
        "a": pts,
        "b": b,
        "curve": curve,
        "s0": s0,
        "s1": s1,
        "perimeter": perimeter,
        "length": length,
    }


def normal_displacement(X0, X1, offsets, shift):
    """Largest normal marker displacement of the step X0 -> X1 (the stepper's measure): per
    marker ``|d x c| / |c|`` with ``d = X1 - X0`` and ``c`` the chord of the marker's two old
    neighbours, ``X0[i+1] - X0[i-1]`` (periodic, closing shift ``shift[c]``)."""
    out = 0.0
    for c in range(offsets.size - 1):
        p = X0[offsets[c] : offsets[c + 1]]
        q = X1[offsets[c] : offsets[c + 1]]
        nxt = np.roll(p, -1, axis=0)
        nxt[-1] += shift[c]
        prv = np.roll(p, 1, axis=0)
        prv[0] -= shift[c]
        ch = nxt - prv
        d = q - p
        dn = np.abs(d[:, 0] * ch[:, 1] - d[:, 1] * ch[:, 0]) / np.hypot(ch[:, 0], ch[:, 1])
        out = max(out, float(dn.max()))
    return out


def gather_curves(dst, dst_off, src, src_off, which):
    """numpy reference of ``sharpfront.remesh._gather_curves`` (returns a new array)."""
    out = dst.copy()
    for c, k in enumerate(which):
        if k >= 0:
            out[dst_off[c] : dst_off[c + 1]] = src[src_off[k] : src_off[k + 1]]
    return out
