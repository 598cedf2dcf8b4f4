r"""Plots of fronts and runs: Fig.-2-style snapshots, n_g(t), scaling laws, size distributions, animation.

Every helper takes ``ax=None`` (a new figure when not given), returns the artist it drew and never
calls ``plt.show()``. matplotlib is imported inside the functions only.

Rendering of the precipitate. All interfaces (polygon curves, their periodic images, and signed
circles) go into one compound path filled with the *nonzero* rule. With precipitate on the left of
every curve, the winding count of a point is the precipitate indicator up to one constant, the
indicator far away: ``background`` for closed loops; for curves that wrap round the torus (each
drawn over several periods and closed far away on one fixed side), the constant is fixed from the
exact precipitate area, :math:`I_\infty = \mathrm{round}(A/L^2 - \langle\text{count}\rangle)`, the
mean count estimated on a coarse grid. The constant is added as a box rectangle of that winding.

Theory curve of :func:`plot_size_distribution`: interface-controlled ripening in 2-D under area
conservation, :math:`dR/dt = 1/R_c - 1/R` with :math:`\langle R\rangle = R_c` exactly, has the
self-similar (Wagner-type) distribution of :math:`u = R/\langle R\rangle`

.. math:: P(u) \propto u\,(2-u)^{-4} \exp\!\left(-\frac{2u}{2-u}\right), \qquad 0 \le u < 2,

normalised numerically (derivation in docs/guide.md; see also docs/ensemble.md).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = [
    "animate_run",
    "fit_power_law",
    "front_path",
    "plot_front",
    "plot_mean_radius",
    "plot_cluster_count",
    "plot_field",
    "plot_ng",
    "plot_run",
    "plot_size_distribution",
    "plot_snapshot",
    "plot_snapshots",
    "run_summary",
    "single_cluster_ng",
    "wagner_2d",
]

_BLACK = "black"
_WHITE = "white"


# ---------------------------------------------------------------------------------------- geometry
def _as_display(obj) -> dict:
    """Normalise a FrontState, a snapshot dict or a (centers, radii[, sign]) tuple to display keys."""
    from .front import FrontState

    if isinstance(obj, FrontState):
        d = {
            "front_points": obj.points,
            "front_offsets": obj.offsets,
            "front_winding": obj.winding,
            "front_background": np.int64(obj.background),
            "L": np.float64(obj.L),
        }
        return d
    if isinstance(obj, tuple):
        centers, radii = np.asarray(obj[0], float), np.asarray(obj[1], float)
        sign = np.ones(radii.size, np.int64) if len(obj) < 3 else np.asarray(obj[2], np.int64)
        return {
            "circle_centers": centers.reshape(-1, 2),
            "circle_radii": radii,
            "circle_sign": sign,
        }
    if isinstance(obj, dict):
        return obj
    raise TypeError(f"cannot draw a {type(obj).__name__}: give a FrontState, snapshot or tuple")


def _loops_for_view(disp: dict, L: float):
    """Closed loops (arrays (m, 2), or blocks (k, m, 2)) covering the view, and whether any wraps.

    Closed curves are repeated at the periodic images that meet the view; wrapping curves are
    drawn over five periods and closed far away on the left of their canonical direction.
    """
    loops = []
    wraps = False
    pts = np.asarray(disp.get("front_points", np.zeros((0, 2))), float).reshape(-1, 2)
    off = np.asarray(disp.get("front_offsets", np.zeros(1, np.int64)), np.int64)
    wnd = np.asarray(disp.get("front_winding", np.zeros((off.size - 1, 2))), np.int64)
    wnd = wnd.reshape(off.size - 1, 2)
    big = 1e3 * L
    for c in range(off.size - 1):
        p = pts[off[c] : off[c + 1]]
        w = wnd[c]
        if np.any(w != 0):
            wraps = True
            W = L * w.astype(float)
            canon = W if (W[0] > 0 or (W[0] == 0 and W[1] > 0)) else -W
            nrm = np.array([-canon[1], canon[0]]) / np.hypot(*canon)
            ext = np.concatenate([p + k * W for k in range(-3, 4)])
            ext = np.vstack([ext, p[0] + 4 * W])
            # Shift the perpendicular images too (stripes repeat across the box).
            perp = np.array([-w[1], w[0]]) * L
            for j in range(-2, 3):
                e = ext + j * perp
                close = np.array([e[-1] + big * nrm, e[0] + big * nrm])
                loops.append(np.vstack([e, close]))
            continue
        lo, hi = p.min(axis=0), p.max(axis=0)
        sx = range(int(math.floor(-hi[0] / L)), int(math.floor((L - lo[0]) / L)) + 1)
        sy = range(int(math.floor(-hi[1] / L)), int(math.floor((L - lo[1]) / L)) + 1)
        for i in sx:
            for j in sy:
                loops.append(p + L * np.array([i, j], float))
    centers = disp.get("circle_centers")
    if centers is not None and np.size(centers):
        centers = np.asarray(centers, float).reshape(-1, 2)
        radii = np.asarray(disp["circle_radii"], float).ravel()
        sign = np.asarray(disp.get("circle_sign", np.ones(radii.size)), np.int64).ravel()
        loops.extend(_circle_blocks(centers, radii, sign, L))
    return loops, wraps


def _circle_blocks(centers, radii, sign, L):
    """Polygons of all circles and their periodic images meeting the view, as (k, n, 2) blocks
    of equal vertex count n (vectorised: 10^4 circles are cheap)."""
    ok = radii > 0
    c, r, s = np.mod(centers[ok], L), radii[ok], sign[ok]
    cs, rs, ss = [], [], []
    for i in (-1, 0, 1):
        for j in (-1, 0, 1):
            q = c + L * np.array([i, j], float)
            m = (q[:, 0] > -r) & (q[:, 0] < L + r) & (q[:, 1] > -r) & (q[:, 1] < L + r)
            cs.append(q[m])
            rs.append(r[m])
            ss.append(s[m])
    c, r, s = np.concatenate(cs), np.concatenate(rs), np.concatenate(ss)
    n = np.clip(np.ceil(2 * math.pi * r / 1.5), 12, 96).astype(np.int64)
    n = np.where(n > 24, 24 * np.ceil(n / 24), n).astype(np.int64)  # few distinct counts
    blocks = []
    for k in np.unique(n):
        m = n == k
        th = np.linspace(0.0, 2 * math.pi, int(k), endpoint=False)
        ang = np.where(s[m][:, None] < 0, -th[None, :], th[None, :])
        xy = np.stack(
            [c[m, 0:1] + r[m, None] * np.cos(ang), c[m, 1:2] + r[m, None] * np.sin(ang)], axis=-1
        )
        blocks.append(xy)
    return blocks


def _winding_count(points: np.ndarray, loops) -> np.ndarray:
    """Sum over closed loops of the winding number of each point (Sunday's algorithm)."""
    x, y = points[:, 0][:, None], points[:, 1][:, None]
    total = np.zeros(points.shape[0], np.int64)
    for lp in (x for block in loops for x in (block if block.ndim == 3 else [block])):
        a = lp
        b = np.roll(lp, -1, axis=0)
        ax_, ay, bx, by = a[:, 0][None], a[:, 1][None], b[:, 0][None], b[:, 1][None]
        cross = (bx - ax_) * (y - ay) - (x - ax_) * (by - ay)
        up = (ay <= y) & (by > y) & (cross > 0)
        down = (ay > y) & (by <= y) & (cross < 0)
        total += up.sum(axis=1) - down.sum(axis=1)
    return total


def _precipitate_area(disp: dict, L: float) -> float:
    from .front import FrontState

    pts = np.asarray(disp.get("front_points", np.zeros((0, 2))), float).reshape(-1, 2)
    off = np.asarray(disp.get("front_offsets", np.zeros(1, np.int64)), np.int64)
    if off.size <= 1:
        A = L * L * int(disp.get("front_background", 0))
    else:
        fs = FrontState(
            pts, off, L, np.asarray(disp.get("front_winding")).reshape(-1, 2), None,
            int(disp.get("front_background", 0)),
        )  # fmt: skip
        A = fs.precipitate_area()
    if disp.get("circle_radii") is not None and np.size(disp["circle_radii"]):
        r = np.asarray(disp["circle_radii"], float)
        s = np.asarray(disp.get("circle_sign", np.ones(r.size)), float)
        A += float(np.sum(s * math.pi * r * r))
    return A


def front_path(obj, L: float | None = None):
    """A matplotlib compound ``Path`` whose nonzero fill is the precipitate in the view [0, L]^2.

    Parameters
    ----------
    obj : FrontState, snapshot dict or (centers, radii[, sign]) tuple
        What to draw (snapshot dicts use the display keys of :mod:`sharpfront.storage`).
    L : float, optional
        Box side (taken from ``obj`` when it has one).

    Returns
    -------
    matplotlib.path.Path
    """
    from matplotlib.path import Path as MPath

    disp = _as_display(obj)
    if L is None:
        if "L" not in disp:
            raise ValueError("L is required to draw circles without a front")
        L = float(disp["L"])
    loops, wraps = _loops_for_view(disp, L)
    if wraps:
        g = (np.arange(48) + 0.5) * L / 48
        gx, gy = np.meshgrid(g, g)
        count = _winding_count(np.column_stack([gx.ravel(), gy.ravel()]), loops)
        far = int(round(_precipitate_area(disp, L) / (L * L) - count.mean()))
    else:
        far = int(disp.get("front_background", 0))
    m = 2.0 * L
    box = np.array([[-m, -m], [L + m, -m], [L + m, L + m], [-m, L + m]])
    for _ in range(abs(far)):
        loops.append(box if far > 0 else box[::-1])
    if not loops:
        return MPath(np.zeros((0, 2)))
    verts, codes = [], []
    for lp in loops:
        block = lp if lp.ndim == 3 else lp[None]
        k, n = block.shape[:2]
        verts.append(np.concatenate([block, block[:, :1]], axis=1).reshape(-1, 2))
        c = np.full((k, n + 1), MPath.LINETO, dtype=np.uint8)
        c[:, 0] = MPath.MOVETO
        c[:, -1] = MPath.CLOSEPOLY
        codes.append(c.ravel())
    return MPath(np.concatenate(verts), np.concatenate(codes))


def _new_ax(ax, figsize=(5, 5)):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize)
    return ax


