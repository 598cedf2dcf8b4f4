r"""Circles and polygons side by side: per-cluster model switching (issue #10).

A :class:`~sharpfront.simulation.Simulation` holds polygon curves and *signed circles* coupled
through the one gas density :math:`n_g`. This module decides, between compiled chunks, which
clusters are modelled by which:

* **Demotion** (polygon -> circle): a closed loop whose *shape error*

  .. math:: e = \frac{|P \,\triangle\, D|}{|P|} = \frac{2\,(|P| - |P\cap D|)}{|P|},

  with :math:`D` the disc of the same area centred at the loop's centroid, is at most
  ``tolerance``, that holds no other interface inside it, and whose boundary gap to every other
  interface is at least ``hysteresis * margin``, becomes the circle :math:`D` (same id, same
  area to round-off, same centroid). :math:`|P\cap D|` is computed exactly (edge-by-edge signed
  triangle/disc intersections, O(markers)).
* **Promotion** (circle -> polygon): a circle whose boundary gap to any other interface
  (circle or polygon segment, minimum image on the torus) is below ``margin`` becomes a regular
  polygon at the target marker spacing whose area equals :math:`\pi r^2` exactly (the
  inscribed-polygon deficit is removed by scaling the circumradius; its centroid is the centre).
  Checks are scheduled so that no interface moves more than ``safety * margin`` between two
  checks (speeds: :math:`(\pm f - 1/r)_+` for growing circles, :math:`|f - K_j|` at markers),
  hence a gap that is ``>= margin`` at a check stays ``>= (1 - 2\,\mathrm{safety})\,margin``
  until the next: circles never overlap each other or a polygon, and a promoted polygon meets
  its neighbour through the ordinary topology hook.

Every switch is logged (``"promote"`` / ``"demote"``, cluster id, centre,
``info="shape_error=... gap=..."``). Both closures hold across every switch, since a switch
keeps the precipitate area to round-off.

Models (``Simulation(..., model=...)``): ``"polygons"`` (no switching: the behaviour of a
Simulation without this module; use :func:`promote_circles` to turn given circles into polygons), ``"circles"`` (every closed loop is demoted at the start
whatever its shape; nothing is ever promoted — no coalescence), ``"auto"`` (a
:class:`ModelSwitcher` runs as the first tracker). See docs/hybrid.md for the measured
tolerance trade-off.
"""

from __future__ import annotations

import math

import numpy as np

from .front import FrontState
from .trackers import Interrupts, Tracker

__all__ = [
    "MODELS",
    "ModelSwitcher",
    "boundary_gaps",
    "circle_polygon",
    "closing_speeds",
    "demote_curves",
    "promote_circles",
    "resolve_model",
    "shape_errors",
    "shape_floor",
]

#: The allowed values of ``model``.
MODELS = ("polygons", "circles", "auto")


def _real(name, value, allowed):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number ({allowed}), got {type(value).__name__}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} = {value!r} is not finite; allowed range: {allowed}")
    return x


def _positive(name, value):
    x = _real(name, value, f"{name} > 0")
    if not x > 0:
        raise ValueError(f"{name} = {value!r} is out of range; allowed range: {name} > 0")
    return x


# ---------------------------------------------------------------------------- geometry
def shape_errors(front: FrontState) -> dict[str, np.ndarray]:
    r"""Shape error of every closed loop against its equal-area disc at the centroid.

    Parameters
    ----------
    front : FrontState

    Returns
    -------
    dict with
        ``error`` (n,): :math:`e = |P \triangle D|/|P| = 2(|P| - |P\cap D|)/|P|` (``inf`` for
        wrapping curves); ``area`` (n,): signed loop areas; ``centroid`` (n, 2): area centroids
        (unwrapped coordinates); ``radius`` (n,): :math:`\sqrt{|a|/\pi}`; ``intersection`` (n,):
        :math:`|P\cap D|`.

    Notes
    -----
    :math:`|P \cap D| = \sum_i |T_i \cap D|_\pm`, the signed areas of the triangles
    (centre, :math:`p_i`, :math:`p_{i+1}`) cut by the disc, each in closed form (a polygonal part
    :math:`\tfrac12\, a\times b` for sub-segments inside the disc, a sector
    :math:`\tfrac12 r^2 \Delta\theta` outside). Exact up to round-off for any simple polygon.
    For the equal-area regular m-gon, :math:`e = 4\pi^2/(9\sqrt3\, m^2) + O(m^{-4})`
    (docs/hybrid.md).
    """
    from ._hybrid_kernels import _shape_errors

    if not isinstance(front, FrontState):
        raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
    n = front.n_curves
    area = np.empty(n)
    cen = np.empty((n, 2))
    rad = np.empty(n)
    inter = np.empty(n)
    err = np.empty(n)
    shift = np.ascontiguousarray(front.L * front.winding.astype(np.float64))
    _shape_errors(front.points, front.offsets, shift, area, cen, rad, inter, err)
    return {"error": err, "area": area, "centroid": cen, "radius": rad, "intersection": inter}


def _shape_errors_of(points, offsets, shift=None) -> dict[str, np.ndarray]:
    """:func:`shape_errors` of the curves ``offsets`` (n + 1,) of ``points`` (M, 2) (closed
    loops unless ``shift`` (n, 2) says otherwise), without a :class:`FrontState`."""
    from ._hybrid_kernels import _shape_errors

    n = offsets.size - 1
    area, rad, inter, err = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    cen = np.empty((n, 2))
    sh = np.zeros((n, 2)) if shift is None else shift
    _shape_errors(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(offsets, dtype=np.int64),
        np.ascontiguousarray(sh, dtype=np.float64),
        area, cen, rad, inter, err,
    )  # fmt: skip
    return {"error": err, "area": area, "centroid": cen, "radius": rad, "intersection": inter}


def shape_floor(m) -> np.ndarray:
    r"""Shape error of the equal-area regular m-gon against its disc (the discretisation floor).

    Parameters
    ----------
    m : array_like of int, shape (n,)
        Marker counts, ``>= 3``.

    Returns
    -------
    ndarray, shape (n,)
        :math:`e_{floor} = 4\pi^2/(9\sqrt3\,m^2)` (leading order; 0.0025 at m = 32).
    """
    m = np.asarray(m, dtype=np.float64)
    if not np.all(m >= 3):
        raise ValueError("m must be marker counts >= 3")
    return 4.0 * math.pi**2 / (9.0 * math.sqrt(3.0) * m * m)


