"""The front state: every interface of a periodic box in one structure of arrays.

Conventions (the contract every other module relies on)
-------------------------------------------------------
* ``points``, shape (M, 2), float64: *unwrapped* marker coordinates. Within a curve consecutive
  markers are joined by the straight segment between their stored coordinates (no jumps of a
  period); the segment closing the curve joins its last marker to ``points[first] + L * winding``.
* ``offsets``, shape (n + 1,), int64: curve ``c`` owns ``points[offsets[c]:offsets[c+1]]``;
  ``offsets[0] == 0``, ``offsets[-1] == M``, every curve has at least 3 markers.
* ``winding``, shape (n, 2), int64: how many times curve ``c`` wraps round the torus in x and y;
  ``(0, 0)`` for a closed loop, ``(±1, 0)`` for the rims of a horizontal stripe, etc. Total winding
  of all curves is zero.
* ``ids``, shape (n,), int64: persistent, unique curve ids (the event log refers to them).
* Precipitate (n = 1) lies on the **left** of each curve's direction: the outer rim of a cluster
  runs counter-clockwise, the rim of a hole clockwise.
* ``background``: 0 if the region outside every closed loop is empty plate, 1 if it is precipitate
  (a box-filling precipitate with holes). Ignored when wrapping curves exist.

Precipitate area: with the signed curve areas
:math:`a_c = \\tfrac12 \\sum_i p_i \\times p_{i+1} + \\tfrac12 p_0 \\times W_c` (with
:math:`p_m = p_0 + W_c`, :math:`W_c = L w_c`), which is the shoelace area for a closed loop and
is independent of the start marker, :math:`A = \\sum_c a_c + L^2\\,\\mathrm{background}` when no
curve wraps, and :math:`A = (\\sum_c a_c) \\bmod L^2` otherwise (derivation: docs/methods.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["FrontState"]


@dataclass(eq=False)
class FrontState:
    r"""All interfaces of an L x L periodic box (see the module docstring for the conventions).

    Parameters
    ----------
    points : ndarray, shape (M, 2)
        Unwrapped marker coordinates, float64.
    offsets : ndarray, shape (n + 1,)
        Curve start indices into ``points``, int64.
    L : float
        Box side.
    winding : ndarray, shape (n, 2), optional
        Torus winding numbers per curve (default all zero).
    ids : ndarray, shape (n,), optional
        Persistent curve ids (default ``0..n-1``).
    background : int, optional
        Phase outside all closed loops: 0 empty (default), 1 precipitate.
    """

    points: np.ndarray
    offsets: np.ndarray
    L: float
    winding: np.ndarray | None = None
    ids: np.ndarray | None = None
    background: int = 0
    next_id: int = field(default=-1)

    def __post_init__(self) -> None:
        pts = np.ascontiguousarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (M, 2), got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points contain NaN or infinite coordinates")
        off = np.ascontiguousarray(self.offsets, dtype=np.int64)
        if off.ndim != 1 or off.size < 1 or off[0] != 0 or off[-1] != pts.shape[0]:
            raise ValueError("offsets must be 1-D, start at 0 and end at len(points)")
        n = off.size - 1
        if n and np.any(np.diff(off) < 3):
            bad = int(np.flatnonzero(np.diff(off) < 3)[0])
            raise ValueError(f"curve {bad} has fewer than 3 markers (each curve needs >= 3)")
        L = float(self.L)
        if not np.isfinite(L) or L <= 0:
            raise ValueError(f"L = {L!r} is out of range; allowed range: L > 0")
        w = (
            np.zeros((n, 2), np.int64)
            if self.winding is None
            else np.ascontiguousarray(self.winding, dtype=np.int64).reshape(n, 2)
        )
        if n and np.any(w.sum(axis=0) != 0):
            raise ValueError(f"total winding of all curves must be zero, got {w.sum(axis=0)}")
        ids = (
            np.arange(n, dtype=np.int64)
            if self.ids is None
            else np.ascontiguousarray(self.ids, dtype=np.int64).reshape(n)
        )
        if np.unique(ids).size != n:
            raise ValueError("curve ids must be unique")
        if self.background not in (0, 1):
            raise ValueError(f"background = {self.background!r}; allowed values: 0 or 1")
        self.points, self.offsets, self.L, self.winding, self.ids = pts, off, L, w, ids
        if self.next_id < 0:
            self.next_id = int(ids.max()) + 1 if n else 0

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_curves(cls, curves, L, winding=None, ids=None, background=0) -> FrontState:
        """Build a state from a sequence of ``(m_c, 2)`` arrays, one per curve."""
        curves = [np.asarray(c, dtype=np.float64) for c in curves]
        for i, c in enumerate(curves):
            if c.ndim != 2 or c.shape[1] != 2:
                raise ValueError(f"curve {i} must have shape (m, 2), got {c.shape}")
        lengths = [c.shape[0] for c in curves]
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        points = np.concatenate(curves) if curves else np.zeros((0, 2))
        return cls(points, offsets, L, winding, ids, background)

    @classmethod
    def _trusted(cls, points, offsets, L, winding, ids, background, next_id) -> FrontState:
        """Wrap arrays that already satisfy the contract (no validation, no copies).

        For library-internal fronts built from a valid state (the simulation's own arrays,
        curves kept by a surgery): ``points`` (M, 2) float64 C-contiguous, ``offsets``
        (n + 1,) int64, ``winding`` (n, 2) int64, ``ids`` (n,) int64 unique, ``next_id`` set.
        The O(M) checks of the public constructor are skipped; the caller guarantees them.
        """
        obj = cls.__new__(cls)
        obj.points, obj.offsets, obj.L = points, offsets, float(L)
        obj.winding, obj.ids = winding, ids
        obj.background, obj.next_id = int(background), int(next_id)
        return obj

    @classmethod
    def empty(cls, L, background=0) -> FrontState:
        """A box with no interface (all empty plate, or all precipitate)."""
        return cls(np.zeros((0, 2)), np.zeros(1, np.int64), L, background=background)

    def copy(self) -> FrontState:
        """Deep copy."""
        return FrontState(
            self.points.copy(),
            self.offsets.copy(),
            self.L,
            self.winding.copy(),
            self.ids.copy(),
            self.background,
            self.next_id,
        )

    # ------------------------------------------------------------------ access
    @property
    def n_curves(self) -> int:
        return self.offsets.size - 1

    @property
    def n_markers(self) -> int:
        return self.points.shape[0]

    @property
    def wraps(self) -> bool:
        """Whether any curve wraps round the torus."""
        return bool(np.any(self.winding != 0))

    def curve(self, c: int) -> np.ndarray:
        """View of curve ``c``'s markers, shape (m_c, 2)."""
        return self.points[self.offsets[c] : self.offsets[c + 1]]

    def curve_sizes(self) -> np.ndarray:
        """Markers per curve, shape (n,)."""
        return np.diff(self.offsets)

    # ------------------------------------------------------------------ geometry (numpy reference)
    def signed_areas(self) -> np.ndarray:
        r"""Signed area :math:`a_c` of every curve, shape (n,) (positive for a CCW loop)."""
        out = np.empty(self.n_curves)
        for c in range(self.n_curves):
            p = self.curve(c)
            W = self.L * self.winding[c]
            q = np.roll(p, -1, axis=0)
            q[-1] = p[0] + W
            out[c] = 0.5 * (
                np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]) + p[0, 0] * W[1] - p[0, 1] * W[0]
            )
        return out

    def precipitate_area(self) -> float:
        """Total precipitate area A (see the module docstring)."""
        s = float(np.sum(self.signed_areas()))
        L2 = self.L * self.L
        if self.wraps:
            return s % L2
        return s + L2 * self.background

    def perimeters(self) -> np.ndarray:
        """Length of every curve, shape (n,)."""
        out = np.empty(self.n_curves)
        for c in range(self.n_curves):
            p = self.curve(c)
            q = np.roll(p, -1, axis=0)
            q[-1] = p[0] + self.L * self.winding[c]
            out[c] = np.sum(np.hypot(*(q - p).T))
        return out

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for storage (readable with numpy alone)."""
        return {
            "points": self.points,
            "offsets": self.offsets,
            "winding": self.winding,
            "ids": self.ids,
            "L": np.float64(self.L),
            "background": np.int64(self.background),
            "next_id": np.int64(self.next_id),
        }

    @classmethod
    def from_arrays(cls, d) -> FrontState:
        """Inverse of :meth:`to_arrays`."""
        return cls(
            d["points"],
            d["offsets"],
            float(d["L"]),
            d["winding"],
            d["ids"],
            int(d["background"]),
            int(d["next_id"]),
        )
