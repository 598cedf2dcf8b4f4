r"""Continuum (Ginzburg–Landau) model of the paper, solved pseudo-spectrally on a periodic grid.

.. math::

    \frac{\partial n}{\partial t} = \nabla^2 n + \frac{1}{e^2}\,
        \phi\bigl(n,\; n_g^{eq} + e\,(n_g - n_g^{eq})\bigr),\qquad
    \frac{1}{L^d}\int n\,d^dx + n_g = \varepsilon,

with :math:`\phi = (n-n_*)\,n` for :math:`n \le n_*` and :math:`\phi = (n-n_*)\,C n_g (1-n)` for
:math:`n \ge n_*`. ``e = width_scale = 1`` is the paper's equation; ``e < 1`` is a rescaled model
with the same sharp-interface limit :math:`v_n = \mu (n_g - n_g^{eq}) - K` and an interface width
proportional to ``e`` (docs/continuum.md).

Scheme: semi-implicit pseudo-spectral — the Laplacian implicit, the reaction explicit — with the
variable-step IMEX-BDF2 (SBDF2) formula (default) or IMEX-Euler. Grid convention: ``n[i, j]`` is
the value at ``x = i dx, y = j dx``, ``dx = L / N`` (``indexing="ij"``).

The explicit reaction makes the scheme fail *silently* (no blow-up, a wrong dilute density and a
wrong :math:`n_g`) once :math:`\lambda\,\Delta t` exceeds about 1, where :math:`\lambda` is the
largest :math:`|\partial\phi/\partial n|/e^2` met by the field; the step rule keeps
:math:`\lambda\,\Delta t \le` ``dt_safety`` (default 0.25) and the run loop re-checks it before
every step with the actual field range and :math:`n_g`, halving the step when needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .events import EventLog
from .params import Params

__all__ = [
    "MAX_STIFFNESS_DT",
    "ModelParams",
    "ContinuumOptions",
    "ContinuumResult",
    "ContinuumSolver",
    "circle_field",
    "front_extent",
    "front_profile",
    "initial_upquench",
    "planar_front_speed",
    "reaction",
    "reaction_stiffness",
    "slab_field",
]

#: Largest allowed :math:`\lambda\,\Delta t` (reaction stiffness times step). SBDF2's explicit
#: part is linearly stable up to 4/3 on the negative real axis; beyond about 1 the nonlinear
#: scheme can lock into a wrong state without blowing up (docs/continuum.md §3).
MAX_STIFFNESS_DT = 1.0

_SCHEMES = ("imex-bdf2", "imex-euler")


# ---------------------------------------------------------------------------- model parameters
@dataclass(frozen=True)
class ModelParams:
    r"""Parameters of the continuum model where :class:`~sharpfront.Params` would refuse them.

    :class:`~sharpfront.Params` insists on two-phase coexistence (``eps > ng_eq``), which the
    sharp-interface model needs; the continuum model is defined for any ``0 < eps < 1``, and a
    scan across the coexistence window (validation/coexistence_window.py) needs exactly the cases
    without coexistence. Every solver function accepts either class.

    Parameters
    ----------
    n_star : float
        ``0 < n_star < 1``.
    C : float
        ``C > 0``.
    eps : float
        ``0 < eps < 1``.
    L : float
        ``L > 0``.
    """

    n_star: float
    C: float
    eps: float
    L: float

    def __post_init__(self):
        for name, lo, hi in (("n_star", 0.0, 1.0), ("C", 0.0, math.inf), ("eps", 0.0, 1.0)):
            x = float(getattr(self, name))
            if not (math.isfinite(x) and lo < x < hi):
                raise ValueError(
                    f"{name} = {x!r} is out of range; allowed range: {lo} < {name} < {hi}"
                )
            object.__setattr__(self, name, x)
        L = float(self.L)
        if not (math.isfinite(L) and L > 0):
            raise ValueError(f"L = {L!r} is out of range; allowed range: L > 0")
        object.__setattr__(self, "L", L)

    @classmethod
    def from_physical(cls, force_ratio: float, b: float, C: float, eps: float, L: float):
        r""":math:`n_* = (1 - mg/F_0)/b`; needs ``1 < force_ratio`` and ``n_star < 1``."""
        r = float(force_ratio)
        if not (math.isfinite(r) and r > 1.0):
            raise ValueError(f"force_ratio = {r!r} is out of range; allowed range: force_ratio > 1")
        b = float(b)
        if not (math.isfinite(b) and b > 0):
            raise ValueError(f"b = {b!r} is out of range; allowed range: b > 0")
        return cls(n_star=(1.0 - 1.0 / r) / b, C=C, eps=eps, L=L)

    def replace(self, **changes):
        """Copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)

    @property
    def ng_eq(self) -> float:
        r""":math:`n_*^3 / (C (1-n_*)^3)`."""
        return self.n_star**3 / (self.C * (1.0 - self.n_star) ** 3)

    @property
    def mu(self) -> float:
        r""":math:`\nu C (1-n_*)^3 / n_*^{3/2}`."""
        from .params import NU

        return NU * self.C * (1.0 - self.n_star) ** 3 / self.n_star**1.5