def circle_polygon(center, radius, spacing, sign=1, n_min=8) -> np.ndarray:
    r"""Regular polygon with exactly the area :math:`\pi r^2` and centroid ``center``.

    Parameters
    ----------
    center : array_like, shape (2,)
    radius : float
        Circle radius ``r > 0``.
    spacing : float
        Target marker spacing ``h > 0``; :math:`m = \max(n_{min}, \lceil 2\pi r/h \rceil)`.
    sign : {1, -1}
        +1: counter-clockwise (a cluster rim), -1: clockwise (a hole rim).
    n_min : int
        Fewest markers, ``>= 3``.

    Returns
    -------
    points : ndarray, shape (m, 2)
        Vertices on the circle of radius
        :math:`\rho = r\sqrt{2\pi / (m \sin(2\pi/m))}` (so that
        :math:`\tfrac m2 \rho^2 \sin(2\pi/m) = \pi r^2`).
    """
    c = np.asarray(center, dtype=np.float64).reshape(-1)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise ValueError(f"center must be 2 finite numbers, got {center!r}")
    r = _positive("radius", radius)
    h = _positive("spacing", spacing)
    if sign not in (1, -1):
        raise ValueError(f"sign = {sign!r}; allowed values: 1 (cluster) or -1 (hole)")
    if isinstance(n_min, bool) or not isinstance(n_min, (int, np.integer)) or n_min < 3:
        raise ValueError(f"n_min = {n_min!r}; allowed range: integer n_min >= 3")
    m = max(int(n_min), int(math.ceil(2.0 * math.pi * r / h)))
    rho = r * math.sqrt(2.0 * math.pi / (m * math.sin(2.0 * math.pi / m)))
    th = 2.0 * math.pi * np.arange(m) / m
    if sign < 0:
        th = -th
    pts = np.empty((m, 2))
    pts[:, 0] = c[0] + rho * np.cos(th)
    pts[:, 1] = c[1] + rho * np.sin(th)
    return pts


def boundary_gaps(
    front: FrontState, circles: dict, queries=None, cut=math.inf, *, horizon=0.0, speeds=None
) -> dict:
    r"""Smallest boundary-to-boundary distance from query circles to every *other* interface.

    Parameters
    ----------
    front : FrontState
        Polygon curves (their segments are targets).
    circles : dict
        Signed circles ``centers`` (k, 2), ``radii`` (k,), optional ``ids`` (k,) and ``sign``
        (k,) (targets; and the default queries).
    queries : dict, optional
        ``{"centers": (q, 2), "radii": (q,), "curve": (q,)}``, optional ``"sign"`` (q,):
        query circles standing for curve ``curve[i]`` (its own segments are skipped); default:
        the circles themselves (each skips only itself).
    cut : float
        Only (effective) gaps ``<= cut`` need be exact; larger ones may be reported as ``inf``
        (``cut >= 0``; ``inf`` examines every pair).
    horizon : float
        Time horizon ``w >= 0`` of the effective gaps.
    speeds : dict, optional
        Closing speeds (``>= 0``) for the effective gaps: ``"circles"`` (k, 2) and ``"curves"``
        (n, 2), columns (gas, precipitate) — how fast the interface advances into a gap filled
        with gas / recedes from one filled with precipitate — and ``"queries"`` (q,), the query
        circle's own closing speed (default: its circle's, column by its sign). Default: all 0.

    Returns
    -------
    dict with ``gap`` (q,) — the distance between the query circle and the nearest other
    interface, negative where they cross (circle/circle:
    :math:`\max(d - r_1 - r_2,\ |r_1 - r_2| - d)`; circle/segment:
    :math:`\max(d_{min} - r,\ r - d_{max})`); ``inside`` (q,) — how many other interfaces
    (circles, segments) lie inside the query disc; ``partner`` (q,) — id of the nearest
    interface (curve id or circle id; -1 if none within ``cut``); ``effective_gap`` (q,) —
    :math:`\min_t\,[g_t - w\,(u_q + u_t)]` over the other interfaces ``t``, with ``u_t`` the
    target's speed for the phase outside the query disc (gas for a cluster, sign +1;
    precipitate for a hole, sign -1): the smallest gap the pair can have after ``w`` if no
    interface moves faster than its speed; ``effective_partner`` (q,) — its id.
    """
    if not isinstance(front, FrontState):
        raise TypeError(f"front must be a FrontState, got {type(front).__name__}")
    if isinstance(cut, bool) or not isinstance(cut, (int, float, np.integer, np.floating)):
        raise TypeError(f"cut must be a real number >= 0, got {type(cut).__name__}")
    cutv = float(cut)
    if not cutv >= 0:
        raise ValueError(f"cut = {cut!r}; allowed range: cut >= 0")
    w = _real("horizon", horizon, "horizon >= 0")
    if not w >= 0:
        raise ValueError(f"horizon = {horizon!r}; allowed range: horizon >= 0")
    tg = _gap_target_arrays(front, circles, speeds)
    return _gaps_from_targets(tg, queries, cutv, w, speeds)