def plot_front(obj, ax=None, L=None, color=_WHITE, background=_BLACK, title=None, **kwargs):
    """Draw the precipitate (white) on the empty plate (black), as in the paper's Fig. 2.

    Parameters
    ----------
    obj : FrontState, snapshot dict or (centers, radii[, sign]) tuple
        What to draw.
    ax : matplotlib Axes, optional
    L : float, optional
        Box side, when ``obj`` does not carry it.
    color, background : color
        Precipitate and empty plate.
    title : str, optional
    **kwargs
        Passed to :class:`matplotlib.patches.PathPatch`.

    Returns
    -------
    matplotlib.patches.PathPatch
    """
    from matplotlib.patches import PathPatch

    disp = _as_display(obj)
    L = float(disp["L"]) if L is None else float(L)
    path = front_path(disp, L)
    ax = _new_ax(ax)
    ax.set_facecolor(background)
    patch = PathPatch(path, facecolor=color, edgecolor="none", lw=0, **kwargs)
    ax.add_artist(patch)  # not add_patch: its data-limit update walks every segment
    ax.set_xlim(0, L)
    ax.set_ylim(0, L)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title is not None:
        ax.set_title(title)
    return patch


def plot_field(snapshot: dict, ax=None, L=None, title=None, **kwargs):
    """A continuum density field ``n`` (white n = 1, black n = 0), as in the paper's Fig. 2.

    Parameters
    ----------
    snapshot : dict
        ``field`` (N, N) with ``field[i, j]`` at ``(i L/N, j L/N)``, and ``L`` (or pass ``L``).
    ax : Axes, optional
    L : float, optional
    title : str, optional
    **kwargs
        Passed to ``imshow``.

    Returns
    -------
    matplotlib.image.AxesImage
    """
    n = np.asarray(snapshot["field"], float)
    L = float(snapshot["L"]) if L is None else float(L)
    ax = _new_ax(ax)
    kw = {"cmap": "gray", "vmin": 0.0, "vmax": 1.0, "interpolation": "bilinear"}
    kw.update(kwargs)
    img = ax.imshow(n.T, origin="lower", extent=(0, L, 0, L), **kw)
    ax.set_xticks([])
    ax.set_yticks([])
    if title is not None:
        ax.set_title(title)
    return img


