r"""Exact and reference solutions of the sharp-interface model (derivations: docs/theory.md).

Interfaces move along the precipitate's outward normal with

.. math:: v_n = \mu\,\delta - K, \qquad \delta = n_g - n_g^{eq},

with one of two closures for :math:`n_g`:

* **reservoir** — :math:`A/L^2 + n_g = \varepsilon`, i.e. :math:`\delta = \Delta - A/L^2`,
  :math:`\Delta = \varepsilon - n_g^{eq}`;
* **area** — :math:`A` fixed, i.e. :math:`\sum \oint v_n\,ds = 0`.

Circles stay circles (the speed depends only on curvature and the global :math:`\delta`, and
centres do not move), so a set of circular clusters (sign :math:`\sigma = +1`, CCW rim) and
circular holes (:math:`\sigma = -1`, CW rim) obeys the ODEs

.. math:: \frac{dr_i}{dt} = \sigma_i\,\mu\delta - \frac1{r_i}, \qquad
          \text{area closure: } \mu\delta = \frac{\sum_i \sigma_i}{\sum_i r_i},\qquad
          \text{reservoir: } \delta = \Delta - \frac{L^2 b + \pi\sum_i\sigma_i r_i^2}{L^2},

(:math:`b` = 1 for a box-filling precipitate around the circles, else 0). They are integrated
here in :math:`s_i = r_i^2`, which is smooth through a vanishing
(:math:`ds/dt = 2\sigma\mu\delta r - 2 \to -2`), with :func:`scipy.integrate.solve_ivp`
(DOP853) and terminal events at :math:`s_i = 0`, default ``rtol = 1e-12``.

Linear stability (decay rates :math:`\lambda`, amplitude :math:`\propto e^{-\lambda t}`):
:func:`circle_mode_rate`, :func:`stripe_mode_rate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .params import Params

__all__ = [
    "CirclesSolution",
    "HoleSolution",
    "area_closure_mu_delta",
    "circle_mode_amplitude",
    "circle_mode_rate",
    "circles",
    "hole_area_closure_exact",
    "hole_in_cluster",
    "single_circle",
    "single_circle_vanish_time",
    "stripe_mode_rate",
    "stripe_width",
    "two_circles",
]

_CLOSURES = ("area", "reservoir")


def _closure(closure: str) -> str:
    if closure not in _CLOSURES:
        raise ValueError(f"closure = {closure!r}; allowed values: 'area' or 'reservoir'")
    return closure


def _params(params) -> Params:
    if not isinstance(params, Params):
        raise TypeError(f"params must be a sharpfront.Params, got {type(params).__name__}")
    return params


def _pos(name: str, x) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number ({name} > 0), got {type(x).__name__}")
    v = float(x)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} = {v!r} is out of range; allowed range: {name} > 0")
    return v


def _mode_int(name: str, k, lo: int = 0) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise TypeError(f"{name} must be an integer >= {lo}, got {type(k).__name__}")
    if int(k) < lo:
        raise ValueError(f"{name} = {int(k)!r} is out of range; allowed range: {name} >= {lo}")
    return int(k)


def area_closure_mu_delta(radii, signs=None) -> float:
    r"""The area-closure multiplier :math:`\mu\delta = \sum_i\sigma_i / \sum_i r_i` for circles.

    Parameters
    ----------
    radii : array_like, shape (k,)
        Radii of the circular interfaces, ``> 0``.
    signs : array_like, shape (k,), optional
        +1 cluster, −1 hole (default all +1, giving :math:`N/\sum R`).

    Returns
    -------
    float
        :math:`\mu(n_g - n_g^{eq})` that makes :math:`\sum_i 2\pi r_i\,(\sigma_i\mu\delta - 1/r_i)
        \sigma_i = 0`, i.e. the total area stationary.
    """
    r = np.asarray(radii, dtype=np.float64)
    s = np.ones_like(r) if signs is None else np.asarray(signs, dtype=np.float64)
    if r.ndim != 1 or r.size == 0 or s.shape != r.shape:
        raise ValueError("radii must be a non-empty 1-D array and signs the same shape")
    if not np.all(np.isfinite(r) & (r > 0)):
        raise ValueError("radii out of range; allowed range: r > 0")
    if not np.all(np.abs(s) == 1):
        raise ValueError("signs must be +1 (cluster) or -1 (hole)")
    return float(np.sum(s) / np.sum(r))


# ---------------------------------------------------------------------------- circle ODEs
@dataclass(frozen=True)
class CirclesSolution:
    r"""Solution of the coupled circle ODEs (see the module docstring).

    Attributes
    ----------
    params : Params
    closure : str
    signs : ndarray, shape (k,)
        +1 cluster, −1 hole.
    background : int
        1 if the precipitate fills the box outside the circles.
    t_end : float
        End of the integration (earlier if every circle vanished, or, under the area closure,
        when no cluster is left).
    vanish_times : ndarray, shape (k,)
        Time circle ``i`` reached radius 0, ``inf`` if it survived to ``t_end``.
    status : str
        ``"finished"`` or ``"all_vanished"``.
    """

    params: Params
    closure: str
    signs: np.ndarray
    background: int
    t_end: float
    vanish_times: np.ndarray
    status: str
    _segments: tuple = field(repr=False, default=())

    def radii(self, t) -> np.ndarray:
        """Radii at the given time(s), shape ``t.shape + (k,)``; 0 after a circle vanished."""
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if np.any(tt < 0) or np.any(tt > self.t_end * (1 + 1e-12)):
            raise ValueError(f"t must lie in [0, t_end = {self.t_end!r}]")
        out = np.zeros(tt.shape + (self.signs.size,))
        for t0, t1, alive, sol in self._segments:
            m = (tt >= t0) & (tt <= t1)
            if np.any(m):
                s = sol(tt[m])
                out[np.ix_(m, alive)] = np.sqrt(np.maximum(s.T, 0.0))
        return out.reshape(np.shape(t) + (self.signs.size,))

    def mu_delta(self, t) -> np.ndarray:
        r"""The driving term :math:`\mu(n_g - n_g^{eq})` at the given time(s)."""
        r = self.radii(t)
        return _mu_delta(r, self.signs, self.params, self.closure, self.background)

    def ng(self, t) -> np.ndarray:
        """Gas density :math:`n_g(t)`."""
        return self.params.ng_eq + self.mu_delta(t) / self.params.mu

    def area(self, t) -> np.ndarray:
        r"""Precipitate area :math:`L^2 b + \pi\sum\sigma_i r_i^2`."""
        r = self.radii(t)
        return self.background * self.params.box_area + math.pi * np.sum(
            self.signs * r * r, axis=-1
        )


def _mu_delta(r, signs, params, closure, background):
    r = np.asarray(r)
    alive = r > 0
    if closure == "area":
        num = np.sum(np.where(alive, signs, 0.0), axis=-1)
        den = np.sum(r, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    A = background * params.box_area + math.pi * np.sum(signs * r * r, axis=-1)
    return params.mu * (params.supersaturation - A / params.box_area)


def circles(
    params,
    radii,
    t_end,
    closure="area",
    signs=None,
    background=0,
    rtol=1e-12,
    atol=None,
) -> CirclesSolution:
    r"""Integrate the coupled ODEs of circular clusters and holes, through every vanishing.

    Parameters
    ----------
    params : Params
    radii : array_like, shape (k,)
        Initial radii, ``> 0``.
    t_end : float
        Final time, ``> 0``.
    closure : {"area", "reservoir"}
    signs : array_like, shape (k,), optional
        +1 cluster (default), −1 hole.
    background : {0, 1}
        1 if the precipitate fills the box around the circles (reservoir area bookkeeping).
    rtol, atol : float, optional
        Tolerances for :func:`scipy.integrate.solve_ivp` (DOP853) on :math:`s = r^2`; ``atol``
        defaults to ``1e-3 * rtol * max(r0)^2``.

    Returns
    -------
    CirclesSolution
        Radii, :math:`n_g` and the vanishing times (located by terminal events on
        :math:`s_i = 0`). Under the area closure the integration stops when no cluster remains
        (:math:`\sum\sigma \le 0` with no hole-filling box makes the multiplier meaningless).

    Notes
    -----
    One terminal event on :math:`\min_i s_i` (continuous), a restart after each vanishing:
    meant as a reference for up to a few hundred circles (200 circles with 170 vanishings take
    ~8 s); :class:`~sharpfront.ensemble.CircleEnsemble` is the production solver.
    This describes circles that stay apart (no merging) and, for holes, the hole inside the
    precipitate; for a hole inside one finite cluster use :func:`hole_in_cluster`, which also
    detects the escape.
    """
    from scipy.integrate import solve_ivp

    p = _params(params)
    closure = _closure(closure)
    t_end = _pos("t_end", t_end)
    r0 = np.asarray(radii, dtype=np.float64).reshape(-1)
    if r0.size == 0 or not np.all(np.isfinite(r0) & (r0 > 0)):
        raise ValueError("radii must be a non-empty array of finite values > 0")
    sg = np.ones_like(r0) if signs is None else np.asarray(signs, dtype=np.float64).reshape(-1)
    if sg.shape != r0.shape or not np.all(np.abs(sg) == 1):
        raise ValueError("signs must be +1 (cluster) or -1 (hole), one per radius")
    if background not in (0, 1) or isinstance(background, bool):
        raise ValueError(f"background = {background!r}; allowed values: 0 or 1")
    if atol is None:
        atol = 1e-3 * rtol * float(np.max(r0)) ** 2
    k = r0.size
    vanish = np.full(k, np.inf)
    alive = np.arange(k)
    s = r0**2
    t = 0.0
    segments = []
    status = "finished"
    while True:
        sa = sg[alive]

        def rhs(_t, y, sa=sa):
            r = np.sqrt(np.maximum(y, 0.0))
            if closure == "area":
                md = np.sum(sa) / np.sum(r)
            else:
                A = background * p.box_area + math.pi * np.sum(sa * np.maximum(y, 0.0))
                md = p.mu * (p.supersaturation - A / p.box_area)
            return 2.0 * (sa * md * r - 1.0)

        def first_vanish(_t, y):  # continuous: the smallest s among the live circles
            return np.min(y)

        first_vanish.terminal = True
        first_vanish.direction = -1
        events = [first_vanish]
        sol = solve_ivp(
            rhs, (t, t_end), s, method="DOP853", rtol=rtol, atol=atol, events=events,
            dense_output=True,
        )  # fmt: skip
        if sol.status == -1:
            raise RuntimeError(f"circle ODE integration failed: {sol.message}")
        t1 = float(sol.t[-1])
        segments.append((t, t1, alive.copy(), sol.sol))
        if sol.status == 0:
            t = t1
            break
        # a circle vanished at t1: drop it (and any other at s <= 0 there)
        y1 = sol.y[:, -1]
        gone = {int(np.argmin(y1))} | {j for j in range(alive.size) if y1[j] <= atol}
        for j in gone:
            vanish[alive[j]] = t1
        keep = [j for j in range(alive.size) if j not in gone]
        alive = alive[keep]
        s = np.maximum(y1[keep], 0.0)
        t = t1
        if alive.size == 0:
            status = "all_vanished"
            break
        if closure == "area" and not (np.sum(sg[alive]) > 0 or background == 1):
            status = "all_vanished"
            break
    return CirclesSolution(p, closure, sg, background, t, vanish, status, tuple(segments))


def single_circle(params, R0, t_end, closure="reservoir", rtol=1e-12) -> CirclesSolution:
    r"""One circular cluster alone in the box.

    Reservoir closure: :math:`dR/dt = \mu(\varepsilon - \pi R^2/L^2 - n_g^{eq}) - 1/R`
    (grows to the stable radius if :math:`R_0` exceeds the unstable one, else vanishes);
    area closure: :math:`R(t) = R_0` exactly.

    Parameters
    ----------
    params : Params
    R0 : float
        Initial radius, ``0 < R0 < L/2``.
    t_end : float
    closure : {"reservoir", "area"}
    rtol : float, optional

    Returns
    -------
    CirclesSolution
        With one circle (``vanish_times[0]`` the vanishing time or ``inf``).
    """
    return circles(params, [_pos("R0", R0)], t_end, closure=closure, rtol=rtol)


def single_circle_vanish_time(params, R0) -> float:
    r"""Vanishing time of one cluster under the reservoir closure, by quadrature.

    .. math:: t_v = \int_0^{R_0} \frac{R\,dR}{\mu\pi R^3/L^2 - \mu\Delta R + 1},

    finite when the cubic is positive on :math:`[0, R_0]` (:math:`R_0` below the unstable
    equilibrium radius); ``inf`` otherwise.
    """
    from scipy.integrate import quad

    p = _params(params)
    R0 = _pos("R0", R0)
    radii = p.equilibrium_radii()
    if radii and R0 >= radii[0]:
        return math.inf
    a = p.mu * math.pi / p.box_area
    b = p.mu * p.supersaturation
    val, _ = quad(
        lambda R: R / (a * R**3 - b * R + 1.0), 0.0, R0, epsabs=0.0, epsrel=1e-13, limit=200
    )
    return float(val)


def two_circles(params, R1, R2, t_end, closure="area", rtol=1e-12) -> CirclesSolution:
    r"""Two competing clusters (Ostwald ripening of a pair), far enough apart not to merge.

    Area closure: :math:`dR_i/dt = 2/(R_1+R_2) - 1/R_i`, so :math:`R_1^2 + R_2^2` is conserved
    and the smaller vanishes; reservoir closure: the coupled ODE with
    :math:`\delta = \Delta - \pi(R_1^2+R_2^2)/L^2`. The vanishing time of the smaller is
    ``sol.vanish_times.min()`` (solve_ivp event, ``rtol = 1e-12``).
    """
    return circles(params, [_pos("R1", R1), _pos("R2", R2)], t_end, closure=closure, rtol=rtol)


# ---------------------------------------------------------------------------- hole in a cluster
@dataclass(frozen=True)
class HoleSolution:
    r"""A circular hole inside a circular cluster.

    Attributes
    ----------
    fate : str
        ``"shrinks"`` (the hole vanished first), ``"escapes"`` (the hole rim touched the
        outer rim, :math:`|d| + r = R`), ``"cluster_vanishes"`` (cannot happen before an
        escape for a hole inside, kept for completeness) or ``"inside"`` (neither by ``t_end``).
    t_event : float
        Time of that event (``inf`` for ``"inside"``).
    offset : float
        Distance :math:`|d|` of the centres.
    """

    fate: str
    t_event: float
    offset: float
    params: Params
    closure: str
    _sol: object = field(repr=False, default=None)
    _t_end: float = field(repr=False, default=0.0)

    def radii(self, t) -> np.ndarray:
        """``(R_outer, r_hole)`` at the given time(s), shape ``t.shape + (2,)``."""
        tt = np.asarray(t, dtype=np.float64)
        if np.any(tt < 0) or np.any(tt > self._t_end * (1 + 1e-12)):
            raise ValueError(f"t must lie in [0, {self._t_end!r}]")
        y = self._sol(np.atleast_1d(tt))
        return np.sqrt(np.maximum(y.T, 0.0)).reshape(tt.shape + (2,))

    def ng(self, t) -> np.ndarray:
        """Gas density :math:`n_g(t)`."""
        r = self.radii(t)
        R, h = r[..., 0], r[..., 1]
        if self.closure == "area":
            md = np.zeros_like(R)  # (1 - 1) / (R + r)
        else:
            A = math.pi * (R * R - h * h)
            md = self.params.mu * (self.params.supersaturation - A / self.params.box_area)
        return self.params.ng_eq + md / self.params.mu


def hole_in_cluster(
    params, R_outer, r_hole, t_end, offset=0.0, closure="reservoir", rtol=1e-12
) -> HoleSolution:
    r"""Fate of a circular hole inside a circular cluster (concentric or off-centre).

    Both rims stay circles with fixed centres while the hole is inside:

    .. math:: \dot R = \mu\delta - 1/R,\qquad \dot r = -\mu\delta - 1/r,

    reservoir: :math:`\delta = \Delta - \pi(R^2 - r^2)/L^2`; area: :math:`\mu\delta = (1-1)/(R+r)
    = 0`, so :math:`R^2 = R_0^2 - 2t`, :math:`r^2 = r_0^2 - 2t` and the hole always shrinks,
    vanishing at :math:`t = r_0^2/2` (:func:`hole_area_closure_exact`). Events: the hole
    vanishes (:math:`r = 0`, "shrinks") or touches the outer rim (:math:`|d| + r = R`,
    "escapes").

    Parameters
    ----------
    params : Params
    R_outer, r_hole : float
        Initial radii, need ``offset + r_hole < R_outer``.
    t_end : float
    offset : float, optional
        Distance of the hole centre from the cluster centre, ``>= 0``.
    closure : {"reservoir", "area"}
    rtol : float, optional

    Returns
    -------
    HoleSolution
    """
    from scipy.integrate import solve_ivp

    p = _params(params)
    closure = _closure(closure)
    R0 = _pos("R_outer", R_outer)
    r0 = _pos("r_hole", r_hole)
    t_end = _pos("t_end", t_end)
    if isinstance(offset, bool) or not isinstance(offset, (int, float, np.integer, np.floating)):
        raise TypeError("offset must be a real number >= 0")
    d = float(offset)
    if not (math.isfinite(d) and d >= 0):
        raise ValueError(f"offset = {d!r} is out of range; allowed range: offset >= 0")
    if not d + r0 < R0:
        raise ValueError(
            f"the hole must start inside: need offset + r_hole < R_outer, got {d + r0!r} >= {R0!r}"
        )

    def md_of(y):
        if closure == "area":
            return 0.0
        A = math.pi * (y[0] - y[1])
        return p.mu * (p.supersaturation - A / p.box_area)

    def rhs(_t, y):
        R, r = math.sqrt(max(y[0], 0.0)), math.sqrt(max(y[1], 0.0))
        md = md_of(y)
        return [2.0 * (md * R - 1.0), 2.0 * (-md * r - 1.0)]

    def vanish(_t, y):
        return y[1]

    def escape(_t, y):
        return math.sqrt(max(y[0], 0.0)) - math.sqrt(max(y[1], 0.0)) - d

    for ev in (vanish, escape):
        ev.terminal = True
        ev.direction = -1
    atol = 1e-3 * rtol * R0 * R0
    sol = solve_ivp(
        rhs, (0.0, t_end), [R0 * R0, r0 * r0], method="DOP853", rtol=rtol, atol=atol,
        events=[vanish, escape], dense_output=True,
    )  # fmt: skip
    if sol.status == -1:
        raise RuntimeError(f"hole ODE integration failed: {sol.message}")
    t1 = float(sol.t[-1])
    if sol.status == 0:
        fate, tev = "inside", math.inf
    elif sol.t_events[0].size:
        fate, tev = "shrinks", float(sol.t_events[0][0])
    else:
        fate, tev = "escapes", float(sol.t_events[1][0])
    return HoleSolution(fate, tev, d, p, closure, sol.sol, t1)


def hole_area_closure_exact(R_outer, r_hole, t) -> tuple[np.ndarray, np.ndarray]:
    r"""Closed form of the annulus under the area closure: :math:`R^2 = R_0^2 - 2t`,
    :math:`r^2 = r_0^2 - 2t` for :math:`t \le r_0^2/2` (the hole vanishes then)."""
    R0, r0 = _pos("R_outer", R_outer), _pos("r_hole", r_hole)
    t = np.asarray(t, dtype=np.float64)
    if np.any(t < 0) or np.any(t > 0.5 * r0 * r0):
        raise ValueError(f"t must lie in [0, r_hole^2 / 2 = {0.5 * r0 * r0!r}]")
    return np.sqrt(R0 * R0 - 2 * t), np.sqrt(np.maximum(r0 * r0 - 2 * t, 0.0))


# ---------------------------------------------------------------------------- linear stability
def circle_mode_rate(k, R, closure="area", params=None) -> float:
    r"""Linear decay rate :math:`\lambda` of the mode :math:`r = R + a\cos k\theta`, :math:`a\propto e^{-\lambda t}`.

    The curvature of :math:`r = R + \rho(\theta)` is :math:`K = 1/R - (\rho + \rho'')/R^2 +
    O(\rho^2)`, and modes :math:`k \ge 1` leave the area (hence :math:`\delta`) unchanged at
    first order, so

    .. math:: \lambda_k = \frac{k^2 - 1}{R^2}\quad (k \ge 1;\ k = 1 \text{ is a translation}),

    under either closure. The radial mode :math:`k = 0` is frozen by the area closure
    (ValueError) and, under the reservoir closure at an equilibrium radius :math:`R`,

    .. math:: \lambda_0 = -\frac{d}{dR}\Bigl[\mu\Bigl(\Delta - \frac{\pi R^2}{L^2}\Bigr) - \frac1R\Bigr]
              = \frac{2\pi\mu R}{L^2} - \frac1{R^2},

    positive (stable) iff :math:`R > R_{min} = (L^2/2\pi\mu)^{1/3}`.

    Parameters
    ----------
    k : int
        Mode number, ``>= 0``.
    R : float
        Circle radius, ``> 0`` (for ``k = 0``, an equilibrium radius of ``params``).
    closure : {"area", "reservoir"}
    params : Params, optional
        Needed for ``k = 0`` under the reservoir closure.

    Returns
    -------
    float
        :math:`\lambda` (negative: growing).
    """
    k = _mode_int("k", k)
    R = _pos("R", R)
    closure = _closure(closure)
    if k >= 1:
        return (k * k - 1.0) / (R * R)
    if closure == "area":
        raise ValueError(
            "k = 0 (a change of radius) is not a free mode under the area closure: the area "
            "is fixed; allowed: k >= 1, or closure='reservoir'"
        )
    p = _params(params)
    return 2.0 * math.pi * p.mu * R / p.box_area - 1.0 / (R * R)


def circle_mode_amplitude(params, R0, k, t, closure="area") -> np.ndarray:
    r"""Amplitude ratio :math:`a(t)/a(0)` of mode :math:`k \ge 1` on a circle whose radius evolves.

    .. math:: \frac{a(t)}{a(0)} = \exp\Bigl(-(k^2-1)\int_0^t \frac{d\tau}{R(\tau)^2}\Bigr),

    with :math:`R(t)` from :func:`single_circle` (constant under the area closure). Valid
    while the circle exists.

    Parameters
    ----------
    params : Params
    R0 : float
    k : int
        ``>= 1``.
    t : array_like
        Times ``>= 0``.
    closure : {"area", "reservoir"}

    Returns
    -------
    ndarray
        Same shape as ``t``.
    """
    from scipy.integrate import solve_ivp

    p = _params(params)
    R0 = _pos("R0", R0)
    k = _mode_int("k", k, 1)
    closure = _closure(closure)
    tt = np.asarray(t, dtype=np.float64)
    if np.any(tt < 0) or not np.all(np.isfinite(tt)):
        raise ValueError("t must be finite and >= 0")
    if closure == "area" or k == 1:
        return np.exp(-(k * k - 1.0) * tt / (R0 * R0))
    t_end = float(tt.max()) if tt.size else 0.0
    if t_end == 0.0:
        return np.ones_like(tt)
    sol = single_circle(p, R0, t_end, closure=closure)
    if np.isfinite(sol.vanish_times[0]):
        raise ValueError(f"the circle vanishes at t = {sol.vanish_times[0]!r} < max(t)")

    def rhs(_t, y):
        R = sol.radii(min(_t, t_end))[0]
        return [-(k * k - 1.0) / (R * R)]

    ts = np.unique(tt.reshape(-1))
    res = solve_ivp(rhs, (0.0, t_end), [0.0], t_eval=ts, rtol=1e-11, atol=1e-13, method="DOP853")
    return np.exp(np.interp(tt, res.t, res.y[0]))


def stripe_mode_rate(q, L, closure="area", params=None, mode="width") -> float:
    r"""Linear decay rate of a modulation of wavenumber :math:`2\pi q/L` on a stripe's rim.

    A rim :math:`y = h(x, t)` moves with :math:`h_t = \mu\delta + h_{xx}` at first order, so
    for :math:`q \ge 1` (zero mean, no change of area or of :math:`\delta`)

    .. math:: \lambda_q = (2\pi q/L)^2

    under either closure, for each rim independently (sinuous or varicose alike). For
    :math:`q = 0`: ``mode="shift"`` (both rims displaced together) has :math:`\lambda = 0`;
    ``mode="width"`` (a change of width) is frozen by the area closure (ValueError) and under
    the reservoir closure relaxes with :math:`\dot w = 2\mu(\Delta - w/L)`, i.e.
    :math:`\lambda_0 = 2\mu/L` (:func:`stripe_width`).

    Parameters
    ----------
    q : int
        ``>= 0``.
    L : float
        Box side (the rim's length).
    closure : {"area", "reservoir"}
    params : Params, optional
        Needed for ``q = 0``, ``mode="width"``, reservoir closure.
    mode : {"width", "shift"}
        Only used for ``q = 0``.

    Returns
    -------
    float
    """
    q = _mode_int("q", q)
    L = _pos("L", L)
    closure = _closure(closure)
    if mode not in ("width", "shift"):
        raise ValueError(f"mode = {mode!r}; allowed values: 'width' or 'shift'")
    if q >= 1:
        return (2.0 * math.pi * q / L) ** 2
    if mode == "shift":
        return 0.0
    if closure == "area":
        raise ValueError(
            "q = 0 with mode='width' is not a free mode under the area closure (the area is "
            "fixed); allowed: q >= 1, mode='shift', or closure='reservoir'"
        )
    p = _params(params)
    if abs(p.L - L) > 1e-12 * L:
        raise ValueError(f"L = {L!r} differs from params.L = {p.L!r}")
    return 2.0 * p.mu / L


def stripe_width(params, w0, t, closure="reservoir") -> np.ndarray:
    r"""Width of a flat stripe: exact, also far from equilibrium.

    Both rims are straight (:math:`K = 0`) and move outward at :math:`\mu\delta`; reservoir:
    :math:`\dot w = 2\mu(\Delta - w/L)`, so

    .. math:: w(t) = L\Delta + (w_0 - L\Delta)\,e^{-2\mu t/L};

    area closure: :math:`\sum\oint K\,ds = 0` for wrapping rims, so :math:`\delta = 0` and
    :math:`w = w_0` (for any rim shape, not only flat).
    """
    p = _params(params)
    w0 = _pos("w0", w0)
    if not w0 < p.L:
        raise ValueError(f"w0 = {w0!r} is out of range; allowed range: 0 < w0 < L = {p.L!r}")
    closure = _closure(closure)
    tt = np.asarray(t, dtype=np.float64)
    if closure == "area":
        return np.full_like(tt, w0)
    weq = p.L * p.supersaturation
    return weq + (w0 - weq) * np.exp(-2.0 * p.mu * tt / p.L)
