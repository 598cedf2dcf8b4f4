"""Model parameters in the scaled units of Aranson et al. (2002) and their derived quantities.

Derivations of every formula here are in ``docs/theory.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["NU", "Params", "coexistence_window", "naive_coexistence_window"]

#: Numerical factor of the interface mobility, ``nu = 5 (9 + 2 sqrt 3) / 138`` (docs/theory.md §2).
NU = 5.0 * (9.0 + 2.0 * math.sqrt(3.0)) / 138.0


def _check_real(name: str, value, allowed: str) -> float:
    """Return ``value`` as a finite float or raise a ValueError/TypeError naming it."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        and not hasattr(value, "__float__")
    ):
        raise TypeError(f"{name} must be a real number ({allowed}), got {type(value).__name__}")
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a real number ({allowed}), got {value!r}") from exc
    if not math.isfinite(x):
        raise ValueError(f"{name} = {x!r} is not finite; allowed range: {allowed}")
    return x


def _check_open_interval(name: str, value, lo: float, hi: float) -> float:
    allowed = f"{lo} < {name} < {hi}"
    x = _check_real(name, value, allowed)
    if not lo < x < hi:
        raise ValueError(f"{name} = {x!r} is out of range; allowed range: {allowed}")
    return x


def _check_positive(name: str, value) -> float:
    allowed = f"{name} > 0"
    x = _check_real(name, value, allowed)
    if not x > 0.0:
        raise ValueError(f"{name} = {x!r} is out of range; allowed range: {allowed}")
    return x