def plot_snapshot(snapshot: dict, ax=None, L=None, **kwargs):
    """:func:`plot_front` for a stored snapshot (or :func:`plot_field` for a continuum one),
    titled with its time."""
    t = float(snapshot.get("t", math.nan))
    title = kwargs.pop("title", f"t = {t:.4g}")
    if "field" in snapshot:
        return plot_field(snapshot, ax=ax, L=L, title=title, **kwargs)
    return plot_front(snapshot, ax=ax, L=L, title=title, **kwargs)


def plot_snapshots(snapshots, L=None, ncols=3, panel_size=2.6):
    """A Fig.-2-style panel figure: one :func:`plot_snapshot` per snapshot.

    Parameters
    ----------
    snapshots : sequence of dict
    L : float, optional
    ncols : int
    panel_size : float
        Inches per panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    snapshots = list(snapshots)
    if not snapshots:
        raise ValueError("snapshots is empty; need at least one snapshot to draw")
    n = len(snapshots)
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel_size * ncols, panel_size * nrows + 0.3))
    axes = np.atleast_1d(axes).ravel()
    for ax, s, letter in zip(axes, snapshots, "abcdefghijklmnopqrstuvwxyz"):
        plot_snapshot(s, ax=ax, L=L, title=f"({letter}) t = {float(s['t']):.4g}")
    for ax in axes[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------- series
_VANISH_KINDS = ("vanish", "hole_vanish")


def single_cluster_ng(params, closure, series=None) -> float | None:
    r"""Gas density at which a single round cluster coexists with the gas.

    Reservoir closure: :math:`n_g = \varepsilon - \pi R_s^2/L^2` with :math:`R_s` the stable
    equilibrium radius (None when no single cluster can coexist). Area closure: the one cluster
    holding the whole area :math:`A` (from ``series["area"][0]``) has
    :math:`n_g = n_g^{eq} + 1/(\mu\sqrt{A/\pi})`.
    """
    if closure == "reservoir":
        radii = params.equilibrium_radii()
        if len(radii) < 2:
            return None
        return params.eps - math.pi * radii[-1] ** 2 / params.box_area
    if closure == "area" and series is not None and np.size(series.get("area", [])):
        A = float(np.asarray(series["area"])[0])
        if A > 0:
            return params.ng_eq + 1.0 / (params.mu * math.sqrt(A / math.pi))
    return None


def plot_ng(
    series: dict,
    events=None,
    params=None,
    ax=None,
    log_t=None,
    closure=None,
    continuum=None,
    max_marks=500,
    **kwargs,
):
    """n_g(t) with cluster disappearances marked (paper Fig. 1).

    Parameters
    ----------
    series : dict
        Columns ``t`` and ``ng`` (e.g. :meth:`sharpfront.storage.RunFolder.read_series`).
    events : EventLog, optional
        Vanishing events (``vanish``, ``hole_vanish``) are marked as ticks on the curve (when
        there are at most ``max_marks`` of them; else only counted in the legend).
    params : Params, optional
        Draws the area-rule value ``ng_eq``.
    ax : Axes, optional
    log_t : bool, optional
        Logarithmic time axis (default: when the times span more than two decades).
    closure : {"area", "reservoir"}, optional
        With ``params``: also draws the single-cluster coexistence value
        (:func:`single_cluster_ng`), which n_g approaches at late times (paper Fig. 1).
    continuum : dict, optional
        ``t`` and ``ng`` of a continuum run that preceded the sharp-interface one (the
        ``continuum`` generator), drawn dashed.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = _new_ax(ax, (6, 4))
    t, ng = np.asarray(series["t"], float), np.asarray(series["ng"], float)
    if continuum is not None and np.size(continuum["t"]):
        ct, cg = np.asarray(continuum["t"], float), np.asarray(continuum["ng"], float)
        ax.plot(ct, cg, "--", color="0.35", lw=1.0, label=r"$n_g(t)$, continuum")
    (line,) = ax.plot(t, ng, lw=1.2, label=r"$n_g(t)$", **kwargs)
    if events is not None and len(events):
        te = np.array([ti for ti, k in zip(events.time, events.kind) if k in _VANISH_KINDS])
        if te.size and t.size and te.size <= max_marks:
            ye = np.interp(te, t, ng)
            ax.plot(te, ye, "|", ms=6, color="C3", alpha=0.6, label=f"disappearances ({te.size})")
        elif te.size:
            ax.plot([], [], " ", label=f"{te.size} disappearances (not marked)")
    pos = t[t > 0]
    if continuum is not None and np.size(continuum["t"]):
        pos = np.concatenate([np.asarray(continuum["t"], float)[1:], pos])
    if log_t is None:
        log_t = pos.size > 2 and pos[-1] / pos[0] > 100
    if log_t:
        ax.set_xscale("log")
    if params is not None:
        ax.axhline(params.ng_eq, color="0.5", ls="--", lw=1, label=r"$n_g^{eq}$")
        ng1 = single_cluster_ng(params, closure, series)
        if ng1 is not None:
            ax.axhline(ng1, color="C2", ls=":", lw=1.2, label="one cluster")
    ax.set_xlabel("t")
    ax.set_ylabel(r"$n_g$")
    ax.legend(loc="best", fontsize=8)
    return line