def _check_params(params):
    if not isinstance(params, (Params, ModelParams)):
        raise TypeError(
            f"params must be a sharpfront.Params or continuum.ModelParams, got {type(params).__name__}"
        )
    return params


# ---------------------------------------------------------------------------- reaction term
def _effective_ng(params: Params, ng, width_scale: float):
    return params.ng_eq + width_scale * (ng - params.ng_eq)


def reaction(n, ng, params: Params, width_scale: float = 1.0):
    r"""The reaction term :math:`\phi(n, g)/e^2` of the (rescaled) model, elementwise.

    Parameters
    ----------
    n : array_like
        Precipitate density, any shape.
    ng : float
        Gas density :math:`n_g`.
    params : Params
    width_scale : float
        ``e``; the gas density enters as :math:`g = n_g^{eq} + e (n_g - n_g^{eq})`.

    Returns
    -------
    ndarray, same shape as ``n``

    Notes
    -----
    .. math:: \phi(n, g) = (n - n_*) \begin{cases} n & n \le n_* \\ C g (1-n) & n > n_* \end{cases}
    """
    n = np.asarray(n, dtype=np.float64)
    ns = params.n_star
    g = _effective_ng(params, float(ng), width_scale)
    d = n - ns
    out = np.where(n <= ns, d * n, d * (params.C * g) * (1.0 - n))
    if width_scale != 1.0:
        out = out / (width_scale * width_scale)
    return out


def reaction_stiffness(params: Params, ng: float, width_scale: float = 1.0, n_range=(0.0, 1.0)):
    r"""Largest :math:`|\partial\phi/\partial n| / e^2` for ``n`` in ``n_range`` at gas density ``ng``.

    .. math:: \partial_n\phi = 2n - n_* \;(n \le n_*),\qquad C g\,(1 + n_* - 2n) \;(n > n_*)

    Returns
    -------
    float
        The stiffness :math:`\lambda`; the explicit reaction needs :math:`\lambda\,\Delta t`
        below :data:`MAX_STIFFNESS_DT`.
    """
    lo, hi = float(n_range[0]), float(n_range[1])
    if not lo <= hi:
        raise ValueError(f"n_range = {n_range!r}; need n_range[0] <= n_range[1]")
    ns = params.n_star
    g = _effective_ng(params, float(ng), width_scale)
    s = 0.0
    # Dilute branch: |2n - n*| on [lo, min(hi, n*)], extremes at the ends.
    if lo <= ns:
        a, b = lo, min(hi, ns)
        s = max(s, abs(2 * a - ns), abs(2 * b - ns))
    # Dense branch: C|g| |1 + n* - 2n| on [max(lo, n*), hi].
    if hi >= ns:
        a, b = max(lo, ns), hi
        cg = params.C * abs(g)
        s = max(s, cg * abs(1 + ns - 2 * a), cg * abs(1 + ns - 2 * b))
    return s / (width_scale * width_scale)


# ---------------------------------------------------------------------------- initial conditions
def _potential(n, params: Params, g: float):
    r""":math:`\Phi(n) = \int_0^n \phi(s, g)\,ds` (closed form), elementwise."""
    n = np.asarray(n, dtype=np.float64)
    ns = params.n_star
    dil = n**3 / 3.0 - ns * n**2 / 2.0
    phi_s = ns**3 / 3.0 - ns**3 / 2.0

    def F(s):  # antiderivative of (s - ns)(1 - s)
        return -(s**3) / 3.0 + (1 + ns) * s**2 / 2.0 - ns * s

    den = phi_s + params.C * g * (F(n) - F(ns))
    return np.where(n <= ns, dil, den)