def _gap_target_arrays(front: FrontState, circles: dict, speeds=None, check=True) -> dict:
    """The targets of :func:`boundary_gaps` (the circles, then one segment per marker, with
    their closing speeds), assembled in one compiled pass; reusable for several queries of
    the same front, circles and speeds. ``check=False``: the speeds come from
    :func:`closing_speeds` (shapes and values not re-validated)."""
    from ._hybrid_kernels import _gap_targets

    L = front.L
    cc = np.asarray(circles["centers"], dtype=np.float64).reshape(-1, 2)
    cr = np.asarray(circles["radii"], dtype=np.float64).reshape(-1)
    k = cr.size
    cids = np.asarray(circles.get("ids", np.arange(k)), dtype=np.int64).reshape(-1)
    csign = np.asarray(circles.get("sign", np.ones(k)), dtype=np.int64).reshape(-1)
    P = front.points
    n = front.n_curves
    M = P.shape[0]
    sp = {} if speeds is None else speeds
    if check or sp.get("circles") is None or sp.get("curves") is None:
        cu = _speed_array(sp.get("circles"), (k, 2), "speeds['circles']")
        pu = _speed_array(sp.get("curves"), (n, 2), "speeds['curves']")
    else:
        cu, pu = sp["circles"], sp["curves"]
    nt = k + M
    tx, ty, te, tdx, tdy, tgas, tprec = (np.empty(nt) for _ in range(7))
    tkind, town, tid = (np.empty(nt, np.int64) for _ in range(3))
    _gap_targets(
        np.ascontiguousarray(cc[:, 0]),
        np.ascontiguousarray(cc[:, 1]),
        np.ascontiguousarray(cr),
        np.ascontiguousarray(cu[:, 0]),
        np.ascontiguousarray(cu[:, 1]),
        np.ascontiguousarray(cids),
        P,
        front.offsets,
        np.ascontiguousarray(L * front.winding.astype(np.float64)),
        np.ascontiguousarray(pu[:, 0]),
        np.ascontiguousarray(pu[:, 1]),
        np.ascontiguousarray(front.ids, dtype=np.int64),
        float(L),
        tx, ty, te, tkind, tdx, tdy, town, tgas, tprec, tid,
    )  # fmt: skip
    return {
        "L": float(L), "cc": cc, "cr": cr, "cu": cu, "csign": csign,
        "tx": tx, "ty": ty, "te": te, "tkind": tkind, "tdx": tdx, "tdy": tdy, "town": town,
        "tgas": tgas, "tprec": tprec, "tid": tid,
    }  # fmt: skip


def _gap_cells(tg: dict, qr, qu, cutv: float, w: float) -> int:
    """Cells per box side for the gap kernel: about one typical pair reach (the kernel
    enters large or fast targets in several cells instead of widening every query's
    search). The gaps do not depend on it (only which cells are scanned)."""
    if not math.isfinite(cutv):
        return 1
    reach_t = tg["te"] + w * np.maximum(tg["tgas"], tg["tprec"])
    span = cutv + _median(qr) + _median(reach_t) + w * _median(qu)
    m = int(tg["L"] / span) if span > 0 else 1
    return max(1, min(m, 4 * int(math.sqrt(tg["tx"].size)) + 1, 2048))


def _gap_grid_of(tg: dict, qr, qu, cutv: float, w: float) -> dict:
    """The kernel's cell list of the targets ``tg`` for queries of horizon ``<= w`` (built
    once, shared by the promotion and the demotion query of a check)."""
    from ._hybrid_kernels import _gap_grid

    m = _gap_cells(tg, qr, qu, cutv, w) if tg["tx"].size and np.size(qr) else 1
    count, order, m = _gap_grid(tg["tx"], tg["ty"], tg["te"], tg["tgas"], tg["tprec"],
                                tg["L"], float(w), int(m))  # fmt: skip
    return {"count": count, "order": order, "m": int(m), "w": float(w)}


def _gaps_from_targets(
    tg: dict, queries, cutv: float, w: float, speeds=None, grid=None, check=True
) -> dict:
    """:func:`boundary_gaps` for the targets ``tg`` of :func:`_gap_target_arrays` (``cut``
    and ``horizon`` already validated). ``grid``: a cell list of these targets from
    :func:`_gap_grid_of` built for a horizon ``>= w`` (the same gaps: it only decides which
    cells are scanned); ``check=False``: ``speeds['queries']`` comes from
    :func:`closing_speeds` (not re-validated)."""
    from ._hybrid_kernels import _gap_grid, _gap_query

    L = tg["L"]
    cc, cr, cu, csign = tg["cc"], tg["cr"], tg["cu"], tg["csign"]
    tx, te, tgas, tprec, tid = tg["tx"], tg["te"], tg["tgas"], tg["tprec"], tg["tid"]
    k = cr.size
    sp = {} if speeds is None else speeds
    if queries is None:
        qc, qr, qown, qsign = cc, cr, -1 - np.arange(k, dtype=np.int64), csign
        qdef = cu[np.arange(k), (qsign < 0).astype(np.int64)] if k else np.zeros(0)
    else:
        qr = np.asarray(queries["radii"], dtype=np.float64).reshape(-1)
        qc = np.asarray(queries["centers"], dtype=np.float64).reshape(qr.size, 2)
        qown = np.asarray(queries["curve"], dtype=np.int64).reshape(qr.size)
        qsign = np.asarray(queries.get("sign", np.ones(qr.size)), np.int64).reshape(qr.size)
        qdef = np.zeros(qr.size)
    nq = qr.size
    if check or sp.get("queries") is None:
        qu = _speed_array(sp.get("queries"), (nq,), "speeds['queries']", qdef)
    else:
        qu = np.ascontiguousarray(sp["queries"], dtype=np.float64)
    qph = (qsign < 0).astype(np.int64)
    gap = np.full(nq, np.inf)
    egap = np.full(nq, np.inf)
    inside = np.zeros(nq, np.int64)
    partner = np.full(nq, -1, np.int64)
    epartner = np.full(nq, -1, np.int64)
    if nq and tx.size:
        if grid is not None and grid["w"] >= w:
            count, order, m = grid["count"], grid["order"], grid["m"]
        else:
            # a few queries (a demotion check of a few round loops): every target directly
            # (~20 ns a pair) costs less than the cell list (O(targets + cells), ~0.1-0.2 ms
            # on 10^3 targets); the same pairs pass the cut test, so the same gaps
            m = 1 if nq <= 8 else _gap_cells(tg, qr, qu, cutv, w)
            count, order, m = _gap_grid(tx, tg["ty"], te, tgas, tprec, float(L), float(w), m)
        cut_k = cutv if math.isfinite(cutv) else 2.0 * L
        pidx = np.full(nq, -1, np.int64)
        epidx = np.full(nq, -1, np.int64)
        _gap_query(
            np.ascontiguousarray(qc[:, 0] % L),
            np.ascontiguousarray(qc[:, 1] % L),
            np.ascontiguousarray(qr),
            np.ascontiguousarray(qown),
            qu,
            qph,
            tx,
            tg["ty"],
            te,
            tg["tkind"],
            tg["tdx"],
            tg["tdy"],
            tg["town"],
            tgas,
            tprec,
            float(L),
            float(cut_k),
            float(w),
            int(m),
            count,
            order,
            gap,
            inside,
            pidx,
            egap,
            epidx,
        )
        ok = pidx >= 0
        partner[ok] = tid[pidx[ok]]
        eok = epidx >= 0
        epartner[eok] = tid[epidx[eok]]
    return {
        "gap": gap,
        "inside": inside,
        "partner": partner,
        "effective_gap": egap,
        "effective_partner": epartner,
    }