def fit_power_law(t, y, t_min=None, t_max=None) -> tuple[float, float]:
    r"""Least-squares fit :math:`y = a\,t^{b}` in log-log over ``t_min <= t <= t_max``.

    Returns
    -------
    (b, a) : tuple of float
        Exponent and prefactor; ``(nan, nan)`` with fewer than 3 usable points.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    m = (t > 0) & (y > 0) & np.isfinite(y)
    if t_min is not None:
        m &= t >= t_min
    if t_max is not None:
        m &= t <= t_max
    if m.sum() < 3:
        return math.nan, math.nan
    b, loga = np.polyfit(np.log(t[m]), np.log(y[m]), 1)
    return float(b), float(math.exp(loga))


def _fit_window(series: dict, min_clusters: int):
    """The scaling window: after the cluster count fell to a quarter of its initial value
    (the transient from the initial distribution is over), while >= ``min_clusters`` remain."""
    t = np.asarray(series["t"], float)
    n = np.asarray(series["clusters"], float)
    if n.size == 0:
        return None, None
    ok = (t > 0) & (n >= min_clusters) & (n <= 0.25 * n[0])
    if ok.sum() < 3:
        return None, None
    tt = t[ok]
    return tt[0], tt[-1]


def _plot_loglog(series, key, label, ax, min_clusters, expected, **kwargs):
    ax = _new_ax(ax, (5, 4))
    t, y = np.asarray(series["t"], float), np.asarray(series[key], float)
    m = (t > 0) & (y > 0)
    (line,) = ax.loglog(t[m], y[m], ".", ms=3, label=label, **kwargs)
    line.fitted_exponent = line.fitted_prefactor = math.nan  # no scaling window (yet)
    lo, hi = _fit_window(series, min_clusters)
    if lo is not None:
        b, a = fit_power_law(t, y, lo, hi)
        if math.isfinite(b):
            tf = np.geomspace(lo, hi, 20)
            ax.loglog(tf, a * tf**b, "-", color="C3", lw=1.5, label=f"fit: exponent {b:.3f}")
            line.fitted_exponent = b
            line.fitted_prefactor = a
    ax.set_title(f"expected exponent {expected}", fontsize=9)
    ax.set_xlabel("t")
    ax.set_ylabel(label)
    ax.legend(loc="best", fontsize=8)
    return line


def plot_cluster_count(series: dict, ax=None, min_clusters=10, **kwargs):
    """Log-log number of clusters against t with the fitted exponent (expected -1).

    The fit uses the times after the count fell to a quarter of its initial value and while at
    least ``min_clusters`` clusters remain (the scaling regime, if the run reached it).
    The returned ``Line2D`` carries ``fitted_exponent`` and ``fitted_prefactor`` (NaN when the
    run has no scaling window).
    """
    return _plot_loglog(series, "clusters", "clusters", ax, min_clusters, "-1", **kwargs)


def plot_mean_radius(series: dict, ax=None, min_clusters=10, **kwargs):
    """Log-log mean cluster radius against t with the fitted exponent (expected 1/2)."""
    return _plot_loglog(series, "mean_radius", "mean radius", ax, min_clusters, "1/2", **kwargs)


def wagner_2d(u) -> np.ndarray:
    r"""Self-similar size distribution of 2-D interface-controlled ripening (area conserved).

    .. math:: P(u) = c\,u\,(2-u)^{-4}\exp\!\left(-\frac{2u}{2-u}\right),\quad 0\le u<2,

    zero for ``u >= 2``, with ``u = R/<R>`` and ``c`` such that :math:`\int_0^2 P\,du = 1`
    (then :math:`\int_0^2 u P\,du = 1` too: the mean radius is the critical radius).

    Parameters
    ----------
    u : array_like
        Scaled radii.

    Returns
    -------
    ndarray
        :math:`P(u)`, same shape as ``u``.
    """
    u = np.asarray(u, float)
    out = np.zeros_like(u)
    m = (u >= 0) & (u < 2)
    v = u[m]
    with np.errstate(over="ignore", under="ignore"):
        out[m] = v * (2 - v) ** -4.0 * np.exp(-2 * v / (2 - v))
    return out * _WAGNER_NORM


def _wagner_norm() -> float:
    # Gauss-Legendre on [0, 2): the integrand is smooth and vanishes to all orders at u = 2.
    x, w = np.polynomial.legendre.leggauss(200)
    u = 1.0 + x
    f = u * (2 - u) ** -4.0 * np.exp(-2 * u / (2 - u))
    return 1.0 / float(np.sum(w * f))


_WAGNER_NORM = _wagner_norm()


def plot_size_distribution(radii, ax=None, bins=24, theory=True, **kwargs):
    """Histogram of ``u = R/<R>`` (density) against :func:`wagner_2d`.

    Parameters
    ----------
    radii : array_like, shape (N,)
        Cluster radii (positive).
    ax : Axes, optional
    bins : int
    theory : bool
        Overlay the self-similar theory.

    Returns
    -------
    matplotlib.container.BarContainer
    """
    r = np.asarray(radii, float).ravel()
    r = r[r > 0]
    if r.size == 0:
        raise ValueError("radii has no positive entries; need at least one cluster")
    ax = _new_ax(ax, (5, 4))
    u = r / r.mean()
    _, _, bars = ax.hist(
        u, bins=bins, range=(0, max(2.2, u.max())), density=True, alpha=0.6,
        label=f"N = {r.size}", **kwargs,
    )  # fmt: skip
    if theory:
        uu = np.linspace(0, 2, 400)
        ax.plot(uu, wagner_2d(uu), "k-", lw=1.5, label="self-similar theory")
    ax.set_xlabel(r"$R/\langle R\rangle$")
    ax.set_ylabel("density")
    ax.legend(loc="best", fontsize=8)
    return bars


# ---------------------------------------------------------------------------------------- runs
def _snapshot_radii(snap: dict) -> np.ndarray:
    """Cluster radii of a snapshot: circle clusters plus equivalent radii of CCW loops."""
    out = []
    if snap.get("circle_radii") is not None and np.size(snap["circle_radii"]):
        r = np.asarray(snap["circle_radii"], float)
        s = np.asarray(snap.get("circle_sign", np.ones(r.size)))
        out.append(r[s > 0])
    off = np.asarray(snap.get("front_offsets", np.zeros(1, np.int64)))
    if off.size > 1:
        from .front import FrontState

        fs = FrontState(
            snap["front_points"], off, float(snap["L"]), snap.get("front_winding"), None,
            int(snap.get("front_background", 0)),
        )  # fmt: skip
        a = fs.signed_areas()
        closed = np.all(fs.winding == 0, axis=1)
        if fs.background == 0:
            out.append(np.sqrt(a[closed & (a > 0)] / math.pi))
    return np.concatenate(out) if out else np.zeros(0)


def run_summary(series: dict, events=None, min_clusters=10) -> dict:
    """Figures of a run's series: final values and the fitted scaling exponents.

    Returns
    -------
    dict
        ``t_end``, ``ng_end``, ``clusters_start``, ``clusters_end``, ``mean_radius_end``,
        ``n_events`` (by kind), and ``exponent_clusters``, ``exponent_mean_radius`` with their
        ``fit_window`` (as in :func:`plot_cluster_count`; NaN when the run has no scaling
        window).
    """
    t = np.asarray(series["t"], float)
    n = np.asarray(series["clusters"], float)
    lo, hi = _fit_window(series, min_clusters)
    bn = bR = math.nan
    if lo is not None:
        bn = fit_power_law(t, n, lo, hi)[0]
        bR = fit_power_law(t, np.asarray(series["mean_radius"], float), lo, hi)[0]
    kinds = {}
    if events is not None:
        for k in events.kind:
            kinds[k] = kinds.get(k, 0) + 1
    return {
        "t_end": float(t[-1]),
        "ng_end": float(series["ng"][-1]),
        "clusters_start": int(n[0]),
        "clusters_end": int(n[-1]),
        "mean_radius_end": float(series["mean_radius"][-1]),
        "n_events": kinds,
        "exponent_clusters": bn,
        "exponent_mean_radius": bR,
        "fit_window": [math.nan, math.nan] if lo is None else [float(lo), float(hi)],
    }


def _pick_frames(n: int, k: int) -> list[int]:
    if n <= k:
        return list(range(n))
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, k)})


def _panel_snapshots(folder, n_panels, panel_times=None) -> list[dict]:
    """Snapshots for the panel figure: the stored ones nearest to ``panel_times`` (continuum
    fields included), else the continuum fields then evenly spaced output snapshots."""
    cont = folder.continuum_snapshots()
    snaps = folder.list_snapshots()
    if panel_times:
        times = np.concatenate([[float(c["t"]) for c in cont], folder.snapshot_times()])
        if times.size == 0:
            return []
        out, used = [], set()
        for tp in panel_times:
            k = int(np.argmin(np.abs(times - tp)))
            if k in used:
                continue
            used.add(k)
            out.append(cont[k] if k < len(cont) else folder.load_snapshot(k - len(cont)))
        return out
    out = list(cont[: max(0, n_panels - 1)])
    k = n_panels - len(out)
    out += [folder.load_snapshot(i) for i in _pick_frames(len(snaps), k)] if snaps else []
    return out


def plot_run(run_dir, animation=True, max_frames=60, fig_panels=6, panel_times=None) -> list[Path]:
    """Make every figure of a run folder into ``run_dir/plots/``; returns the files written.

    Figures: ``snapshots.png`` (Fig.-2-style panels: the snapshots nearest ``panel_times``,
    default the scene's ``output.panel_times``, else evenly spaced, continuum fields of a
    ``continuum``-generator run first), ``ng.png`` (n_g(t), disappearances marked),
    ``scaling.png`` (cluster count and mean radius, log-log, fitted exponents),
    ``size_distribution.png`` (last snapshot against theory, when it has >= 10 clusters),
    ``final.png`` (the last state), ``summary.json`` (:func:`run_summary`) and the animation (``animation.gif``; ``.mp4`` too when ffmpeg
    is available), skipped with ``animation=False``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from .scenefile import params_from_scene
    from .storage import RunFolder

    folder = RunFolder(run_dir)
    out_dir = folder.path / RunFolder.PLOTS
    out_dir.mkdir(exist_ok=True)
    written = []
    try:
        scene = folder.read_scene()
        params, closure = params_from_scene(scene), scene["model"]["closure"]
        if panel_times is None:
            panel_times = scene["output"]["panel_times"]
    except (OSError, ValueError):
        params, closure = None, None
    series = folder.read_series()
    events = folder.read_events()
    snaps = folder.list_snapshots()
    L = None if params is None else params.L

    def save(fig, name):
        p = out_dir / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)

    sel = _panel_snapshots(folder, fig_panels, panel_times)
    if sel and any(_has_geometry(s) or "field" in s for s in sel):
        save(plot_snapshots(sel, L=L), "snapshots.png")
    if series["t"].size:
        import json

        summary = run_summary(series, events)
        p = out_dir / "summary.json"
        p.write_text(json.dumps(summary, indent=2, allow_nan=True) + "\n")
        written.append(p)
        fig, ax = plt.subplots(figsize=(6, 4))
        cont = None
        cpath = folder.path / "continuum.csv"
        if cpath.exists():
            arr = np.loadtxt(cpath, delimiter=",", skiprows=1, ndmin=2)
            cont = {"t": arr[:, 0], "ng": arr[:, 1]}
        plot_ng(series, events, params, ax=ax, closure=closure, continuum=cont)
        save(fig, "ng.png")
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
        plot_cluster_count(series, ax=a1)
        plot_mean_radius(series, ax=a2)
        fig.tight_layout()
        save(fig, "scaling.png")
    last = None
    try:
        last = folder.load_snapshot("final")
    except FileNotFoundError:
        if snaps:
            last = folder.load_snapshot(-1)
    dist = _distribution_snapshot(folder, series)
    if dist is not None:
        radii = _snapshot_radii(dist)
        if radii.size >= 10:
            fig, ax = plt.subplots(figsize=(5, 4))
            plot_size_distribution(radii, ax=ax)
            ax.set_title(f"t = {float(dist['t']):.4g}", fontsize=9)
            save(fig, "size_distribution.png")
    if last is not None:
        if _has_geometry(last):
            fig, ax = plt.subplots(figsize=(5, 5))
            plot_snapshot(last, ax=ax, L=L)
            fig.tight_layout()
            save(fig, "final.png")
    if animation and snaps:
        written.extend(animate_run(folder.path, max_frames=max_frames))
    return written