def front_profile(params: Params, x, width_scale: float = 1.0):
    r"""The exact stationary 1-D front at :math:`n_g = n_g^{eq}`, evaluated at signed distance ``x``.

    The profile solves :math:`n_{xx} + \phi(n, n_g^{eq}) = 0`, i.e.
    :math:`n_x = -\sqrt{-2\Phi(n)}` with :math:`\Phi(n) = \int_0^n \phi\,ds` (the area rule makes
    :math:`\Phi(1) = 0`); :math:`n(0) = 1/2`, :math:`n \to 1` for :math:`x \to -\infty` (inside the
    precipitate) and :math:`n \to 0` for :math:`x \to +\infty`. With ``width_scale = e`` the
    profile is :math:`n(x/e)`.

    Parameters
    ----------
    params : Params
    x : array_like
        Signed distance from the ``n = 1/2`` level, positive on the dilute side.
    width_scale : float

    Returns
    -------
    ndarray, same shape as ``x``
    """
    from scipy.integrate import solve_ivp

    e = _check_width_scale(width_scale)
    x = np.asarray(x, dtype=np.float64) / e
    g = params.ng_eq
    ns = params.n_star
    k_dil = math.sqrt(ns)  # n ~ exp(-k_dil x) for x -> +inf
    k_den = math.sqrt(params.C * g * (1.0 - ns))  # 1 - n ~ exp(k_den x) for x -> -inf

    def rhs(_x, y):
        return [-math.sqrt(max(-2.0 * float(_potential(y[0], params, g)), 0.0))]

    xmax = 40.0 / k_dil
    xmin = -40.0 / k_den
    up = solve_ivp(rhs, (0.0, xmax), [0.5], rtol=1e-11, atol=1e-14, dense_output=True)
    dn = solve_ivp(rhs, (0.0, xmin), [0.5], rtol=1e-11, atol=1e-14, dense_output=True)
    out = np.empty_like(x)
    pos = x >= 0
    if pos.any():
        xp = np.minimum(x[pos], xmax)
        out[pos] = up.sol(xp)[0] * np.exp(-k_dil * (x[pos] - xp))
    if not pos.all():
        xn = np.maximum(x[~pos], xmin)
        out[~pos] = 1.0 - (1.0 - dn.sol(xn)[0]) * np.exp(k_den * (x[~pos] - xn))
    return np.clip(out, 0.0, 1.0)


def _grid(L: float, N: int):
    return np.arange(N, dtype=np.float64) * (L / N)


def _periodic_delta(x, c, L):
    return (x - c + 0.5 * L) % L - 0.5 * L


def circle_field(params: Params, N: int, radius: float, center=None, width_scale: float = 1.0):
    r"""A 2-D field holding one round cluster (or, for ``radius < 0``, nothing is allowed).

    :math:`n(\mathbf x) = n_{front}(|\mathbf x - \mathbf c| - R)` with the exact planar profile
    :func:`front_profile` and the minimal-image distance on the torus.

    Parameters
    ----------
    params : Params
    N : int
        Grid points per side.
    radius : float
        Cluster radius ``R > 0`` (the ``n = 1/2`` level), ``R < L/2``.
    center : (float, float), optional
        Default: the box centre.
    width_scale : float

    Returns
    -------
    ndarray, shape (N, N)
    """
    N = _check_N(N)
    L = params.L
    R = float(radius)
    if not (math.isfinite(R) and 0.0 < R < 0.5 * L):
        raise ValueError(f"radius = {radius!r} is out of range; allowed range: 0 < radius < L/2")
    c = (0.5 * L, 0.5 * L) if center is None else (float(center[0]), float(center[1]))
    x = _grid(L, N)
    dxs = _periodic_delta(x, c[0], L)[:, None]
    dys = _periodic_delta(x, c[1], L)[None, :]
    r = np.hypot(dxs, dys)
    return front_profile(params, r - R, width_scale)


def slab_field(
    params: Params, N: int, width: float, center=None, dim: int = 1, width_scale: float = 1.0
):
    r"""A slab of precipitate of the given width (1-D; or a stripe along y in 2-D).

    :math:`n(x) = n_{front}(|x - c| - w/2)` with the minimal-image distance.

    Returns
    -------
    ndarray, shape (N,) for ``dim = 1`` or (N, N) for ``dim = 2``
    """
    N = _check_N(N)
    L = params.L
    w = float(width)
    if not (math.isfinite(w) and 0.0 < w < L):
        raise ValueError(f"width = {width!r} is out of range; allowed range: 0 < width < L")
    c = 0.5 * L if center is None else float(center)
    x = _grid(L, N)
    prof = front_profile(params, np.abs(_periodic_delta(x, c, L)) - 0.5 * w, width_scale)
    if dim == 1:
        return prof
    if dim == 2:
        return np.repeat(prof[:, None], N, axis=1)
    raise ValueError(f"dim = {dim!r}; allowed values: 1 or 2")