def _median(x: np.ndarray) -> float:
    """``float(np.median(x))`` of a non-empty 1-d float array, bit for bit (the mean of the
    two middle values is their half sum, exact either way), without ``np.median``'s
    generic-reduction overhead (tens of microseconds per call on the switcher's arrays)."""
    n = x.size
    lo, hi = (n - 1) // 2, n // 2
    p = np.partition(x, (lo, hi)) if lo != hi else np.partition(x, lo)
    return float(p[lo]) if lo == hi else float((p[lo] + p[hi]) / 2.0)


def _speed_array(value, shape, name, default=None):
    if value is None:
        return np.zeros(shape) if default is None else np.asarray(default, np.float64)
    a = np.asarray(value, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(a >= 0):  # also rejects NaN
        raise ValueError(f"{name} must be finite speeds >= 0")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite speeds >= 0")
    return np.ascontiguousarray(a)


def closing_speeds(sim, f_slack: float = 0.5) -> dict:
    r"""Per-interface speed bounds at which each interface of ``sim`` can close a gap.

    With :math:`f = \mu (n_g - n_g^{eq})` allowed to drift to
    :math:`f_\pm = f \pm f_{slack}\,|f|` before the next check, an interface with curvature
    :math:`K` (seen from the precipitate) moves along the precipitate's outward normal at
    :math:`v_n = f - K`; it closes a gap filled with gas at most at :math:`(f_+ - K)_+` and one
    filled with precipitate at most at :math:`(K - f_-)_+`. For a polygon the maximum over its
    markers (discrete curvature :math:`K_j`); for a signed circle :math:`K = s/r`.

    Parameters
    ----------
    sim : Simulation
    f_slack : float
        Relative drift of ``f`` allowed for, ``>= 0``.

    Returns
    -------
    dict with ``circles`` (k, 2) and ``curves`` (n, 2) (columns gas, precipitate), ``f_lo``,
    ``f_hi``.
    """
    from ._geometry_kernels import _vertex_geometry

    fs = _real("f_slack", f_slack, "f_slack >= 0")
    if not fs >= 0:
        raise ValueError(f"f_slack = {f_slack!r}; allowed range: f_slack >= 0")
    f = sim._f if math.isfinite(sim._f) else 0.0
    f_hi, f_lo = f + fs * abs(f), f - fs * abs(f)
    st = sim.state  # the stepper's arrays, read only (no FrontState copy)
    r = np.sqrt(np.maximum(st.S, 0.0))
    Kc = st.csign / np.maximum(r, 1e-300)
    circ = np.column_stack([np.maximum(f_hi - Kc, 0.0), np.maximum(Kc - f_lo, 0.0)])
    n = st.offsets.size - 1
    curv = np.zeros((n, 2))
    M = st.X.shape[0]
    if M:
        K = np.empty(M)
        _vertex_geometry(st.X, st.offsets, st.shift, np.empty((M, 2)), K, np.empty(M))
        first = st.offsets[:-1]
        curv[:, 0] = np.maximum(np.maximum.reduceat(f_hi - K, first), 0.0)
        curv[:, 1] = np.maximum(np.maximum.reduceat(K - f_lo, first), 0.0)
    return {"circles": circ.reshape(-1, 2), "curves": curv, "f_lo": f_lo, "f_hi": f_hi}


# ---------------------------------------------------------------------------- switches
def _subfront(fr: FrontState, keep: np.ndarray) -> FrontState:
    """The curves ``keep`` (sorted indices) of a valid front, by array slicing (no
    re-validation: a subset of a valid front is valid; ``next_id`` kept)."""
    off = fr.offsets
    size = off[keep + 1] - off[keep]
    first = np.cumsum(size) - size
    idx = np.repeat(off[keep] - first, size) + np.arange(int(size.sum()), dtype=np.int64)
    new_off = np.zeros(keep.size + 1, np.int64)
    np.cumsum(size, out=new_off[1:])
    return FrontState._trusted(
        np.ascontiguousarray(fr.points[idx]),
        new_off,
        fr.L,
        np.ascontiguousarray(fr.winding[keep]),
        np.ascontiguousarray(fr.ids[keep]),
        fr.background,
        fr.next_id,
    )


def demote_curves(sim, curves, errors=None, gaps=None, shapes=None) -> list[int]:
    """Replace closed loops ``curves`` of ``sim`` by signed circles of equal area (same ids,
    centred at the centroids) and log one ``"demote"`` event each. Returns the ids.
    ``shapes``: the :func:`shape_errors` of ``sim.front`` if already computed."""
    curves = np.unique(np.asarray(curves, dtype=np.int64).reshape(-1))
    if curves.size == 0:
        return []
    fr = sim._front_view()  # the stepper's arrays, read only (the new front is sliced out)
    if curves.min() < 0 or curves.max() >= fr.n_curves:
        raise ValueError(f"curves must be curve indices in 0..{fr.n_curves - 1}")
    if np.any(fr.winding[curves] != 0):
        raise ValueError("a wrapping curve cannot become a circle")
    se = shape_errors(fr) if shapes is None else shapes
    L = fr.L
    keepmask = np.ones(fr.n_curves, bool)
    keepmask[curves] = False
    keep = np.flatnonzero(keepmask)  # = setdiff1d(arange(n), curves), without its sort
    new = _subfront(fr, keep)
    a = se["area"][curves]
    cen = se["centroid"][curves] % L
    circ = {
        "centers": cen,
        "radii": np.sqrt(np.abs(a) / math.pi),
        "ids": fr.ids[curves].copy(),
        "sign": np.where(a > 0, 1, -1).astype(np.int64),
    }
    sim._set_front(new, keep_prev=keep.astype(np.int64))
    sim._add_circles(circ, trusted=True)  # built here: float centres/radii, int64 ids/signs
    ids = [int(i) for i in fr.ids[curves]]
    for q, cid in enumerate(ids):
        e = float(se["error"][curves[q]]) if errors is None else float(errors[q])
        info = f"shape_error={e:.6g}"
        if gaps is not None:
            info += f" gap={float(gaps[q]):.6g}"
        sim.event_log.append(sim.t, "demote", (cid,), (cid,), cen[q, 0], cen[q, 1], info)
    return ids


def promote_circles(sim, index, gaps=None) -> list[int]:
    """Replace signed circles ``index`` of ``sim`` by regular polygons at ``sim.spacing`` with
    exactly their area (same ids) and log one ``"promote"`` event each. Returns the ids."""
    index = np.unique(np.asarray(index, dtype=np.int64).reshape(-1))
    if index.size == 0:
        return []
    c = sim.circles
    k = c["radii"].size
    if index.min() < 0 or index.max() >= k:
        raise ValueError(f"index must be circle indices in 0..{k - 1}")
    fr = sim._front_view()  # read only: the new front is a concatenated copy
    new_curves = [
        circle_polygon(c["centers"][j], c["radii"][j], sim.spacing, int(c["sign"][j]))
        for j in index
    ]
    # the old curves as they are, the new polygons appended
    pts = np.concatenate([fr.points, *new_curves])
    sizes = np.array([q.shape[0] for q in new_curves], np.int64)
    off = np.concatenate([fr.offsets, fr.offsets[-1] + np.cumsum(sizes)]).astype(np.int64)
    winding = np.vstack([fr.winding, np.zeros((index.size, 2), np.int64)])
    ids = np.concatenate([fr.ids, c["ids"][index]]).astype(np.int64)
    if np.unique(ids).size != ids.size:
        raise ValueError("a promoted circle's id clashes with a curve id")
    new = FrontState._trusted(
        pts, off, fr.L, winding, ids, fr.background, max(fr.next_id, int(ids.max()) + 1)
    )
    # shape error of the new polygon against its circle (the discretisation floor): the
    # appended curves of the new front, by the compiled kernel (no FrontState re-validation)
    se = _shape_errors_of(pts[fr.offsets[-1] :], off[fr.n_curves :] - fr.offsets[-1])
    keep = np.concatenate([np.arange(fr.n_curves), np.full(index.size, -1)]).astype(np.int64)
    sim._remove_circles(index)
    sim._set_front(new, keep_prev=keep)
    out = []
    for q, j in enumerate(index):
        cid = int(c["ids"][j])
        info = f"shape_error={float(se['error'][q]):.6g}"
        if gaps is not None:
            info += f" gap={float(gaps[q]):.6g}"
        x, y = c["centers"][j]
        sim.event_log.append(sim.t, "promote", (cid,), (cid,), float(x), float(y), info)
        out.append(cid)
    return out


# ---------------------------------------------------------------------------- the policy
class _Adaptive(Interrupts):
    """Interrupt times set by the switcher after each check."""

    def __init__(self, owner):
        self._owner = owner

    def first(self, t0):
        return float(t0)

    def next(self, t):
        return self._owner._next_check


class ModelSwitcher(Tracker):
    r"""Per-cluster model switching policy (a tracker the Simulation runs first).

    At each check, with :math:`\Delta t` the time to the next check and closing speeds
    :math:`u` from :func:`closing_speeds` (the largest speed at which an interface can advance
    into gas, or recede from precipitate, if :math:`f` stays within ``f_slack`` of its value),
    the *effective gap* of a pair is :math:`g - w\,(u_1 + u_2)`: the smallest gap the pair can
    reach within the horizon :math:`w`. A circle is promoted when its effective gap
    (:math:`w = \Delta t`) to any other interface is below ``margin``; a round loop is demoted
    when its effective gap at :math:`w = \mathrm{hysteresis}\,\Delta t` is at least
    ``hysteresis * margin``. Two shrinking clusters never approach, so they stay circles at
    any gap above the margin; only growing ones need room. The next check comes after
    :math:`\Delta t = \mathrm{safety}\cdot\mathrm{margin}/v` (capped by ``check_every``),
    :math:`v` from :meth:`speed_bound` (the fastest round interface).

    Parameters
    ----------
    tolerance : float
        Largest shape error :math:`e = |P\triangle D|/|P|` (relative symmetric-difference area
        against the equal-area disc at the centroid) at which a loop is demoted,
        ``0 <= tolerance < 2`` (default 0.2: on the 10^3-cluster ripening scene N(t) and <R>(t)
        within 0.3 % of all-polygons at 3-4x less CPU than all-polygons; docs/hybrid.md gives
        the measured error/speed trade-off). It must exceed the discretisation floor of a round loop at the marker
        spacing, :math:`e_{floor} = 4\pi^2/(9\sqrt3\,m^2)` for an equal-area regular m-gon
        (0.0025 at m = 32), else nothing is ever demoted.
    margin : float, optional
        Smallest effective gap a circle may keep to any other interface, ``> 0``; it must
        exceed the topology's contact distance (checked at the first check). Default
        ``margin_factor * spacing``.
    check_every : float, optional
        Longest time between two checks (``> 0``); default: no cap beyond the speed rule.
    margin_factor : float
        Default margin in marker spacings (1.1; the default contact distance is one spacing).
    hysteresis : float
        Demotion needs an effective gap of ``hysteresis * margin`` over ``hysteresis`` times
        the horizon (``>= 1``, default 1.25), so a freshly demoted circle is not promoted at
        the next check.
    safety : float
        Fraction of ``margin`` the fastest round interface may move between checks
        (``> 0``, default 0.5; it sets the check cadence, and with it the horizon term of the
        effective gaps: larger values check less often and promote growing pairs earlier).
    f_slack : float
        Relative drift of :math:`f = \mu(n_g - n_g^{eq})` allowed for between checks in the
        speed bounds (``>= 0``, default 0.5); a check that finds :math:`f` outside the range
        assumed at the previous one counts in ``n_f_violations``.
    min_promote_radius : float, optional
        Circles smaller than this are never promoted (they would be handed straight back by
        the topology's vanishing rule; such circles are far below the critical radius and
        shrinking). Default ``2.5 * spacing``.
    demote, promote : bool
        Enable either direction (both True by default).
    protect : sequence of int
        Curve ids never demoted (clusters a scene wants kept as polygons, e.g. an imposed
        perturbation that decays below the tolerance).
    keep_shaped : float or None
        A scene that *imposes* a shape asks for polygons: every closed loop present at the
        switcher's first check (of a fresh run, not a restart) whose shape error exceeds
        ``keep_shaped`` times the discretisation floor of its marker count m,
        :math:`e_{floor}(m) = 4\pi^2/(9\sqrt3\,m^2)` (:func:`shape_floor`), is never demoted
        while it keeps its id (an imposed Fourier mode, an ellipse, a flower, a contour); a
        merger's product has a new id and may be demoted once round. A loop built as a regular
        polygon (``scenes.circle``, ``random_circles``, ...) sits at the floor and is not kept.
        ``>= 1``, default 3 (a mode-2 amplitude of 0.1 % of R on R = 20 at h = 1 is 8 floors);
        None: off (all loops may be demoted, e.g. the many irregular clusters of a continuum
        contour whose shapes are not the point).
    demote_holes : bool
        Whether hole rims (clockwise loops) may be demoted to hole circles (default False:
        a hole's fate — opening, escape through the rim, closing — is a shape event, so holes
        stay polygons; hole circles passed in are still promoted before contact).

    Attributes
    ----------
    n_checks, n_promoted, n_demoted : int
    n_product_checks : int
        Of ``n_checks``, the re-checks after topology events: only the circles closing on
        the event's products (its logged children) within the horizon up to the scheduled
        check are promoted (every other pair was checked up to then by the last full check;
        an event without logged products gets a full re-check).
    check_time : float
        Wall seconds spent in checks.
    min_circle_gap : float
        Smallest raw boundary gap between a circle and any other interface found at a check
        (before switching; exact up to the margin, the query's cut — larger values are upper
        bounds or ``inf``). Below the topology's contact distance a contact was missed.
    n_f_violations : int
        Checks at which :math:`f` had left the range assumed at the previous check.
    full_contact_check : bool
        Class attribute, False: the run loop need not run the local contact check of every
        curve when a chunk stops at one of this tracker's checks (it stores nothing; a
        curve it promotes is new and is checked before the next step, one it demotes is
        gone). Stops at other trackers' times, snapshots and ``t_end`` still check every
        curve.
    """

    #: the run loop's full local contact check is not needed at this tracker's stops
    full_contact_check = False

    def __init__(
        self,
        tolerance: float = 0.2,
        margin: float | None = None,
        check_every: float | None = None,
        *,
        margin_factor: float = 1.1,
        hysteresis: float = 1.25,
        safety: float = 0.5,
        f_slack: float = 0.5,
        min_promote_radius: float | None = None,
        demote: bool = True,
        promote: bool = True,
        protect=(),
        keep_shaped: float | None = 3.0,
        demote_holes: bool = False,
    ):
        tol = _real("tolerance", tolerance, "0 <= tolerance < 2")
        if not 0.0 <= tol < 2.0:
            raise ValueError(f"tolerance = {tolerance!r} is out of range; allowed: 0 <= tol < 2")
        self.tolerance = tol
        self.margin = None if margin is None else _positive("margin", margin)
        self.margin_factor = _positive("margin_factor", margin_factor)
        self.check_every = None if check_every is None else _positive("check_every", check_every)
        hy = _real("hysteresis", hysteresis, "hysteresis >= 1")
        if not hy >= 1.0:
            raise ValueError(f"hysteresis = {hysteresis!r}; allowed range: hysteresis >= 1")
        self.hysteresis = hy
        self.safety = _positive("safety", safety)
        fs = _real("f_slack", f_slack, "f_slack >= 0")
        if not fs >= 0.0:
            raise ValueError(f"f_slack = {f_slack!r}; allowed range: f_slack >= 0")
        self.f_slack = fs
        self.min_promote_radius = (
            None
            if min_promote_radius is None
            else _positive("min_promote_radius", min_promote_radius)
        )
        for name, v in (("demote", demote), ("promote", promote), ("demote_holes", demote_holes)):
            if not isinstance(v, (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {type(v).__name__}")
        self.demote = bool(demote)
        self.promote = bool(promote)
        self.demote_holes = bool(demote_holes)
        try:
            self.protect = frozenset(int(i) for i in protect)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"protect must be a sequence of int ids, got {protect!r}") from exc
        if keep_shaped is None:
            self.keep_shaped = None
        else:
            ks = _real("keep_shaped", keep_shaped, "keep_shaped >= 1 or None")
            if not ks >= 1.0:
                raise ValueError(
                    f"keep_shaped = {keep_shaped!r}; allowed range: keep_shaped >= 1 or None"
                )
            self.keep_shaped = ks
        self._shaped = None  # ids kept by keep_shaped (None: not decided yet)
        self.interrupts = _Adaptive(self)
        self._next_check = None  # time of the next scheduled check (None: none yet)
        self._f_range = None  # (f_lo, f_hi) assumed at the last check
        self.n_checks = 0
        self.n_product_checks = 0
        self.n_promoted = 0
        self.n_demoted = 0
        self.check_time = 0.0
        self.min_circle_gap = math.inf
        self.n_f_violations = 0

    def __repr__(self) -> str:
        return (
            f"ModelSwitcher(tolerance={self.tolerance!r}, margin={self.margin!r}, "
            f"check_every={self.check_every!r}, margin_factor={self.margin_factor!r}, "
            f"hysteresis={self.hysteresis!r}, safety={self.safety!r}, f_slack={self.f_slack!r}, "
            f"keep_shaped={self.keep_shaped!r}, demote_holes={self.demote_holes!r})"
        )

    def resolved_margin(self, spacing: float) -> float:
        """The promotion margin for marker spacing ``spacing``."""
        return self.margin if self.margin is not None else self.margin_factor * float(spacing)

    # ------------------------------------------------------------------ restart state
    def state_arrays(self) -> dict[str, np.ndarray]:
        """What a restart needs besides the simulation's own state: the time of the next
        scheduled check (NaN when none) and the ``f`` range assumed at the last check."""
        fl, fh = self._f_range if self._f_range is not None else (math.nan, math.nan)
        nc = math.nan if self._next_check is None else float(self._next_check)
        out = {
            "switcher_next_check": np.float64(nc),
            "switcher_f_range": np.array([fl, fh], np.float64),
        }
        if self._shaped is not None:
            out["switcher_shaped"] = np.array(sorted(self._shaped), np.int64)
        return out

    def restore_state(self, arrays) -> None:
        """Continue the schedule stored by :meth:`state_arrays` (keys missing: start afresh)."""
        if "switcher_next_check" in arrays:
            nc = float(arrays["switcher_next_check"])
            self._next_check = None if math.isnan(nc) else nc
        if "switcher_f_range" in arrays:
            fl, fh = (float(x) for x in np.asarray(arrays["switcher_f_range"]).reshape(2))
            self._f_range = None if math.isnan(fl) else (fl, fh)
        if "switcher_shaped" in arrays:
            self._shaped = frozenset(int(i) for i in np.asarray(arrays["switcher_shaped"]))
        elif self._next_check is not None:
            # a snapshot from before keep_shaped existed: its first check is long past (a
            # snapshot taken before the first check has no schedule and decides at its own)
            self._shaped = frozenset()

    # ------------------------------------------------------------------ tracker protocol
    def initialize(self, model) -> float:
        # continue a schedule (a restart, or a second run of the same simulation); else check now
        t = float(model.t)
        if self._next_check is not None and self._next_check > t:
            return float(self._next_check)
        self._next_check = t
        return t

    def handle(self, model, t) -> None:
        self.check(model)

    def on_event(self, model, first_new_event) -> None:
        # a topology event (merger, split, ...) changes the neighbourhoods and speeds: re-check
        # now, over the horizon up to the check already scheduled (the run loop keeps it);
        # circle vanishings only widen gaps; switches are our own
        log = model.event_log
        kinds = log.kind[first_new_event:]
        quiet = ("promote", "demote", "vanish", "hole_vanish")
        if any(k not in quiet for k in kinds):
            if self._next_check is not None and self._next_check > model.t:
                w = self._next_check - float(model.t)
                kids = [
                    ch for k, ch in zip(kinds, log.children[first_new_event:]) if k not in quiet
                ]
                if all(kids):
                    # what an event changes is its products (new curves, new speeds: a fresh
                    # neck advances into gas at several h per unit time); every other pair
                    # keeps the bound of the last check up to the scheduled one
                    self._product_check(model, w, {c for ch in kids for c in ch})
                else:
                    self.check(model, horizon=w)

    # ------------------------------------------------------------------ the check
    def _product_check(self, sim, w: float, ids) -> list[int]:
        """The re-check after a topology event: the circles whose effective gap over ``w``
        (the time to the scheduled check) to the event's products (curve ids ``ids``) is
        below the margin are promoted (the rest of the box was checked up to the scheduled
        check by the last full check). Returns the promoted ids."""
        import time

        w0 = time.perf_counter()
        self.n_checks += 1
        self.n_product_checks += 1
        promoted: list[int] = []
        st = sim.state
        k = st.S.size
        f = sim._f if math.isfinite(sim._f) else 0.0
        if self._f_range is not None and not (self._f_range[0] <= f <= self._f_range[1]):
            self.n_f_violations += 1
        cur = np.flatnonzero(np.isin(sim._ids, np.fromiter(ids, np.int64)))
        if k and cur.size and self.promote:
            h = sim.spacing
            margin = self.resolved_margin(h)
            rmin = self.min_promote_radius if self.min_promote_radius is not None else 2.5 * h
            sp = closing_speeds(sim, self.f_slack)
            c = sim.circles
            sub = _subfront(sim._front_view(), cur)
            none = {"centers": np.zeros((0, 2)), "radii": np.zeros(0)}
            tg = _gap_target_arrays(sub, none, {"curves": sp["curves"][cur]}, check=False)
            q = {
                "centers": c["centers"],
                "radii": c["radii"],
                "curve": -1 - np.arange(k, dtype=np.int64),
                "sign": c["sign"],
            }
            qs = {"queries": sp["circles"][np.arange(k), (c["sign"] < 0).astype(np.int64)]}
            g = _gaps_from_targets(tg, q, margin, max(float(w), 0.0), qs)
            self.min_circle_gap = min(self.min_circle_gap, float(g["gap"].min()))
            due = np.flatnonzero((g["effective_gap"] < margin) & (c["radii"] >= rmin))
            if due.size:
                promoted = promote_circles(sim, due, gaps=g["gap"][due])
                self.n_promoted += len(promoted)
        self.check_time += time.perf_counter() - w0
        return promoted

    def speed_bound(self, sim, speeds=None) -> float:
        r"""The speed that sets the check cadence: the fastest a *round* interface can close a
        gap. :math:`\max |f_\pm|` (a convex rim advances into gas at most at :math:`f_+`), the
        circles' closing speeds (:func:`closing_speeds`: gas for clusters, precipitate for
        holes) and, where a hole exists (a hole circle or a clockwise loop), the polygons'
        precipitate speeds (receding convex rims). Faster advance into gas happens only at
        concave parts of a polygon (e.g. the neck of a fresh merger); it is covered by the
        per-pair horizon term of the effective gap, not by the cadence."""
        sp = closing_speeds(sim, self.f_slack) if speeds is None else speeds
        v = max(abs(sp["f_hi"]), abs(sp["f_lo"]))
        c, p = sp["circles"], sp["curves"]
        if c.size:
            col = (sim.state.csign < 0).astype(np.int64)
            v = max(v, float(c[np.arange(c.shape[0]), col].max()))
        holes = bool(np.any(sim.state.csign < 0))
        if not holes and p.size:
            st = sim.state
            if getattr(st, "summary_ok", False) and st.curve_area.shape == (p.shape[0],):
                # the stepper's per-curve areas of the current markers (their signs are
                # those of the exact areas: a loop near zero area is handed off long before)
                holes = bool(np.any(st.curve_area < 0))
            else:
                from ._geometry_kernels import _signed_areas

                holes = bool(np.any(_signed_areas(st.X, st.offsets, st.shift) < 0))
        if holes and p.size:
            v = max(v, float(p[:, 1].max()))
        return v

    def _contact_distance(self, sim) -> float:
        topo = getattr(sim, "topology", None)
        if topo is not None and hasattr(topo, "distances"):
            return float(topo.distances(sim.spacing)[0])
        return float(sim.spacing)

    def check(self, sim, horizon=None) -> tuple[list[int], list[int]]:
        """Promote and demote what is due now; schedule the next check (unless ``horizon``,
        the time to an already scheduled check, is given). Returns the ids
        ``(promoted, demoted)``."""
        import time

        w0 = time.perf_counter()
        self.n_checks += 1
        h = sim.spacing
        margin = self.resolved_margin(h)
        d = self._contact_distance(sim)
        if not margin > d:
            raise ValueError(
                f"margin = {margin!r} must exceed the topology's contact distance {d!r} "
                "(allowed range: margin > contact distance)"
            )
        rmin = self.min_promote_radius if self.min_promote_radius is not None else 2.5 * h
        f = sim._f if math.isfinite(sim._f) else 0.0
        if self._f_range is not None and not (self._f_range[0] <= f <= self._f_range[1]):
            self.n_f_violations += 1
        sp = closing_speeds(sim, self.f_slack)
        v = self.speed_bound(sim, sp)
        if horizon is None:
            dt = self.safety * margin / v if v > 0 else math.inf
            if self.check_every is not None:
                dt = min(dt, self.check_every)
            if not math.isfinite(dt):
                dt = 1e300
            # never schedule at (or within round-off of) the current time: the loop would spin
            dt = max(dt, 1e-9 * max(1.0, abs(float(sim.t))))
            w = dt
        else:
            w = max(float(horizon), 0.0)
        promoted: list[int] = []
        demoted: list[int] = []
        c = sim.circles
        # the gap targets (circles and segments with their speeds) of this front, shared by
        # the promotion and the demotion query unless a promotion changes the front
        tg = grid = None
        if c["radii"].size:
            tg = _gap_target_arrays(sim._front_view(), c, sp, check=False)
            # one cell list for both queries: built for the demotion's longer horizon
            wg = self.hysteresis * w if (self.demote and sim.state.X.shape[0]) else w
            qu = sp["circles"][np.arange(c["radii"].size), (c["sign"] < 0).astype(np.int64)]
            grid = _gap_grid_of(tg, c["radii"], qu, self.hysteresis * margin, wg)
            g = _gaps_from_targets(tg, None, margin, w, sp, grid=grid)
            if g["gap"].size:
                self.min_circle_gap = min(self.min_circle_gap, float(g["gap"].min()))
            if self.promote:
                due = np.flatnonzero((g["effective_gap"] < margin) & (c["radii"] >= rmin))
                if due.size:
                    promoted = promote_circles(sim, due, gaps=g["gap"][due])
                    sp = closing_speeds(sim, self.f_slack)
                    tg = grid = None
        se = None
        if self._shaped is None:
            # the first check of a fresh run: loops whose shape the scene imposed stay polygons
            self._shaped = frozenset()
            if self.keep_shaped is not None and sim.state.X.shape[0]:
                fr = sim._front_view()
                se = shape_errors(fr)
                m = np.diff(fr.offsets)
                lim = self.keep_shaped * shape_floor(m)
                self._shaped = frozenset(int(i) for i in fr.ids[se["error"] > lim])
        if self.demote and sim.state.X.shape[0]:
            fr = sim._front_view()
            se = shape_errors(fr) if se is None else se
            ok_kind = se["area"] > 0 if not self.demote_holes else np.ones(se["area"].size, bool)
            cand = np.flatnonzero((se["error"] <= self.tolerance) & ok_kind)
            blocked = set(promoted) | self.protect | self._shaped
            if blocked:
                cand = cand[~np.isin(fr.ids[cand], list(blocked))]
            if cand.size:
                dm = self.hysteresis * margin
                sgn = np.where(se["area"][cand] > 0, 1, -1)
                q = {
                    "centers": se["centroid"][cand],
                    "radii": se["radius"][cand],
                    "curve": cand,
                    "sign": sgn,
                }
                qs = dict(sp, queries=sp["curves"][cand, (sgn < 0).astype(np.int64)])
                if tg is None:
                    tg = _gap_target_arrays(fr, sim.circles, sp, check=False)
                g = _gaps_from_targets(tg, q, dm, self.hysteresis * w, qs, grid=grid, check=False)
                ok = (g["effective_gap"] >= dm) & (g["inside"] == 0)
                sel = cand[ok]
                if sel.size:
                    demoted = demote_curves(sim, sel, se["error"][sel], g["gap"][ok], shapes=se)
        self.n_promoted += len(promoted)
        self.n_demoted += len(demoted)
        if horizon is None:
            self._next_check = float(sim.t) + w
            self._f_range = (sp["f_lo"], sp["f_hi"])
        self.check_time += time.perf_counter() - w0
        return promoted, demoted


def resolve_model(model, topology=None, switcher=None, snapshot=None) -> str:
    """The model a :class:`~sharpfront.Simulation` runs: ``model`` itself when given (one of
    :data:`MODELS`), else the default — ``"auto"`` where it is safe, i.e. with a topology hook
    (mergers are what needs polygons; without a hook a promoted circle would stop the run at
    its first contact) or an explicit ``switcher``; otherwise ``"polygons"``. A restart
    (``snapshot``: the arrays of ``Simulation.snapshot_arrays``) continues the model it was
    taken from: ``"auto"`` when the snapshot holds a switcher's schedule
    (``switcher_next_check``), else ``"polygons"`` (a ``"circles"`` run, once converted, is
    one with circles only)."""
    if model is None and snapshot is not None:
        return "auto" if "switcher_next_check" in snapshot else "polygons"
    if model is None:
        return "auto" if (topology is not None or switcher is not None) else "polygons"
    if not isinstance(model, str) or model not in MODELS:
        raise ValueError(f"model = {model!r}; allowed values: 'polygons', 'circles', 'auto'")
    return model


def attach_model(sim, model: str = "polygons", switcher=None, restored: bool = False):
    """Validate ``model``/``switcher`` and apply the start-of-run conversions to ``sim``.

    ``"polygons"``: nothing (no switching; circles passed in stay circles, as do the small loops
    the topology hook hands to the circle law); ``"circles"``: demote every closed loop;
    ``"auto"``: keep ``switcher`` (default :class:`ModelSwitcher()`), which checks at every run
    start. Nothing is converted when ``restored`` (a restart keeps its state). Returns the
    switcher (None unless ``"auto"``).
    """
    if not isinstance(model, str) or model not in MODELS:
        raise ValueError(f"model = {model!r}; allowed values: 'polygons', 'circles', 'auto'")
    if switcher is not None and not isinstance(switcher, ModelSwitcher):
        raise TypeError(f"switcher must be a ModelSwitcher, got {type(switcher).__name__}")
    if switcher is not None and model != "auto":
        raise ValueError(f"switcher is only used with model = 'auto' (got model = {model!r})")
    if model == "auto":
        return switcher if switcher is not None else ModelSwitcher()
    if restored:
        return None
    if model == "circles" and sim.state.offsets.size > 1:
        closed = np.flatnonzero(np.all(sim._winding == 0, axis=1))
        if closed.size:
            demote_curves(sim, closed)
    return None