@dataclass(frozen=True)
class Params:
    r"""Scaled model parameters and their derived quantities.

    Parameters
    ----------
    n_star : float
        Unstable zero :math:`n_*` of the bistable reaction term, ``0 < n_star < 1``.
    C : float
        Ratio of the precipitation and evaporation time scales, ``C > 0``.
    eps : float
        Area fraction of grains :math:`\varepsilon`, ``0 < eps < 1``; two-phase coexistence needs
        ``eps > ng_eq``.
    L : float
        Side of the periodic box in units of the interface length, ``L > 0``.

    Notes
    -----
    Interfaces move along the outward normal of the precipitate with

    .. math:: v_n = \mu (n_g - n_g^{eq}) - K,\qquad
              \mu = \nu C (1-n_*)^3 / n_*^{3/2},\qquad n_g^{eq} = n_*^3 / (C (1-n_*)^3).

    The single-cluster quantities (:meth:`equilibrium_radii`, :attr:`r_min`) refer to the
    *reservoir* closure :math:`A/L^2 + n_g = \varepsilon`.
    """

    n_star: float
    C: float
    eps: float
    L: float

    def __post_init__(self) -> None:
        n_star = _check_open_interval("n_star", self.n_star, 0.0, 1.0)
        C = _check_positive("C", self.C)
        eps = _check_open_interval("eps", self.eps, 0.0, 1.0)
        L = _check_positive("L", self.L)
        for name, val in (("n_star", n_star), ("C", C), ("eps", eps), ("L", L)):
            object.__setattr__(self, name, val)
        ng_eq = self.ng_eq
        if not eps > ng_eq:
            raise ValueError(
                f"eps = {eps!r} gives no two-phase coexistence: need eps > ng_eq = "
                f"n_star^3 / (C (1 - n_star)^3) = {ng_eq!r} (n_star = {n_star!r}, C = {C!r})"
            )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_physical(cls, force_ratio: float, b: float, C: float, eps: float, L: float) -> Params:
        r"""Build parameters from the physical force ratio :math:`F_0/mg` and screening factor b.

        Parameters
        ----------
        force_ratio : float
            :math:`F_0 / mg`, the lift force on a single grain over its weight; ``> 1``.
        b : float
            Screening factor of the lift force in a dense layer, ``0 < b``; the paper uses 8/9.
        C, eps, L : float
            As in :class:`Params`.

        Notes
        -----
        :math:`n_* = (1 - mg/F_0)/b`; it must lie in (0, 1), i.e.
        :math:`1 < F_0/mg < 1/(1-b)` (the "naive" window, unbounded above for ``b >= 1``).
        """
        r = _check_real("force_ratio", force_ratio, "force_ratio > 1")
        if not r > 1.0:
            raise ValueError(
                f"force_ratio = {r!r} is out of range; allowed range: force_ratio = F0/mg > 1"
            )
        b = _check_positive("b", b)
        n_star = (1.0 - 1.0 / r) / b
        if not n_star < 1.0:
            hi = naive_coexistence_window(b)[1]
            raise ValueError(
                f"force_ratio = {r!r} with b = {b!r} gives n_star = {n_star!r} >= 1; "
                f"allowed range: 1 < force_ratio < {hi!r}"
            )
        return cls(n_star=n_star, C=C, eps=eps, L=L)

    def replace(self, **changes) -> Params:
        """Return a copy with some fields changed (validated again)."""
        from dataclasses import replace

        return replace(self, **changes)

    # ------------------------------------------------------------------ derived quantities
    @property
    def nu(self) -> float:
        """Numerical mobility factor ``5 (9 + 2 sqrt 3) / 138``."""
        return NU

    @property
    def mu(self) -> float:
        r"""Interface mobility :math:`\mu = \nu C (1-n_*)^3 / n_*^{3/2}`."""
        return NU * self.C * (1.0 - self.n_star) ** 3 / self.n_star**1.5

    @property
    def ng_eq(self) -> float:
        r"""Area-rule gas density :math:`n_g^{eq} = n_*^3 / (C (1-n_*)^3)`."""
        return self.n_star**3 / (self.C * (1.0 - self.n_star) ** 3)

    @property
    def supersaturation(self) -> float:
        r""":math:`\Delta = \varepsilon - n_g^{eq}`, the precipitate area fraction in the strict limit."""
        return self.eps - self.ng_eq

    @property
    def box_area(self) -> float:
        """Area ``L**2`` of the periodic box."""
        return self.L * self.L

    @property
    def area_sharp_limit(self) -> float:
        r"""Total precipitate area of the strict sharp-interface limit, :math:`L^2 (\varepsilon - n_g^{eq})`."""
        return self.box_area * self.supersaturation

    @property
    def r_min(self) -> float:
        r"""Minimum stable single-cluster radius (reservoir closure).

        .. math:: R_{min} = \left(\frac{L^2}{2\pi\mu}\right)^{1/3}

        independent of :math:`\varepsilon`; a stable equilibrium radius always exceeds it
        (docs/theory.md §4).
        """
        return (self.box_area / (2.0 * math.pi * self.mu)) ** (1.0 / 3.0)

    @property
    def r_spinodal(self) -> float:
        r"""Radius :math:`R_* = L\sqrt{\Delta/(3\pi)}` at which :math:`\mu\Delta R - \mu\pi R^3/L^2` peaks."""
        return self.L * math.sqrt(self.supersaturation / (3.0 * math.pi))

    @property
    def single_cluster_exists(self) -> bool:
        r"""Whether one cluster can coexist with the gas: :math:`\tfrac23 \mu\Delta R_* \ge 1`."""
        return 2.0 / 3.0 * self.mu * self.supersaturation * self.r_spinodal >= 1.0

    @property
    def eps_min_single_cluster(self) -> float:
        r"""Smallest :math:`\varepsilon` for which a single cluster can coexist with the gas.

        From :math:`\tfrac23\mu\Delta L\sqrt{\Delta/3\pi} = 1`:
        :math:`\Delta_c = (3/(2\mu L))^{2/3} (3\pi)^{1/3}`.
        """
        return self.ng_eq + (1.5 / (self.mu * self.L)) ** (2.0 / 3.0) * (3.0 * math.pi) ** (
            1.0 / 3.0
        )

    def growth_rate(self, radius: float) -> float:
        r"""Reservoir-closure growth rate :math:`dR/dt = \mu(\varepsilon - \pi R^2/L^2 - n_g^{eq}) - 1/R`
        of a single cluster of the given radius alone in the box."""
        R = _check_positive("radius", radius)
        return self.mu * (self.supersaturation - math.pi * R * R / self.box_area) - 1.0 / R

    def equilibrium_radii(self) -> tuple[float, ...]:
        r"""Equilibrium radii of one cluster alone in the box (reservoir closure).

        Returns
        -------
        radii : tuple of float
            The positive roots of :math:`\mu\pi R^3/L^2 - \mu\Delta R + 1 = 0`, ascending:
            ``()`` when no cluster can coexist, ``(R_unstable, R_stable)`` otherwise (one
            double root at the threshold). The smaller is unstable (critical nucleus), the
            larger stable, and ``R_stable >= r_min``.
        """
        a = self.mu * math.pi / self.box_area
        c = -self.mu * self.supersaturation
        # Depressed cubic a R^3 + c R + 1 = 0 -> R^3 + p R + q = 0.
        p = c / a
        q = 1.0 / a
        disc = -(4.0 * p**3 + 27.0 * q**2)
        if disc < 0.0:
            return ()
        m = 2.0 * math.sqrt(-p / 3.0)
        arg = max(-1.0, min(1.0, 3.0 * q / (p * m)))
        theta = math.acos(arg) / 3.0
        roots = [m * math.cos(theta - 2.0 * math.pi * k / 3.0) for k in range(3)]
        pos = sorted(r for r in roots if r > 0.0)
        # One Newton polish per root for round-off.
        out = []
        for r in pos:
            f = a * r**3 + c * r + 1.0
            df = 3.0 * a * r * r + c
            if df != 0.0:
                r -= f / df
            out.append(r)
        return tuple(out)

    def is_stable_radius(self, radius: float) -> bool:
        r"""Whether an equilibrium at this radius is linearly stable: :math:`R^3 > L^2/(2\pi\mu)`."""
        R = _check_positive("radius", radius)
        return R > self.r_min

    def summary(self) -> dict[str, float | bool | tuple]:
        """All inputs and derived quantities as a plain dict (for output files and ``info``)."""
        return {
            "n_star": self.n_star,
            "C": self.C,
            "eps": self.eps,
            "L": self.L,
            "nu": self.nu,
            "mu": self.mu,
            "ng_eq": self.ng_eq,
            "supersaturation": self.supersaturation,
            "area_sharp_limit": self.area_sharp_limit,
            "r_min": self.r_min,
            "single_cluster_exists": self.single_cluster_exists,
            "equilibrium_radii": self.equilibrium_radii(),
            "eps_min_single_cluster": self.eps_min_single_cluster,
        }