def _distribution_snapshot(folder, series):
    """The latest snapshot that still has enough clusters for a histogram: >= 100 (>= 10 when
    the run never had 200)."""
    snaps = folder.list_snapshots()
    if not snaps:
        return None
    n = np.asarray(series["clusters"], float)
    t = np.asarray(series["t"], float)
    if n.size == 0:
        return folder.load_snapshot(-1)
    need = 100 if n.max() >= 200 else 10
    times = folder.snapshot_times()
    counts = np.interp(times, t, n)
    ok = np.flatnonzero(counts >= need)
    return folder.load_snapshot(int(ok[-1]) if ok.size else -1)


def _has_geometry(snap: dict) -> bool:
    off = snap.get("front_offsets")
    has_front = off is not None and np.size(off) > 1
    has_bg = int(snap.get("front_background", 0)) == 1
    has_circles = snap.get("circle_centers") is not None and np.size(snap["circle_centers"]) > 0
    return has_front or has_bg or has_circles


def animate_run(run_dir, path=None, fps=6, max_frames=60, mp4=None) -> list[Path]:
    """Animate a run's snapshots: a GIF (Pillow), and an MP4 when ffmpeg is available.

    Parameters
    ----------
    run_dir : path
    path : path, optional
        GIF file (default ``run_dir/plots/animation.gif``).
    fps : int
    max_frames : int
        At most this many snapshots, evenly chosen.
    mp4 : bool, optional
        Also write MP4; default: when ffmpeg is available.

    Returns
    -------
    list of Path
        The files written (empty when there is nothing to draw).
    """
    import matplotlib.pyplot as plt
    from matplotlib import animation

    from .scenefile import params_from_scene
    from .storage import RunFolder

    folder = RunFolder(run_dir)
    snaps = folder.list_snapshots()
    if not snaps:
        return []
    try:
        L = params_from_scene(folder.read_scene()).L
    except (OSError, ValueError):
        L = None
    cont = folder.continuum_snapshots()[: max_frames // 4]
    frames = [folder.load_snapshot(i) for i in _pick_frames(len(snaps), max_frames - len(cont))]
    frames = cont + [f for f in frames if _has_geometry(f)]
    if not frames:
        return []
    fig, ax = plt.subplots(figsize=(4, 4))

    def draw(k):
        ax.clear()
        s = frames[k]
        plot_snapshot(s, ax=ax, L=L, title=f"t = {float(s['t']):.4g}   n_g = {float(s['ng']):.4f}")
        return ax.get_children()

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), blit=False)
    path = Path(path) if path is not None else folder.path / RunFolder.PLOTS / "animation.gif"
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(path, writer=animation.PillowWriter(fps=fps), dpi=80)
    out = [path]
    if mp4 is None:
        mp4 = animation.writers.is_available("ffmpeg")
    if mp4:
        p4 = path.with_suffix(".mp4")
        anim.save(p4, writer=animation.FFMpegWriter(fps=fps), dpi=100)
        out.append(p4)
    plt.close(fig)
    return out
