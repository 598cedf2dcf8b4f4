r"""Initial conditions: functions that return a :class:`~sharpfront.front.FrontState`.

Every scene follows the front-state contract (precipitate on the **left** of each curve: cluster
rims counter-clockwise, hole rims clockwise, stripe rims wrapping with winding ``(±1, 0)`` or
``(0, ±1)``) and places its markers *exactly on* the analytic curve, at (nearly) equal arc length.

Marker count
------------
Each scene accepts either ``spacing=`` (target marker spacing) or ``n_markers=`` (markers **per
curve**), not both. With ``spacing`` a curve of length :math:`P` gets

.. math:: m = \max\bigl(m_{min},\ \lceil P / \mathrm{spacing} \rceil\bigr),
          \qquad m_{min} = 32\ (\text{closed loops and stripe rims}),

and with neither given the default ``spacing`` is :data:`DEFAULT_SPACING` = 1 (one interface
length unit), so a circle of radius R gets ``max(32, ceil(2 pi R))`` markers. ``n_markers`` may be
as small as 3 (coarse-marker hard cases).

Periodic boundary
-----------------
Coordinates are *unwrapped*: a centre may lie anywhere (also outside ``[0, L)``), and a cluster
whose centre is near an edge simply has markers outside the box — that is how a cluster across
the periodic boundary is written. A shape must fit in the box: its extent along x and along y
must be below ``L`` (otherwise it would overlap its own periodic image).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .front import FrontState

__all__ = [
    "DEFAULT_SPACING",
    "MIN_MARKERS",
    "circle",
    "circles",
    "circle_mode",
    "cluster_with_hole",
    "dumbbell",
    "ellipse",
    "flower",
    "holes_in_precipitate",
    "place_circles",
    "polygons",
    "random_circles",
    "ring_of_clusters",
    "spiral",
    "stripe",
    "two_circles",
]

#: Default target marker spacing (interface length units).
DEFAULT_SPACING = 1.0
#: Fewest markers a scene puts on a curve when the count comes from ``spacing``.
MIN_MARKERS = 32


# ---------------------------------------------------------------------- validation helpers
def _real(name: str, value, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number ({allowed}), got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} = {x!r} is not finite; allowed range: {allowed}")
    return x


def _positive(name: str, value) -> float:
    x = _real(name, value, f"{name} > 0")
    if not x > 0.0:
        raise ValueError(f"{name} = {x!r} is out of range; allowed range: {name} > 0")
    return x


def _nonneg(name: str, value) -> float:
    x = _real(name, value, f"{name} >= 0")
    if not x >= 0.0:
        raise ValueError(f"{name} = {x!r} is out of range; allowed range: {name} >= 0")
    return x


def _int(name: str, value, lo: int, hi: int | None = None) -> int:
    allowed = f"integer {name} >= {lo}" + ("" if hi is None else f" and <= {hi}")
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer ({allowed}), got {type(value).__name__}")
    k = int(value)
    if k < lo or (hi is not None and k > hi):
        raise ValueError(f"{name} = {k!r} is out of range; allowed range: {allowed}")
    return k


def _box(L) -> float:
    return _positive("L", L)


def _center(center, L: float) -> np.ndarray:
    if center is None:
        return np.array([0.5 * L, 0.5 * L])
    c = np.asarray(center, dtype=np.float64)
    if c.shape != (2,):
        raise ValueError(f"center must be a pair (x, y), got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError("center must be finite; allowed: any finite (x, y)")
    return c


def _rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng must be a numpy.random.Generator (e.g. np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    return rng


def _resolution(spacing, n_markers) -> tuple[float | None, int | None]:
    if spacing is not None and n_markers is not None:
        raise ValueError("give either spacing or n_markers, not both")
    if n_markers is not None:
        return None, _int("n_markers", n_markers, 3)
    if spacing is None:
        return DEFAULT_SPACING, None
    return _positive("spacing", spacing), None


def _count(length: float, spacing: float | None, n_markers: int | None) -> int:
    """Markers for a curve of the given length."""
    if n_markers is not None:
        return n_markers
    return max(MIN_MARKERS, int(math.ceil(length / spacing - 1e-9)))


def _fits(name: str, extent_x: float, extent_y: float, L: float) -> None:
    ext = max(extent_x, extent_y)
    if not ext < L:
        raise ValueError(
            f"{name}: the shape's extent {ext!r} (x: {extent_x!r}, y: {extent_y!r}) must be below "
            f"the box side L = {L!r} (a larger shape overlaps its own periodic image)"
        )


# ---------------------------------------------------------------------- curve sampling
def _circle_points(center, radius: float, m: int, phase: float = 0.0, cw: bool = False):
    """``m`` markers exactly on a circle at equal angles, CCW (or CW), shape (m, 2)."""
    theta = phase + 2.0 * math.pi * np.arange(m) / m
    if cw:
        theta = phase - 2.0 * math.pi * np.arange(m) / m
    return np.column_stack((center[0] + radius * np.cos(theta), center[1] + radius * np.sin(theta)))


def _arclength_params(f: Callable, t0: float, t1: float, m: int, n_fine: int | None = None):
    """Parameter values giving ``m`` points at equal arc length of ``f`` on ``[t0, t1)``.

    ``f`` maps a parameter array to points, shape (k, 2). The arc length is computed on a fine
    polyline (relative error O(n_fine^-2)); the returned points are evaluated on the exact curve.
    Returns ``(t, length)``.
    """
    n_fine = max(64 * m, 4096) if n_fine is None else n_fine
    tf = np.linspace(t0, t1, n_fine + 1)
    pf = f(tf)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pf, axis=0).T))])
    length = float(s[-1])
    target = length * np.arange(m) / m
    return np.interp(target, s, tf), length


def _param_curve(f: Callable, t0: float, t1: float, spacing, n_markers) -> np.ndarray:
    _, length = _arclength_params(f, t0, t1, 8, n_fine=4096)
    m = _count(length, spacing, n_markers)
    t, _ = _arclength_params(f, t0, t1, m)
    return f(t)


def _polar(center, rfun: Callable, angle: float = 0.0) -> Callable:
    def f(theta):
        r = rfun(theta)
        return np.column_stack(
            (center[0] + r * np.cos(theta + angle), center[1] + r * np.sin(theta + angle))
        )

    return f


# ---------------------------------------------------------------------- single shapes
def circle(L, radius, center=None, spacing=None, n_markers=None, phase=0.0) -> FrontState:
    r"""One circular cluster (CCW rim).

    Parameters
    ----------
    L : float
        Box side, ``> 0``.
    radius : float
        ``0 < radius < L / 2``.
    center : (float, float), optional
        Any finite point (default the box centre); coordinates are unwrapped, so a centre near
        an edge gives a cluster across the periodic boundary.
    spacing, n_markers : float or int, optional
        Target marker spacing, or the marker count (module docstring).
    phase : float, optional
        Angle of the first marker.

    Returns
    -------
    FrontState
        One curve of ``m`` markers :math:`c + R(\cos\theta_i, \sin\theta_i)`,
        :math:`\theta_i = \mathrm{phase} + 2\pi i/m`. Its area is that of the inscribed polygon,
        :math:`\tfrac{m}{2} R^2 \sin(2\pi/m)`, its perimeter :math:`2 m R \sin(\pi/m)`.
    """
    L = _box(L)
    R = _positive("radius", radius)
    _fits("circle", 2 * R, 2 * R, L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)
    m = _count(2 * math.pi * R, sp, nm)
    return FrontState.from_curves([_circle_points(c, R, m, _real("phase", phase, "any"))], L)


def circles(L, centers, radii, spacing=None, n_markers=None, holes=False) -> FrontState:
    r"""Many circles as polygons (clusters, or holes in a box-filling precipitate).

    Parameters
    ----------
    L : float
        Box side.
    centers : array_like, shape (k, 2)
        Circle centres (any finite values; unwrapped).
    radii : array_like, shape (k,)
        Radii, each ``0 < r < L/2``.
    spacing, n_markers : optional
        Marker resolution (module docstring).
    holes : bool, optional
        If True the circles are holes (CW rims) in a precipitate that fills the rest of the box
        (``background = 1``); default False: clusters (CCW) on empty plate.

    Returns
    -------
    FrontState
        Curve ``i`` is circle ``i`` (ids ``0..k-1``). No overlap check is made here; use
        :func:`place_circles` / :func:`random_circles` for non-overlapping placements.
    """
    L = _box(L)
    ctr = np.asarray(centers, dtype=np.float64)
    rad = np.asarray(radii, dtype=np.float64)
    if ctr.ndim != 2 or ctr.shape[1] != 2:
        raise ValueError(f"centers must have shape (k, 2), got {ctr.shape}")
    if rad.shape != (ctr.shape[0],):
        raise ValueError(
            f"radii must have shape ({ctr.shape[0]},) to match centers, got {rad.shape}"
        )
    if not (np.all(np.isfinite(ctr)) and np.all(np.isfinite(rad))):
        raise ValueError("centers and radii must be finite")
    if rad.size and not (np.all(rad > 0) and np.all(2 * rad < L)):
        raise ValueError(f"radii out of range; allowed range: 0 < r < L/2 = {L / 2!r}")
    sp, nm = _resolution(spacing, n_markers)
    curves = [
        _circle_points(c, r, _count(2 * math.pi * r, sp, nm), cw=bool(holes))
        for c, r in zip(ctr, rad)
    ]
    if not curves:
        return FrontState.empty(L, background=int(bool(holes)))
    return FrontState.from_curves(curves, L, background=int(bool(holes)))


def ellipse(L, a, b, center=None, angle=0.0, spacing=None, n_markers=None) -> FrontState:
    r"""An elliptical cluster with semi-axes ``a`` (rotated by ``angle``) and ``b``.

    Parameters
    ----------
    L : float
        Box side.
    a, b : float
        Semi-axes, ``> 0``; the extents :math:`2\sqrt{a^2\cos^2\alpha + b^2\sin^2\alpha}` (x) and
        :math:`2\sqrt{a^2\sin^2\alpha + b^2\cos^2\alpha}` (y) must be below ``L``.
    center : (float, float), optional
        Default the box centre.
    angle : float, optional
        Angle :math:`\alpha` of the ``a`` axis from the x axis (radians).
    spacing, n_markers : optional
        Marker resolution; markers are at equal arc length, exactly on the ellipse.

    Returns
    -------
    FrontState
        One CCW curve; exact enclosed area :math:`\pi a b` (the polygon's is slightly smaller).
    """
    L = _box(L)
    a = _positive("a", a)
    b = _positive("b", b)
    al = _real("angle", angle, "any")
    ca, sa = math.cos(al), math.sin(al)
    _fits("ellipse", 2 * math.hypot(a * ca, b * sa), 2 * math.hypot(a * sa, b * ca), L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)

    def f(t):
        x, y = a * np.cos(t), b * np.sin(t)
        return np.column_stack((c[0] + ca * x - sa * y, c[1] + sa * x + ca * y))

    return FrontState.from_curves([_param_curve(f, 0.0, 2 * math.pi, sp, nm)], L)


def flower(L, R0, amplitude, k, center=None, phase=0.0, spacing=None, n_markers=None) -> FrontState:
    r"""A star-shaped cluster :math:`r(\theta) = R_0 (1 + a \cos k(\theta - \mathrm{phase}))`.

    Parameters
    ----------
    L : float
        Box side.
    R0 : float
        Mean radius, ``> 0``, with ``2 R0 (1 + amplitude) < L``.
    amplitude : float
        Relative amplitude ``a``, ``0 <= a < 1`` (r stays positive, the curve simple).
    k : int
        Number of petals, ``k >= 1``.
    center, phase, spacing, n_markers : optional
        As in :func:`circle`; markers at equal arc length, exactly on the curve.

    Returns
    -------
    FrontState
        One CCW curve. Exact area :math:`\pi R_0^2 (1 + a^2/2)`.
    """
    L = _box(L)
    R0 = _positive("R0", R0)
    a = _real("amplitude", amplitude, "0 <= amplitude < 1")
    if not 0.0 <= a < 1.0:
        raise ValueError(f"amplitude = {a!r} is out of range; allowed range: 0 <= amplitude < 1")
    k = _int("k", k, 1)
    ph = _real("phase", phase, "any")
    _fits("flower", 2 * R0 * (1 + a), 2 * R0 * (1 + a), L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)
    f = _polar(c, lambda t: R0 * (1.0 + a * np.cos(k * (t - ph))))
    return FrontState.from_curves([_param_curve(f, 0.0, 2 * math.pi, sp, nm)], L)


def circle_mode(
    L, R, k, amplitude, center=None, phase=0.0, spacing=None, n_markers=None
) -> FrontState:
    r"""A circle with one small Fourier mode, :math:`r(\theta) = R + \delta\cos k(\theta - \phi)`.

    The initial condition for the linear-stability checks of :mod:`sharpfront.reference`
    (:func:`~sharpfront.reference.circle_mode_rate`).

    Parameters
    ----------
    L : float
        Box side; ``2 (R + |amplitude|) < L``.
    R : float
        Unperturbed radius, ``> 0``.
    k : int
        Mode number, ``k >= 0`` (0 changes the radius, 1 is a translation at first order).
    amplitude : float
        Absolute amplitude :math:`\delta` (not relative), ``|amplitude| < R``.
    center, phase, spacing, n_markers : optional
        As in :func:`circle`. Markers at equal arc length on the exact curve.

    Returns
    -------
    FrontState
        One CCW curve; exact area :math:`\pi R^2 + \pi\delta^2/2` for ``k >= 1``,
        :math:`\pi (R+\delta)^2` for ``k = 0``.
    """
    L = _box(L)
    R = _positive("R", R)
    k = _int("k", k, 0)
    d = _real("amplitude", amplitude, "|amplitude| < R")
    if not abs(d) < R:
        raise ValueError(
            f"amplitude = {d!r} is out of range; allowed range: |amplitude| < R = {R!r}"
        )
    ph = _real("phase", phase, "any")
    _fits("circle_mode", 2 * (R + abs(d)), 2 * (R + abs(d)), L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)
    f = _polar(c, lambda t: R + d * np.cos(k * (t - ph)))
    return FrontState.from_curves([_param_curve(f, 0.0, 2 * math.pi, sp, nm)], L)


def cluster_with_hole(
    L, R_outer, r_hole, offset=(0.0, 0.0), center=None, spacing=None, n_markers=None
) -> FrontState:
    r"""A circular cluster with a circular hole (concentric or off-centre).

    Parameters
    ----------
    L : float
        Box side; ``2 R_outer < L``.
    R_outer : float
        Radius of the cluster's outer rim, ``> 0``.
    r_hole : float
        Radius of the hole, ``> 0``.
    offset : (float, float), optional
        Hole centre relative to the cluster centre; need ``|offset| + r_hole < R_outer``.
    center : (float, float), optional
        Cluster centre (default the box centre).
    spacing, n_markers : optional
        Marker resolution (each rim at least :data:`MIN_MARKERS` with ``spacing``).

    Returns
    -------
    FrontState
        Curve 0 the outer rim (CCW), curve 1 the hole rim (CW); precipitate area (of the
        inscribed polygons) close to :math:`\pi (R^2 - r^2)`.
    """
    L = _box(L)
    R = _positive("R_outer", R_outer)
    r = _positive("r_hole", r_hole)
    off = np.asarray(offset, dtype=np.float64)
    if off.shape != (2,) or not np.all(np.isfinite(off)):
        raise ValueError("offset must be a finite pair (dx, dy)")
    if not math.hypot(*off) + r < R:
        raise ValueError(
            f"the hole must lie inside the cluster: need |offset| + r_hole < R_outer, got "
            f"|offset| = {math.hypot(*off)!r}, r_hole = {r!r}, R_outer = {R!r}"
        )
    _fits("cluster_with_hole", 2 * R, 2 * R, L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)
    outer = _circle_points(c, R, _count(2 * math.pi * R, sp, nm))
    inner = _circle_points(c + off, r, _count(2 * math.pi * r, sp, nm), cw=True)
    return FrontState.from_curves([outer, inner], L)


def stripe(
    L,
    width,
    amplitude=0.0,
    q=1,
    direction="x",
    center=None,
    amplitude_lower=None,
    phase=0.0,
    spacing=None,
    n_markers=None,
) -> FrontState:
    r"""A band of precipitate that wraps round the box, with sinusoidally modulated rims.

    For ``direction="x"`` the band runs along x; its rims are

    .. math:: y_\pm(x) = y_0 \pm w/2 + a_\pm \cos(2\pi q x / L + \phi),

    with :math:`a_+` = ``amplitude`` and :math:`a_-` = ``amplitude_lower`` (default equal to
    ``amplitude``: a sinuous mode of unchanged width; pass ``-amplitude`` for a varicose mode,
    ``0`` to perturb the upper rim only). ``direction="y"``: the band runs along y with rims
    :math:`x_\pm(y) = x_0 \pm w/2 + a_\pm\cos(2\pi q y/L + \phi)`.

    Parameters
    ----------
    L : float
        Box side.
    width : float
        Band width ``w``, ``0 < w < L``.
    amplitude, amplitude_lower : float, optional
        Rim modulation amplitudes; need ``|a_+ - a_-| < min(w, L - w)`` so that the rims do not
        touch (inside the band or across the periodic boundary).
    q : int, optional
        Number of wavelengths along the box, ``q >= 0`` (wavenumber :math:`2\pi q/L`).
    direction : {"x", "y"}
        Direction along which the band runs.
    center : float, optional
        Mid-line position :math:`y_0` (or :math:`x_0`), default ``L/2``.
    phase : float, optional
        Phase :math:`\phi`.
    spacing, n_markers : optional
        Markers per rim. Markers are equispaced in the along-coordinate (so the sampled
        modulation has exactly one Fourier mode); with ``spacing`` the count makes the longest
        segment, at the steepest slope :math:`|a| 2\pi q/L`, at most ``spacing``.

    Returns
    -------
    FrontState
        Two wrapping curves. ``direction="x"``: curve 0 the lower rim, running +x, winding
        ``(1, 0)``; curve 1 the upper rim, running −x, winding ``(-1, 0)``. ``direction="y"``:
        curve 0 the right rim (+y, winding ``(0, 1)``), curve 1 the left rim (−y, ``(0, -1)``).
        Precipitate area :math:`w L` to round-off (the trapezoidal sum of a cosine over equispaced
        nodes vanishes when the marker count is not a multiple of ``q``).
    """
    L = _box(L)
    w = _positive("width", width)
    if not w < L:
        raise ValueError(f"width = {w!r} is out of range; allowed range: 0 < width < L = {L!r}")
    a_up = _real("amplitude", amplitude, "any")
    a_lo = a_up if amplitude_lower is None else _real("amplitude_lower", amplitude_lower, "any")
    if not abs(a_up - a_lo) < min(w, L - w):
        raise ValueError(
            f"rims would touch: need |amplitude - amplitude_lower| < min(width, L - width) = "
            f"{min(w, L - w)!r}, got {abs(a_up - a_lo)!r}"
        )
    q = _int("q", q, 0)
    if direction not in ("x", "y"):
        raise ValueError(f"direction = {direction!r}; allowed values: 'x' or 'y'")
    y0 = 0.5 * L if center is None else _real("center", center, "any finite")
    ph = _real("phase", phase, "any")
    sp, nm = _resolution(spacing, n_markers)
    kq = 2.0 * math.pi * q / L

    def rim(offset_, amp, sign):
        # parameter s runs from 0 to L; the rim runs along +axis (sign = 1) or -axis (sign = -1)
        def f(s):
            u = sign * s
            v = y0 + offset_ + amp * np.cos(kq * u + ph)
            return np.column_stack((u, v) if direction == "x" else (v, u))

        # equispaced in the along-coordinate (exact discrete Fourier content, exact area); the
        # count makes the longest segment, at the steepest slope, at most `spacing`
        m = nm if nm is not None else _count(L * math.hypot(1.0, amp * kq), sp, None)
        p = f(L * np.arange(m) / m)
        if sign < 0:  # start inside the box (cosmetic)
            p[:, 0 if direction == "x" else 1] += L
        return p

    if direction == "x":
        curves = [rim(-0.5 * w, a_lo, 1.0), rim(0.5 * w, a_up, -1.0)]
        winding = np.array([[1, 0], [-1, 0]], np.int64)
    else:
        curves = [rim(0.5 * w, a_up, 1.0), rim(-0.5 * w, a_lo, -1.0)]
        winding = np.array([[0, 1], [0, -1]], np.int64)
    return FrontState.from_curves(curves, L, winding=winding)


def dumbbell(
    L, R, neck_width, separation, center=None, angle=0.0, spacing=None, n_markers=None
) -> FrontState:
    r"""Two discs of radius ``R`` joined by a straight neck (a pinch-off test).

    The outline is the boundary of the union of the discs centred at
    :math:`c \pm \tfrac{s}{2} e_\alpha` and the rectangle of width ``neck_width`` between them:
    two circular arcs and two straight segments, with concave corners where they meet.

    Parameters
    ----------
    L : float
        Box side; the extents of the shape must be below ``L``.
    R : float
        Disc radius, ``> 0``.
    neck_width : float
        ``0 < neck_width < 2 R``.
    separation : float
        Distance ``s`` of the disc centres; the neck has length
        :math:`s - 2\sqrt{R^2 - w^2/4} > 0`.
    center, angle : optional
        Centre of the shape and direction of its axis (radians).
    spacing, n_markers : optional
        With ``n_markers`` the total count (at least 8) is shared by length.

    Returns
    -------
    FrontState
        One CCW curve; exact area of the outline
        :math:`2\pi R^2 + s w - 2\left(\tfrac{w}{2}\sqrt{R^2 - w^2/4} + R^2\alpha\right)`,
        :math:`\sin\alpha = w/2R` (the polygon's is slightly smaller).
    """
    L = _box(L)
    R = _positive("R", R)
    w = _positive("neck_width", neck_width)
    if not w < 2 * R:
        raise ValueError(f"neck_width = {w!r} is out of range; allowed range: 0 < neck_width < 2 R")
    s = _positive("separation", separation)
    half = math.sqrt(R * R - 0.25 * w * w)
    neck = s - 2 * half
    if not neck > 0:
        raise ValueError(
            f"separation = {s!r} is out of range; allowed range: separation > "
            f"2 sqrt(R^2 - neck_width^2/4) = {2 * half!r} (the neck must have positive length)"
        )
    al = _real("angle", angle, "any")
    ca, sa = math.cos(al), math.sin(al)
    span_x = abs(ca) * (s + 2 * R) + abs(sa) * 2 * R
    span_y = abs(sa) * (s + 2 * R) + abs(ca) * 2 * R
    _fits("dumbbell", span_x, span_y, L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)
    alpha = math.asin(w / (2 * R))
    arc = (2 * math.pi - 2 * alpha) * R
    perim = 2 * arc + 2 * neck
    if nm is not None:
        if nm < 8:
            raise ValueError(f"n_markers = {nm!r} is out of range; allowed range: n_markers >= 8")
        m = nm
    else:
        m = max(2 * MIN_MARKERS, int(math.ceil(perim / sp - 1e-9)))
    lengths = [arc, neck, arc, neck]
    counts = [max(2, int(round(m * ell / perim))) for ell in lengths]
    counts[0] += m - sum(counts)
    xr, xl = 0.5 * s, -0.5 * s
    pieces = []
    # right disc: from angle alpha - pi to pi - alpha (CCW)
    th = (alpha - math.pi) + (2 * math.pi - 2 * alpha) * np.arange(counts[0]) / counts[0]
    pieces.append(np.column_stack((xr + R * np.cos(th), R * np.sin(th))))
    # top of neck, from the right disc to the left disc
    x0, x1 = xr - half, xl + half
    u = np.arange(counts[1]) / counts[1]
    pieces.append(np.column_stack((x0 + (x1 - x0) * u, np.full(counts[1], 0.5 * w))))
    # left disc: from alpha to 2 pi - alpha (CCW)
    th = alpha + (2 * math.pi - 2 * alpha) * np.arange(counts[2]) / counts[2]
    pieces.append(np.column_stack((xl + R * np.cos(th), R * np.sin(th))))
    # bottom of neck, left to right
    u = np.arange(counts[3]) / counts[3]
    pieces.append(np.column_stack((x1 + (x0 - x1) * u, np.full(counts[3], -0.5 * w))))
    p = np.concatenate(pieces)
    rot = np.array([[ca, -sa], [sa, ca]])
    p = p @ rot.T + c
    return FrontState.from_curves([p], L)


def two_circles(
    L, R1, R2, gap, center=None, angle=0.0, spacing=None, n_markers=None, allow_overlap=False
) -> FrontState:
    r"""Two circular clusters with the given gap between their rims (Ostwald pair, merger).

    Parameters
    ----------
    L : float
        Box side; the pair's span :math:`2R_1 + 2R_2 + \mathrm{gap}` must be below ``L`` (so the
        gap across the periodic boundary is larger than ``gap``).
    R1, R2 : float
        Radii, ``> 0``.
    gap : float
        Distance between the rims; centres are ``R1 + R2 + gap`` apart. ``gap >= 0`` (0: the
        circles touch, and so do the polygons, which share the contact point as a vertex
        when, as with the default phases, a vertex of each lies there); with ``allow_overlap=True``
        also ``gap > -2 min(R1, R2)`` (overlapping discs — *not* a valid front, for tests of
        the topology's initial merge).
    center, angle : optional
        Midpoint of the two centres (default box centre) and direction from circle 0 to 1.
    spacing, n_markers : optional
        Marker resolution.

    Returns
    -------
    FrontState
        Curves 0 (radius ``R1``) and 1 (radius ``R2``), both CCW.
    """
    L = _box(L)
    R1 = _positive("R1", R1)
    R2 = _positive("R2", R2)
    g = _real("gap", gap, "gap >= 0")
    lo = -2 * min(R1, R2) if allow_overlap else 0.0
    if not (g > lo if allow_overlap else g >= 0.0):
        allowed = f"gap > {lo!r} (allow_overlap=True)" if allow_overlap else "gap >= 0"
        raise ValueError(f"gap = {g!r} is out of range; allowed range: {allowed}")
    span = 2 * R1 + 2 * R2 + g
    if not span < L:
        raise ValueError(f"two_circles: span 2 R1 + 2 R2 + gap = {span!r} must be below L = {L!r}")
    al = _real("angle", angle, "any")
    c = _center(center, L)
    e = np.array([math.cos(al), math.sin(al)])
    d = R1 + R2 + g
    return circles(
        L, [c - 0.5 * d * e, c + 0.5 * d * e], [R1, R2], spacing=spacing, n_markers=n_markers
    )


def ring_of_clusters(
    L, n, R, ring_radius=None, gap=None, center=None, spacing=None, n_markers=None
) -> FrontState:
    r"""``n`` equal clusters of radius ``R`` with centres on a ring.

    Give either ``ring_radius`` :math:`\rho` or the ``gap`` between neighbouring rims; they are
    related by :math:`2\rho\sin(\pi/n) = 2R + \mathrm{gap}`.

    Parameters
    ----------
    L : float
        Box side; need :math:`2(\rho + R) < L`.
    n : int
        Number of clusters, ``n >= 2``.
    R : float
        Cluster radius, ``> 0``.
    ring_radius, gap : float, optional
        Exactly one of them; the resulting gap must be ``> 0``.
    center : optional
        Ring centre (default box centre).
    spacing, n_markers : optional
        Marker resolution.

    Returns
    -------
    FrontState
        ``n`` CCW circles, curve ``i`` at angle :math:`2\pi i/n`.
    """
    L = _box(L)
    n = _int("n", n, 2)
    R = _positive("R", R)
    if (ring_radius is None) == (gap is None):
        raise ValueError("give exactly one of ring_radius or gap")
    s = math.sin(math.pi / n)
    if ring_radius is None:
        g = _positive("gap", gap)
        rho = (2 * R + g) / (2 * s)
    else:
        rho = _positive("ring_radius", ring_radius)
        g = 2 * rho * s - 2 * R
        if not g > 0:
            raise ValueError(
                f"ring_radius = {rho!r} is too small: neighbouring clusters overlap; allowed "
                f"range: ring_radius > R / sin(pi/n) = {R / s!r}"
            )
    if not 2 * (rho + R) < L:
        raise ValueError(
            f"ring_of_clusters: extent 2 (ring_radius + R) = {2 * (rho + R)!r} must be below "
            f"L = {L!r}"
        )
    c = _center(center, L)
    th = 2 * math.pi * np.arange(n) / n
    ctr = c + rho * np.column_stack((np.cos(th), np.sin(th)))
    return circles(L, ctr, np.full(n, R), spacing=spacing, n_markers=n_markers)


def spiral(
    L,
    turns,
    width,
    pitch,
    inner_radius=None,
    center=None,
    angle=0.0,
    spacing=None,
    n_markers=None,
) -> FrontState:
    r"""A thick Archimedean spiral arm with round ends (a highly non-convex cluster).

    The centre line is :math:`c(\theta) = (r_0 + b\theta)(\cos\theta, \sin\theta)`,
    :math:`\theta\in[0, 2\pi\,\mathrm{turns}]`, :math:`b = \mathrm{pitch}/2\pi`; the cluster is the
    set of points within ``width/2`` of it (a tube with two half-disc caps).

    Parameters
    ----------
    L : float
        Box side; the extent :math:`2(r_0 + 2\pi b\,\mathrm{turns} + w/2)` must be below ``L``.
    turns : float
        Number of turns, ``> 0``.
    width : float
        Arm width ``w``, ``> 0``.
    pitch : float
        Distance between successive arms' centre lines, ``> width`` (the gap between arms is
        ``pitch - width``).
    inner_radius : float, optional
        :math:`r_0`, default ``width``. The centre line's radius of curvature must exceed
        ``w/2`` everywhere (checked), so the tube does not fold.
    center, angle : optional
        Spiral centre (default box centre) and rotation.
    spacing, n_markers : optional
        Marker resolution (with ``n_markers`` the total, at least 16).

    Returns
    -------
    FrontState
        One CCW curve. Exact area :math:`w\,\ell + \pi w^2/4`, :math:`\ell` the centre-line
        length (Steiner's tube formula: the tube area is exactly :math:`w\ell` when the
        curvature radius exceeds :math:`w/2`).
    """
    L = _box(L)
    turns = _positive("turns", turns)
    w = _positive("width", width)
    pitch = _positive("pitch", pitch)
    if not pitch > w:
        raise ValueError(
            f"pitch = {pitch!r} is out of range; allowed range: pitch > width = {w!r} "
            "(arms would touch)"
        )
    r0 = w if inner_radius is None else _nonneg("inner_radius", inner_radius)
    al = _real("angle", angle, "any")
    b = pitch / (2 * math.pi)
    th1 = 2 * math.pi * turns
    h = 0.5 * w
    _fits("spiral", 2 * (r0 + b * th1 + h), 2 * (r0 + b * th1 + h), L)
    c = _center(center, L)
    sp, nm = _resolution(spacing, n_markers)
    # curvature radius of the Archimedean centre line, (r^2 + b^2)^(3/2) / (r^2 + 2 b^2)
    rr = r0 + b * np.linspace(0.0, th1, 2001)
    rho = (rr * rr + b * b) ** 1.5 / (rr * rr + 2 * b * b)
    if not rho.min() > h:
        raise ValueError(
            f"inner_radius = {r0!r} is too small: the centre line's radius of curvature "
            f"{rho.min()!r} must exceed width/2 = {h!r}; increase inner_radius or pitch"
        )

    def centre(t):
        r = r0 + b * t
        return np.column_stack((r * np.cos(t + al), r * np.sin(t + al)))

    def normal(t):  # left unit normal of the centre line
        r = r0 + b * t
        dx = b * np.cos(t + al) - r * np.sin(t + al)
        dy = b * np.sin(t + al) + r * np.cos(t + al)
        n = np.hypot(dx, dy)
        return np.column_stack((-dy / n, dx / n))

    n1 = normal(np.array([th1]))[0]
    n0 = normal(np.array([0.0]))[0]
    e1 = centre(np.array([th1]))[0]
    e0 = centre(np.array([0.0]))[0]
    phi_end = math.atan2(-n1[1], -n1[0])  # cap at the outer end: from -N through T to +N
    phi_start = math.atan2(n0[1], n0[0])  # cap at the inner end: from +N through -T to -N
    pieces = [
        (lambda t: centre(t) - h * normal(t), 0.0, th1),
        (lambda t: e1 + h * np.column_stack((np.cos(t), np.sin(t))), phi_end, phi_end + math.pi),
        (lambda t: centre(th1 - t) + h * normal(th1 - t), 0.0, th1),
        (
            lambda t: e0 + h * np.column_stack((np.cos(t), np.sin(t))),
            phi_start,
            phi_start + math.pi,
        ),
    ]
    lengths = [_arclength_params(f, t0, t1, 8, n_fine=8192)[1] for f, t0, t1 in pieces]
    total = sum(lengths)
    if nm is not None:
        if nm < 16:
            raise ValueError(f"n_markers = {nm!r} is out of range; allowed range: n_markers >= 16")
        m = nm
    else:
        m = max(2 * MIN_MARKERS, int(math.ceil(total / sp - 1e-9)))
    counts = [max(3, int(round(m * ell / total))) for ell in lengths]
    counts[0] += m - sum(counts)
    out = []
    for (f, t0, t1), k in zip(pieces, counts):
        t, _ = _arclength_params(f, t0, t1, k)
        out.append(f(t))
    p = np.concatenate(out) + c
    return FrontState.from_curves([p], L)


# ---------------------------------------------------------------------- random placements
def place_circles(L, radii, rng, min_gap=0.0, max_tries=100_000) -> np.ndarray:
    r"""Non-overlapping random centres for circles of the given radii on the torus.

    Random sequential addition: circles are placed one by one, **largest first**, each at the
    first uniformly drawn candidate position whose periodic (minimum-image) distance to every
    placed circle :math:`j` is at least :math:`r_i + r_j + \mathrm{min\_gap}`.

    Parameters
    ----------
    L : float
        Box side.
    radii : array_like, shape (k,)
        Radii, each ``0 < r < L/2``.
    rng : numpy.random.Generator
        Source of the candidate positions (same seed, same result).
    min_gap : float, optional
        Smallest rim-to-rim distance, ``>= 0``.
    max_tries : int, optional
        Candidates tried for one circle before giving up (ValueError).

    Returns
    -------
    centers : ndarray, shape (k, 2)
        Centres in ``[0, L)``, in the order of ``radii``.
    """
    L = _box(L)
    rng = _rng(rng)
    g = _nonneg("min_gap", min_gap)
    max_tries = _int("max_tries", max_tries, 1)
    rad = np.asarray(radii, dtype=np.float64)
    if rad.ndim != 1:
        raise ValueError(f"radii must be 1-D, got shape {rad.shape}")
    if not np.all(np.isfinite(rad)) or (rad.size and not (np.all(rad > 0) and np.all(2 * rad < L))):
        raise ValueError(f"radii out of range; allowed range: 0 < r < L/2 = {L / 2!r}")
    n = rad.size
    order = np.argsort(-rad, kind="stable")
    rs = np.ascontiguousarray(rad[order])
    centers = np.empty((n, 2))
    if n == 0:
        return centers
    from ._scenes_kernels import place_rsa

    i, tries, grid = 0, 0, None
    batch = max(1024, 2 * n)
    while True:
        cand = rng.uniform(0.0, L, size=(batch, 2))
        i, tries, status, grid = place_rsa(L, rs, cand, g, max_tries, i, tries, centers, grid)
        if status == 0:
            break
        if status == 2:
            raise ValueError(
                f"could not place circle {i + 1} of {n} (radius {rs[i]!r}) after {max_tries} "
                f"tries: the packing is too dense; lower the area fraction, min_gap or radii"
            )
    out = np.empty_like(centers)
    out[order] = centers
    return out


def random_circles(
    L,
    area_fraction=None,
    radii=None,
    radius_sampler=None,
    rng=None,
    min_gap=0.0,
    as_polygons=True,
    spacing=None,
    n_markers=None,
    max_tries=100_000,
    overlap=False,
):
    r"""Random non-overlapping circular clusters on the torus.

    Parameters
    ----------
    L : float
        Box side.
    area_fraction : float, optional
        Target covered fraction :math:`\phi = \sum\pi r_i^2/L^2`, ``0 < phi <= 0.5`` (random
        sequential addition jams near 0.55 for equal discs). With ``radius_sampler`` it is
        required; with ``radii`` it is optional and, if given, rescales the radii to match it.
    radii : array_like, shape (k,), optional
        The radii (one of ``radii`` / ``radius_sampler``).
    radius_sampler : callable, optional
        ``radius_sampler(rng, n) -> ndarray (n,)`` of positive radii. Radii are drawn in
        batches until :math:`\sum\pi r^2 \ge \phi L^2` (the first ``k`` that reach it are kept),
        then all are scaled by the factor :math:`\le 1` that makes the area exactly
        :math:`\phi L^2`.
    rng : numpy.random.Generator
        Required.
    min_gap : float, optional
        Smallest rim-to-rim distance, ``>= 0``.
    as_polygons : bool, optional
        True (default): return a :class:`FrontState` (one CCW polygon per circle, unwrapped
        coordinates; circles across the box edge have markers outside ``[0, L)``). False:
        return ``(centers, radii)`` for :class:`~sharpfront.ensemble.CircleEnsemble`.
    spacing, n_markers : optional
        Polygon resolution.
    max_tries : int, optional
        See :func:`place_circles`.
    overlap : bool, optional
        If True, centres are independent and uniform (circles may touch and overlap; as
        polygons this is *not* a valid front — meant for the topology's initial-merge tests and
        for the circle ensemble with coalescence). ``min_gap`` must then be 0.

    Returns
    -------
    FrontState or (ndarray (k, 2), ndarray (k,))
    """
    L = _box(L)
    rng = _rng(rng)
    if (radii is None) == (radius_sampler is None):
        raise ValueError("give exactly one of radii or radius_sampler")
    phi = None
    if area_fraction is not None:
        phi = _real("area_fraction", area_fraction, "0 < area_fraction <= 0.5")
        if not 0.0 < phi <= 0.5:
            raise ValueError(
                f"area_fraction = {phi!r} is out of range; allowed range: 0 < area_fraction <= 0.5"
            )
    target = None if phi is None else phi * L * L
    if radii is not None:
        rad = np.asarray(radii, dtype=np.float64).copy()
        if rad.ndim != 1 or rad.size == 0:
            raise ValueError(f"radii must be a non-empty 1-D array, got shape {rad.shape}")
        if not (np.all(np.isfinite(rad)) and np.all(rad > 0)):
            raise ValueError("radii out of range; allowed range: finite r > 0")
        if target is not None:
            rad *= math.sqrt(target / float(np.sum(math.pi * rad * rad)))
        elif float(np.sum(math.pi * rad * rad)) > 0.5 * L * L:
            raise ValueError("radii cover more than half the box; allowed: sum(pi r^2) <= L^2/2")
    else:
        if not callable(radius_sampler):
            raise TypeError("radius_sampler must be callable as radius_sampler(rng, n)")
        if target is None:
            raise ValueError("area_fraction is required with radius_sampler")
        drawn, total = [], 0.0
        while total < target:
            r = np.asarray(radius_sampler(rng, 256), dtype=np.float64).reshape(-1)
            if r.size == 0 or not (np.all(np.isfinite(r)) and np.all(r > 0)):
                raise ValueError("radius_sampler must return finite positive radii")
            a = np.cumsum(math.pi * r * r) + total
            kk = int(np.searchsorted(a, target))
            if kk < r.size:
                drawn.append(r[: kk + 1])
                total = float(a[kk])
                break
            drawn.append(r)
            total = float(a[-1])
        rad = np.concatenate(drawn)
        rad *= math.sqrt(target / float(np.sum(math.pi * rad * rad)))
    if not np.all(2 * rad < L):
        raise ValueError(f"a radius {rad.max()!r} is too large; allowed range: r < L/2 = {L / 2!r}")
    if overlap:
        if _nonneg("min_gap", min_gap) != 0.0:
            raise ValueError("min_gap must be 0 with overlap=True")
        centers = rng.uniform(0.0, L, size=(rad.size, 2))
    else:
        centers = place_circles(L, rad, rng, min_gap=min_gap, max_tries=max_tries)
    if not as_polygons:
        return centers, rad
    return circles(L, centers, rad, spacing=spacing, n_markers=n_markers)


def holes_in_precipitate(
    L,
    n_holes,
    radius_range,
    rng,
    min_gap=0.0,
    spacing=None,
    n_markers=None,
    max_tries=100_000,
) -> FrontState:
    r"""A precipitate filling the box, with random circular holes (the paper's up-quench start).

    Parameters
    ----------
    L : float
        Box side.
    n_holes : int
        Number of holes, ``>= 1``.
    radius_range : (float, float)
        ``(r_lo, r_hi)`` with ``0 < r_lo <= r_hi < L/2``; radii are uniform in it.
    rng : numpy.random.Generator
        Source of radii and positions.
    min_gap : float, optional
        Smallest rim-to-rim distance between holes, ``>= 0``.
    spacing, n_markers, max_tries : optional
        As in :func:`random_circles`.

    Returns
    -------
    FrontState
        ``background = 1``, one CW circle per hole; precipitate area
        :math:`L^2 - \sum(\text{hole polygon areas})`.
    """
    L = _box(L)
    rng = _rng(rng)
    n = _int("n_holes", n_holes, 1)
    try:
        lo, hi = (float(v) for v in radius_range)
    except (TypeError, ValueError) as exc:
        raise TypeError("radius_range must be a pair (r_lo, r_hi)") from exc
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi < L / 2):
        raise ValueError(
            f"radius_range = ({lo!r}, {hi!r}) is out of range; allowed range: "
            f"0 < r_lo <= r_hi < L/2 = {L / 2!r}"
        )
    rad = rng.uniform(lo, hi, size=n)
    centers = place_circles(L, rad, rng, min_gap=min_gap, max_tries=max_tries)
    return circles(L, centers, rad, spacing=spacing, n_markers=n_markers, holes=True)


# ---------------------------------------------------------------------- user polygons
def polygons(arrays: Sequence, L, background=0, fix_orientation=True, ids=None) -> FrontState:
    r"""Closed loops given by the user, validated and oriented.

    Parameters
    ----------
    arrays : sequence of array_like, each shape (m_c, 2)
        Vertices of each closed loop (a repeated closing vertex is dropped). Coordinates are
        unwrapped; any finite values.
    L : float
        Box side; each loop's extent in x and y must be below ``L``.
    background : {0, 1}
        Phase outside every loop: 0 empty plate, 1 precipitate.
    fix_orientation : bool, optional
        True (default): orient each loop by its nesting depth ``d`` on the torus (the number of
        other loops enclosing it): precipitate-enclosing rims (``d + background`` even) CCW,
        hole rims CW. False: a loop with the wrong orientation is rejected.
    ids : array_like of int, optional
        Curve ids (default ``0..n-1``).

    Returns
    -------
    FrontState

    Raises
    ------
    ValueError
        Fewer than 3 distinct vertices, non-finite values, a self-intersecting loop, two loops
        that touch or cross (also across the periodic boundary), a loop larger than the box, or
        (with ``fix_orientation=False``) a wrong orientation.
    """
    import shapely
    from shapely.geometry import LinearRing, Polygon

    L = _box(L)
    if background not in (0, 1) or isinstance(background, bool):
        raise ValueError(f"background = {background!r}; allowed values: 0 or 1")
    loops = []
    for i, a in enumerate(arrays):
        p = np.asarray(a, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ValueError(f"polygon {i} must have shape (m, 2), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"polygon {i} has non-finite vertices")
        if p.shape[0] >= 2 and np.array_equal(p[0], p[-1]):
            p = p[:-1]
        if p.shape[0] < 3:
            raise ValueError(f"polygon {i} has {p.shape[0]} vertices; allowed: at least 3")
        if np.any(np.all(p == np.roll(p, -1, axis=0), axis=1)):
            raise ValueError(f"polygon {i} has repeated consecutive vertices")
        ext = p.max(axis=0) - p.min(axis=0)
        _fits(f"polygon {i}", float(ext[0]), float(ext[1]), L)
        ring = LinearRing(p)
        if not ring.is_simple:
            raise ValueError(f"polygon {i} is not simple (its edges intersect)")
        poly = Polygon(p)
        if not poly.is_valid or poly.area <= 0:
            raise ValueError(f"polygon {i} is degenerate (zero area or invalid)")
        loops.append(p)
    n = len(loops)
    if n == 0:
        return FrontState.empty(L, background=background)
    shifts = [(sx * L, sy * L) for sx in (-1, 0, 1) for sy in (-1, 0, 1)]
    geoms, owner = [], []
    for i, p in enumerate(loops):
        for s in shifts:
            geoms.append(Polygon(p + np.asarray(s)))
            owner.append(i)
    owner = np.asarray(owner)
    tree = shapely.STRtree(geoms)
    base = [Polygon(p) for p in loops]
    rings = [g.exterior for g in geoms]
    depth = np.zeros(n, np.int64)
    for i in range(n):
        for k in tree.query(base[i]):
            j = int(owner[k])
            if j == i:
                continue
            if base[i].exterior.intersects(rings[k]):
                raise ValueError(
                    f"polygons {i} and {j} touch or cross (possibly across the box edge)"
                )
            if geoms[k].contains(base[i]):
                depth[i] += 1
    curves = []
    for i, p in enumerate(loops):
        ccw = Polygon(p).exterior.is_ccw
        want_ccw = (depth[i] + background) % 2 == 0
        if ccw != want_ccw:
            if not fix_orientation:
                kind = "a precipitate rim (CCW)" if want_ccw else "a hole rim (CW)"
                raise ValueError(
                    f"polygon {i} has the wrong orientation: at nesting depth {int(depth[i])} with "
                    f"background = {background} it is {kind}; pass fix_orientation=True to fix"
                )
            p = p[::-1].copy()
        curves.append(p)
    return FrontState.from_curves(curves, L, ids=ids, background=background)