def coexistence_window(b: float, C: float, eps: float) -> tuple[float, float]:
    r"""Window of :math:`F_0/mg` in which precipitate and gas coexist (paper Eq. sh360).

    .. math:: 1 < \frac{F_0}{mg} < \left[1 - b\left(1 + (C\varepsilon)^{-1/3}\right)^{-1}\right]^{-1}

    Parameters
    ----------
    b : float
        Screening factor, ``> 0``.
    C : float
        ``> 0``.
    eps : float
        Area fraction, ``0 < eps < 1``.

    Returns
    -------
    (low, high) : tuple of float
        ``high`` is ``inf`` when the bracket is not positive.
    """
    b = _check_positive("b", b)
    C = _check_positive("C", C)
    eps = _check_open_interval("eps", eps, 0.0, 1.0)
    denom = 1.0 - b / (1.0 + (C * eps) ** (-1.0 / 3.0))
    return (1.0, 1.0 / denom if denom > 0.0 else math.inf)


def naive_coexistence_window(b: float) -> tuple[float, float]:
    r"""The paper's "naive" window :math:`1 < F_0/mg < 1/(1-b)` (``inf`` for ``b >= 1``)."""
    b = _check_positive("b", b)
    return (1.0, 1.0 / (1.0 - b) if b < 1.0 else math.inf)