def initial_upquench(
    params: Params,
    N: int,
    rng: np.random.Generator,
    mean: float = 0.23,
    amplitude: float = 0.05,
    smoothing: float = 2.0,
    dim: int = 2,
):
    r"""Up-quench initial field: a smoothed random field slightly above :math:`n_*`.

    .. math:: n_0 = \bar n + a\,\xi,\qquad \hat\xi(\mathbf k) \propto \hat w(\mathbf k)\,
              e^{-k^2 s^2/2}

    with white noise ``w`` filtered by a Gaussian of width ``s = smoothing`` (length units) and
    normalised to zero mean and unit standard deviation (white noise alone diffuses away before
    it can seed clusters).

    Parameters
    ----------
    params : Params
    N : int
    rng : numpy.random.Generator
    mean : float
        :math:`\bar n`, ``0 < mean < eps`` (so that :math:`n_g(0) = \varepsilon - \bar n > 0`).
    amplitude : float
        ``a >= 0``.
    smoothing : float
        ``s >= 0``; 0 gives white noise.
    dim : int
        1 or 2.

    Returns
    -------
    ndarray, shape (N,) * dim
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    N = _check_N(N)
    dim = _check_dim(dim)
    mean = float(mean)
    if not (math.isfinite(mean) and 0.0 < mean < params.eps):
        raise ValueError(f"mean = {mean!r} is out of range; allowed range: 0 < mean < eps")
    amplitude = float(amplitude)
    if not (math.isfinite(amplitude) and amplitude >= 0.0):
        raise ValueError(f"amplitude = {amplitude!r}; allowed range: amplitude >= 0")
    smoothing = float(smoothing)
    if not (math.isfinite(smoothing) and smoothing >= 0.0):
        raise ValueError(f"smoothing = {smoothing!r}; allowed range: smoothing >= 0")
    shape = (N,) * dim
    w = rng.standard_normal(shape)
    k2 = _wavenumbers2(params.L, N, dim)
    xi = np.fft.irfftn(
        np.fft.rfftn(w) * np.exp(-0.5 * k2 * smoothing**2), s=shape, axes=tuple(range(dim))
    )
    xi -= xi.mean()
    sd = xi.std()
    if sd > 0:
        xi /= sd
    return mean + amplitude * xi


# ---------------------------------------------------------------------------- validation helpers
def _check_N(N) -> int:
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)):
        raise TypeError(f"N must be an integer (N >= 4, even), got {type(N).__name__}")
    N = int(N)
    if N < 4 or N % 2:
        raise ValueError(f"N = {N!r} is out of range; allowed range: even N >= 4")
    return N


def _check_dim(dim) -> int:
    if dim not in (1, 2) or isinstance(dim, bool):
        raise ValueError(f"dim = {dim!r}; allowed values: 1 or 2")
    return int(dim)


def _check_width_scale(e) -> float:
    e = float(e)
    if not (math.isfinite(e) and 0.0 < e <= 1.0):
        raise ValueError(
            f"width_scale = {e!r} is out of range; allowed range: 0 < width_scale <= 1"
        )
    return e


def _wavenumbers2(L: float, N: int, dim: int) -> np.ndarray:
    """|k|^2 on the rfftn grid, shape (N,)*(dim-1) + (N//2+1,)."""
    k = 2.0 * np.pi * np.fft.fftfreq(N, d=L / N)
    kr = 2.0 * np.pi * np.fft.rfftfreq(N, d=L / N)
    if dim == 1:
        return kr**2
    return k[:, None] ** 2 + kr[None, :] ** 2


# ---------------------------------------------------------------------------- options and result
@dataclass(frozen=True)
class ContinuumOptions:
    r"""Numerical options of :class:`ContinuumSolver`.

    Parameters
    ----------
    N : int
        Grid points per side (even, ``>= 4``); ``dx = L / N``.
    dim : int
        1 or 2.
    scheme : str
        ``"imex-bdf2"`` (second order, default) or ``"imex-euler"`` (first order).
    dt : float or None
        Nominal step; ``None`` chooses ``dt_safety / lambda_0`` (see :attr:`ContinuumSolver.dt`).
        A given ``dt`` with :math:`\lambda_0\,dt >` :data:`MAX_STIFFNESS_DT` raises ValueError.
    width_scale : float
        ``e`` in ``(0, 1]``.
    fixed_ng : float or None
        Hold :math:`n_g` at this value (``>= 0``) instead of the conservation law.
    dt_safety : float
        Target :math:`\lambda\,dt` for the automatic step, ``0 < dt_safety <= MAX_STIFFNESS_DT``.
    guard : bool
        Re-check :math:`\lambda\,dt` before every step and halve the step when it is exceeded
        (default True). ``False`` exists only to demonstrate the silent failure.
    """

    N: int
    dim: int = 2
    scheme: str = "imex-bdf2"
    dt: float | None = None
    width_scale: float = 1.0
    fixed_ng: float | None = None
    dt_safety: float = 0.25
    guard: bool = True

    def __post_init__(self):
        object.__setattr__(self, "N", _check_N(self.N))
        object.__setattr__(self, "dim", _check_dim(self.dim))
        if self.scheme not in _SCHEMES:
            raise ValueError(f"scheme = {self.scheme!r}; allowed values: {', '.join(_SCHEMES)}")
        object.__setattr__(self, "width_scale", _check_width_scale(self.width_scale))
        if self.dt is not None:
            dt = float(self.dt)
            if not (math.isfinite(dt) and dt > 0):
                raise ValueError(f"dt = {self.dt!r} is out of range; allowed range: dt > 0")
            object.__setattr__(self, "dt", dt)
        if self.fixed_ng is not None:
            g = float(self.fixed_ng)
            if not (math.isfinite(g) and g >= 0):
                raise ValueError(f"fixed_ng = {self.fixed_ng!r}; allowed range: fixed_ng >= 0")
            object.__setattr__(self, "fixed_ng", g)
        s = float(self.dt_safety)
        if not (math.isfinite(s) and 0 < s <= MAX_STIFFNESS_DT):
            raise ValueError(
                f"dt_safety = {self.dt_safety!r}; allowed range: 0 < dt_safety <= {MAX_STIFFNESS_DT}"
            )
        object.__setattr__(self, "dt_safety", s)


@dataclass
class ContinuumResult:
    r"""Outcome of :meth:`ContinuumSolver.run`.

    Attributes
    ----------
    t : ndarray, shape (K,)
        Times of every step (the initial time included).
    ng : ndarray, shape (K,)
        :math:`n_g(t)`.
    mass : ndarray, shape (K,)
        :math:`L^{-d}\int n\,d^dx` (so ``mass + ng == eps`` under the conservation law).
    snapshots : dict
        ``{time: ndarray (N,)*dim}`` at the requested snapshot times.
    final : ndarray, shape (N,)*dim
        The field at the end.
    status : str
        ``"finished"`` or ``"unstable"`` (non-finite or runaway field).
    message : str
    n_steps : int
    dt_changes : list of (float, float)
        ``(time, new dt)`` each time the guard halved the step.
    """

    t: np.ndarray
    ng: np.ndarray
    mass: np.ndarray
    snapshots: dict
    final: np.ndarray
    status: str
    message: str
    n_steps: int
    dt_changes: list = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.status == "finished"


# ---------------------------------------------------------------------------- solver
class ContinuumSolver:
    r"""Pseudo-spectral IMEX solver of the globally conserved Ginzburg–Landau model.

    Parameters
    ----------
    params : Params
    N : int
        Grid points per side (even).
    dim : int
        1 or 2.
    scheme, dt, width_scale, fixed_ng, dt_safety, guard
        See :class:`ContinuumOptions`.

    Notes
    -----
    With :math:`\hat n_k` the Fourier coefficients, :math:`\omega = h_k/h_{k-1}` and the reaction
    :math:`f = \phi(n, n_g)/e^2` evaluated at the grid points, SBDF2 reads

    .. math::

        \frac{1+2\omega}{1+\omega}\hat n^{k+1} - (1+\omega)\hat n^k + \frac{\omega^2}{1+\omega}
        \hat n^{k-1} = h_k\left[-|\mathbf q|^2 \hat n^{k+1} + (1+\omega)\hat f^k
        - \omega \hat f^{k-1}\right],

    started (and restarted after a large step change) with one IMEX-Euler step. Under the
    conservation law :math:`n_g^k = \varepsilon - \overline{n^k}` at every time level: the mean
    mode obeys the same formula, so the law holds to round-off by construction.

    Step rule: :math:`\lambda_0` is :func:`reaction_stiffness` over ``n`` in [-0.05, 1.05] at
    :math:`n_g = \varepsilon` (or ``fixed_ng``); ``dt`` defaults to ``dt_safety / lambda_0``.
    Before every step the actual :math:`\lambda` (field range, current :math:`n_g`) is
    re-evaluated; if :math:`\lambda h > ` :data:`MAX_STIFFNESS_DT` the nominal step is halved
    until it is not, and the scheme restarts.
    """

    def __init__(
        self,
        params: Params,
        N: int,
        dim: int = 2,
        scheme: str = "imex-bdf2",
        dt: float | None = None,
        width_scale: float = 1.0,
        fixed_ng: float | None = None,
        dt_safety: float = 0.25,
        guard: bool = True,
    ):
        self.params = _check_params(params)
        self.options = ContinuumOptions(
            N=N,
            dim=dim,
            scheme=scheme,
            dt=dt,
            width_scale=width_scale,
            fixed_ng=fixed_ng,
            dt_safety=dt_safety,
            guard=guard,
        )
        o = self.options
        self.N, self.dim, self.L = o.N, o.dim, params.L
        self.dx = self.L / self.N
        self.width_scale = o.width_scale
        ng_bound = o.fixed_ng if o.fixed_ng is not None else params.eps
        self.stiffness0 = reaction_stiffness(params, ng_bound, o.width_scale, (-0.05, 1.05))
        if o.dt is None:
            self.dt = o.dt_safety / self.stiffness0
        else:
            if guard and o.dt * self.stiffness0 > MAX_STIFFNESS_DT:
                raise ValueError(
                    f"dt = {o.dt!r} is too large for the explicit reaction: stiffness "
                    f"lambda = {self.stiffness0:.6g} gives lambda*dt = {o.dt * self.stiffness0:.4g}; "
                    f"allowed range: 0 < dt <= {MAX_STIFFNESS_DT / self.stiffness0:.6g} "
                    f"(lambda*dt <= {MAX_STIFFNESS_DT}); the scheme fails silently beyond it"
                )
            self.dt = o.dt
        self._k2 = _wavenumbers2(self.L, self.N, self.dim)
        self.shape = (self.N,) * self.dim
        self._axes = tuple(range(self.dim))
        self.event_log = EventLog()
        self.t = 0.0
        self.n = None
        self._nhat = None
        self._reset_history()

    # -------------------------------------------------------------- state
    def _reset_history(self):
        self._nhat_prev = None
        self._fhat_prev = None
        self._h_prev = None

    def set_state(self, n0, t0: float = 0.0) -> None:
        """Set the field (shape (N,)*dim) and time; clears the multistep history.

        Change the state only through this method: the solver keeps the Fourier transform of
        ``self.n`` between steps, so editing ``self.n`` in place would be ignored.
        """
        n0 = np.asarray(n0, dtype=np.float64)
        if n0.shape != self.shape:
            raise ValueError(f"n0 must have shape {self.shape}, got {n0.shape}")
        if not np.all(np.isfinite(n0)):
            raise ValueError("n0 contains NaN or infinite values")
        t0 = float(t0)
        if not math.isfinite(t0):
            raise ValueError(f"t0 = {t0!r}; allowed range: finite")
        self.n = np.array(n0, dtype=np.float64, order="C")
        self._nhat = None  # Fourier transform of self.n, kept by _step (saves one FFT per step)
        self.t = t0
        self._reset_history()

    @property
    def ng(self) -> float:
        """Current gas density (conservation law or ``fixed_ng``)."""
        return self._ng_of(self.n)

    def _ng_of(self, n) -> float:
        if self.options.fixed_ng is not None:
            return self.options.fixed_ng
        return self.params.eps - float(np.mean(n))

    def _stiffness(self, n, ng) -> float:
        return reaction_stiffness(
            self.params, ng, self.width_scale, (min(float(n.min()), 0.0), max(float(n.max()), 1.0))
        )

    # -------------------------------------------------------------- model protocol
    def observables(self) -> dict:
        """``t, ng, mass, clusters, holes, area, perimeter, mean_radius`` of the current field.

        The geometry comes from the ``n = 1/2`` contour (:func:`sharpfront.contour.front_from_field`)
        in 2-D; in 1-D ``clusters`` counts slabs, ``area`` is their total length.
        """
        n = self.n
        out = {"t": self.t, "ng": self.ng, "mass": float(np.mean(n))}
        if self.dim == 2:
            from .contour import front_from_field

            fr = front_from_field(n, self.L, level=0.5)
            a = fr.signed_areas() if fr.n_curves else np.zeros(0)
            closed = np.all(fr.winding == 0, axis=1) if fr.n_curves else np.zeros(0, bool)
            cl = closed & (a > 0)
            out.update(
                clusters=int(cl.sum()),
                holes=int((closed & (a < 0)).sum()),
                area=fr.precipitate_area(),
                perimeter=float(fr.perimeters().sum()) if fr.n_curves else 0.0,
                mean_radius=float(np.mean(np.sqrt(a[cl] / np.pi))) if cl.any() else 0.0,
            )
        else:
            inside = n > 0.5
            runs = int(np.count_nonzero(inside & ~np.roll(inside, 1)))
            if runs == 0 and inside.all():
                runs = 1
            out.update(
                clusters=runs,
                holes=0,
                area=float(inside.sum() * self.dx),
                perimeter=float(2 * runs),
                mean_radius=float(inside.sum() * self.dx / (2 * runs)) if runs else 0.0,
            )
        return out

    def snapshot_arrays(self) -> dict:
        """Numpy arrays that restart the run bit for bit (field, time, step, multistep history)."""
        out = {
            "n": self.n.copy(),
            "t": np.float64(self.t),
            "ng": np.float64(self.ng),
            "dt": np.float64(self.dt),
        }
        if self._nhat is not None:
            out["nhat"] = self._nhat.copy()
        if self._nhat_prev is not None:
            out["nhat_prev"] = self._nhat_prev.copy()
            out["fhat_prev"] = self._fhat_prev.copy()
            out["h_prev"] = np.float64(self._h_prev)
        return out

    @classmethod
    def from_snapshot_arrays(cls, arrays, params, **options) -> ContinuumSolver:
        """A solver (same ``options`` as the constructor, ``N``/``dim`` from the field) resuming
        from :meth:`snapshot_arrays`."""
        n = np.asarray(arrays["n"], dtype=np.float64)
        options.setdefault("dim", n.ndim)
        solver = cls(params, n.shape[0], **options)
        solver.set_state(n, float(arrays["t"]))
        solver.dt = float(arrays["dt"])
        if "nhat" in arrays:
            solver._nhat = np.array(arrays["nhat"], dtype=np.complex128)
        if "nhat_prev" in arrays:
            solver._nhat_prev = np.array(arrays["nhat_prev"], dtype=np.complex128)
            solver._fhat_prev = np.array(arrays["fhat_prev"], dtype=np.complex128)
            solver._h_prev = float(arrays["h_prev"])
        return solver

    # -------------------------------------------------------------- stepping
    def _step(self, h: float) -> None:
        """Advance ``self.n`` by one step of size ``h`` (SBDF2, or Euler at (re)start)."""
        n = self.n
        ng = self._ng_of(n)
        f = reaction(n, ng, self.params, self.width_scale)
        nhat = self._nhat if self._nhat is not None else np.fft.rfftn(n)
        fhat = np.fft.rfftn(f)
        k2 = self._k2
        bdf2 = self.options.scheme == "imex-bdf2" and self._nhat_prev is not None
        if bdf2:
            w = h / self._h_prev
            if w > 2.0:  # far beyond the zero-stability bound 1 + sqrt 2 region: restart
                bdf2 = False
        if bdf2:
            a0 = (1.0 + 2.0 * w) / (1.0 + w)
            a1 = 1.0 + w
            a2 = w * w / (1.0 + w)
            rhs = a1 * nhat - a2 * self._nhat_prev + h * ((1.0 + w) * fhat - w * self._fhat_prev)
            new = rhs / (a0 + h * k2)
        else:
            new = (nhat + h * fhat) / (1.0 + h * k2)
        self._nhat_prev, self._fhat_prev, self._h_prev = nhat, fhat, h
        self.n = np.fft.irfftn(new, s=self.shape, axes=self._axes)
        self._nhat = new
        self.t += h

    def run(self, n0=None, t_end: float = 100.0, snapshot_times=None, trackers=()):
        r"""Integrate to ``t_end``.

        Parameters
        ----------
        n0 : ndarray, shape (N,)*dim, optional
            Initial field at ``t = 0``; ``None`` continues from the current state.
        t_end : float
            Final time (``> t``).
        snapshot_times : sequence of float, optional
            Times at which to store the field (hit exactly).
        trackers : sequence of Tracker
            :class:`sharpfront.trackers.Tracker` objects, called at their interrupt times
            (hit exactly) with this solver as the model.

        Returns
        -------
        ContinuumResult
        """
        if n0 is not None:
            self.set_state(n0, 0.0)
        if self.n is None:
            raise ValueError("n0 is required for the first run (no current state)")
        t_end = float(t_end)
        if not (math.isfinite(t_end) and t_end > self.t):
            raise ValueError(f"t_end = {t_end!r}; allowed range: finite t_end > t = {self.t!r}")
        snaps = sorted(float(s) for s in (snapshot_times or ()))
        for s in snaps:
            if not (self.t <= s <= t_end):
                raise ValueError(
                    f"snapshot time {s!r} is out of range; allowed range: [{self.t}, {t_end}]"
                )
        tol = 1e-9 * max(1.0, abs(t_end))
        trackers = list(trackers)
        tr_next = [tr.initialize(self) for tr in trackers]
        snapshots: dict[float, np.ndarray] = {}
        ts, ngs, ms = [self.t], [self.ng], [float(np.mean(self.n))]
        dt_changes: list = []
        status, message = "finished", f"reached t_end = {t_end}"
        n_steps = 0
        si = 0

        def due():
            nonlocal si
            while si < len(snaps) and snaps[si] <= self.t + tol:
                snapshots[snaps[si]] = self.n.copy()
                si += 1
            for i, tr in enumerate(trackers):
                while tr_next[i] <= self.t + tol:
                    tr.handle(self, self.t)
                    tr_next[i] = tr.interrupts.next(tr_next[i])

        due()
        while self.t < t_end - tol:
            stop = min([t_end, *snaps[si : si + 1], *[x for x in tr_next if x > self.t + tol]])
            m = max(1, math.ceil((stop - self.t) / self.dt - 1e-9))
            h = (stop - self.t) / m
            replan = False
            for _ in range(m):
                if self.options.guard:
                    lam = self._stiffness(self.n, self.ng)
                    if lam * h > MAX_STIFFNESS_DT:
                        while lam * self.dt > self.options.dt_safety:
                            self.dt *= 0.5
                        dt_changes.append((self.t, self.dt))
                        self._reset_history()
                        replan = True  # re-plan the interval with the smaller step
                        break
                self._step(h)
                n_steps += 1
                ts.append(self.t)
                ngs.append(self.ng)
                ms.append(float(np.mean(self.n)))
                if not np.isfinite(ms[-1]) or np.max(np.abs(self.n)) > 1e3:
                    status = "unstable"
                    message = f"field diverged at t = {self.t:.6g} (dt = {h:.3g})"
                    break
            if status != "finished":
                break
            if replan:
                continue
            if abs(self.t - stop) <= tol:
                self.t = stop
                ts[-1] = stop
            due()
        for tr in trackers:
            tr.finalize(self)
        return ContinuumResult(
            t=np.asarray(ts),
            ng=np.asarray(ngs),
            mass=np.asarray(ms),
            snapshots=snapshots,
            final=self.n.copy(),
            status=status,
            message=message,
            n_steps=n_steps,
            dt_changes=dt_changes,
        )


# ---------------------------------------------------------------------------- planar front speed
def front_extent(
    params: Params, tol: float = 1e-7, width_scale: float = 1.0
) -> tuple[float, float]:
    r"""Distances from the ``n = 1/2`` level at which the stationary front reaches its bulk values.

    Returns
    -------
    (dense, dilute) : tuple of float
        :math:`x_- > 0` with :math:`1 - n(-x_-) = ` ``tol`` and :math:`x_+` with
        :math:`n(x_+) = ` ``tol`` (:func:`front_profile`).
    """
    tol = float(tol)
    if not 0 < tol < 0.5:
        raise ValueError(f"tol = {tol!r} is out of range; allowed range: 0 < tol < 0.5")
    ns = params.n_star
    k_dil = math.sqrt(ns)
    k_den = math.sqrt(params.C * params.ng_eq * (1.0 - ns))
    x = np.linspace(0.0, 60.0 / min(k_dil, k_den), 20001) * width_scale
    up = front_profile(params, x, width_scale)
    dn = 1.0 - front_profile(params, -x, width_scale)
    return float(x[np.argmax(dn < tol)]), float(x[np.argmax(up < tol)])


def planar_front_speed(
    params: Params,
    ng: float,
    dx: float,
    dt: float | None = None,
    t_end: float | None = None,
    width_scale: float = 1.0,
    scheme: str = "imex-bdf2",
    travel_cells: float = 40.0,
):
    r"""Speed of a planar continuum front at fixed :math:`n_g`, from a 1-D slab.

    A slab of precipitate, the stationary profile at :math:`n_g^{eq}` on each side, evolves at
    ``fixed_ng = ng`` in a periodic box sized so that the fronts do not interact (both bulks
    wider than twice :func:`front_extent` at ``tol = 1e-7`` plus the distance travelled). Its
    two fronts advance at :math:`v` each, so :math:`d(\int n\,dx)/dt = 2v`; ``v`` is the slope of a
    linear fit of :math:`\tfrac12\int n\,dx` over the second half of the run (which averages the
    small oscillation of a front moving across the grid).

    Parameters
    ----------
    params : Params
    ng : float
        Fixed gas density ``>= 0``.
    dx : float
        Grid spacing ``> 0``.
    dt : float, optional
        Time step (default: the solver's step rule).
    t_end : float, optional
        Default: long enough for the slowest bulk relaxation rate
        :math:`\lambda_{min} = \min(n_*, C g (1 - n_*))/e^2` (15 e-folds) and for the front to
        cross ``travel_cells`` grid cells (at the speed :math:`\mu |n_g - n_g^{eq}|`), the latter
        capped at ``t = 1e5``.
    width_scale, scheme
        As in :class:`ContinuumSolver`.

    Returns
    -------
    v : float
        Front speed along the precipitate's outward normal (positive: the slab grows).
    info : dict
        ``L``, ``N``, ``dt``, ``t_end``, ``n_steps``, and the series ``t`` (K,) and
        ``advance`` (K,): :math:`\tfrac12\int (n - n_0)\,dx`, the distance each front moved.
    """
    e = _check_width_scale(width_scale)
    dx = float(dx)
    if not (math.isfinite(dx) and dx > 0):
        raise ValueError(f"dx = {dx!r} is out of range; allowed range: dx > 0")
    ng = float(ng)
    if not (math.isfinite(ng) and ng >= 0):
        raise ValueError(f"ng = {ng!r} is out of range; allowed range: ng >= 0")
    ns = params.n_star
    g = _effective_ng(params, ng, e)
    lam_min = min(ns, params.C * g * (1.0 - ns)) / (e * e)
    v_guess = abs(params.mu * (ng - params.ng_eq)) + 1e-12
    if t_end is None:
        t_end = max(15.0 / lam_min, min(travel_cells * dx / v_guess, 1e5))
    t_end = float(t_end)
    travel = 1.5 * v_guess * t_end + 10 * dx
    x_den, x_dil = front_extent(params, 1e-7, e)
    dense = 2.0 * x_den + 2.0 * travel
    dilute = 2.0 * x_dil + 2.0 * travel
    N = int(2 * math.ceil((dense + dilute) / dx / 2.0))
    L = N * dx
    p = params.replace(L=L)
    solver = ContinuumSolver(p, N, dim=1, dt=dt, fixed_ng=ng, width_scale=e, scheme=scheme)
    n0 = slab_field(p, N, dense, width_scale=e)
    res = solver.run(n0, t_end)
    if not res.success:
        raise RuntimeError(f"planar front run failed: {res.message}")
    sel = res.t >= 0.5 * t_end
    v = float(np.polyfit(res.t[sel], 0.5 * L * res.mass[sel], 1)[0])
    info = {"L": L, "N": N, "dt": solver.dt, "t_end": t_end, "n_steps": res.n_steps}
    info.update(t=res.t, advance=0.5 * L * (res.mass - res.mass[0]))
    return v, info
