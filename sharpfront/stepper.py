r"""The semi-implicit front stepper with an exact scalar closure (validating wrapper).

Scheme (derivation in docs/methods.md). Per curve, with markers :math:`X_j`, the
Barrett–Garcke–Nürnberg (BGN) linear scheme with mass lumping; unknowns :math:`X^{m+1}_j`,
:math:`K^{m+1}_j`:

.. math::
    n_j \cdot \frac{a X^{m+1}_j - (a+b) X^m_j + b X^{m-1}_j}{\Delta t} = \ell_j (f - K^{m+1}_j),
    \qquad K^{m+1}_j n_j + D_j(X^{m+1}) = 0,

with :math:`f = \mu (n_g^{m+1} - n_g^{eq})`, :math:`n_j = \tfrac12 (X^*_{j+1}-X^*_{j-1})^\perp`,
:math:`\ell_j` and the segment lengths in :math:`D_j` taken from :math:`X^*` (the old curve
for backward Euler, :math:`a=1, b=0`; the linear extrapolation
:math:`X^m + \omega (X^m - X^{m-1})` for variable-step BDF2,
:math:`a = (1+2\omega)/(1+\omega)`, :math:`b = \omega^2/(1+\omega)`,
:math:`\omega = \Delta t_m / \Delta t_{m-1}`). Eliminating :math:`K` leaves a symmetric positive
definite cyclic block-tridiagonal system per curve (2x2 blocks), solved in O(m) for two
right-hand sides; :math:`X^{m+1} = U + f V` is affine in :math:`f`, so the new total area is a
quadratic in :math:`f` and the closure is solved exactly each step:

* ``"area"``: :math:`A(f) = A_0`;
* ``"reservoir"``: :math:`A(f)/L^2 + n_g^{eq} + f/\mu = \varepsilon`.

Signed circles (``sign`` +1 cluster, -1 hole) are advanced in :math:`S = r^2` with the same time
discretisation of :math:`dS/dt = 2(\mathrm{sign}\, r f - 1)`, affine in :math:`f` too.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["StepperState", "Flag", "default_dt", "DT_RULE"]

#: The default time-step rule (see :func:`default_dt`).
DT_RULE = (
    "dt = min(clip(0.005 rho^2, h^2/2, 100 h^2), h/|f|), rho = smallest loop/circle radius, "
    "f = mu (n_g - ng_eq)"
)


class Flag:
    """Why a compiled chunk returned (values of ``StepperState.advance``'s flag)."""

    DONE = 0
    REMESH = 1
    SMALL_LOOP = 2
    CIRCLE_VANISH = 3
    UNSTABLE = 4
    BUDGET = 5
    TOO_FAR = 6
    NAMES = ("done", "remesh", "small_loop", "circle_vanish", "unstable", "budget", "too_far")


def default_dt(spacing: float, rho: float, f: float = 0.0) -> float:
    r"""Default step :math:`\Delta t = \min\bigl(\mathrm{clip}(0.005\,\rho^2,\ h^2/2,\ 100h^2),
    \ h/|f|\bigr)`.

    ``rho`` is the smallest radius of a closed loop or circle (``inf`` if there is none), ``f``
    the current :math:`\mu (n_g - n_g^{eq})`: the uniform part of the normal velocity may move
    a front by at most one spacing per step (fast reservoir transients at large mu). The
    curvature part is at least the explicit limit :math:`h^2/2` and at most 200x; the scheme
    itself is stable far beyond (tests run at 100x and more).
    """
    h2 = spacing * spacing
    dt = 0.005 * rho * rho if math.isfinite(rho) else 100.0 * h2
    dt = min(max(dt, 0.5 * h2), 100.0 * h2)
    if math.isfinite(f) and f != 0.0:
        dt = min(dt, spacing / abs(f))
    return float(dt)


class StepperState:
    """Mutable arrays the compiled stepper advances in place.

    Attributes
    ----------
    X, Xp : ndarray, shape (M, 2)
        Markers now and one step earlier (``Xp`` meaningful where ``has_prev``).
    offsets : ndarray, shape (n + 1,)
    shift : ndarray, shape (n, 2)
        ``L * winding``.
    has_prev : ndarray, shape (n,), int64
        Whether a curve has a valid previous step (BDF2 possible).
    S, Sp : ndarray, shape (k,)
        Squared radii of the signed circles now and one step earlier.
    csign : ndarray, shape (k,)
        +1 cluster, -1 hole (float64).
    chas_prev : ndarray, shape (k,), int64
    dt_prev : float
        The last step taken (0 before the first).
    summary_ok : bool
        True when :attr:`curve_area`, :attr:`curve_perimeter` and :attr:`curve_box` describe the
        current ``X`` (read-only in effect: assigning False discards the summary). Set by
        :meth:`advance` when it commits a step, kept by a call that commits none, and by
        :meth:`set_summary`; False after construction and whenever ``X`` is no longer the array
        the summary was made for (checked by identity). Valid only as long as nobody writes
        into ``X`` in place.
    curve_area : ndarray, shape (n,)
        Raw signed area of each curve after the last committed step (shoelace incl. the
        winding term, as ``FrontState.signed_areas``), taken from the exact closure's
        quadratic :math:`a_c(f) = a_0 + a_1 f + a_2 f^2` in the step's ``f``; it equals the
        shoelace sum of the returned markers up to rounding (the markers
        :math:`X + R_0 + f R_1` are rounded once more than the quadratic's coefficients).
    curve_perimeter : ndarray, shape (n,)
        Length of each curve (sum of the segment lengths of the returned markers, the closing
        segment to the first marker plus ``L * winding``; equal to
        ``_geometry_kernels._perimeters`` up to rounding).
    curve_box : ndarray, shape (n, 4)
        ``(xmin, ymin, xmax, ymax)`` of each curve's returned (unwrapped) markers, exact.
    """

    def __init__(self, X, offsets, shift, S, csign):
        self.X = np.ascontiguousarray(X, dtype=np.float64).copy()
        self.Xp = self.X.copy()
        self.offsets = np.ascontiguousarray(offsets, dtype=np.int64)
        self.shift = np.ascontiguousarray(shift, dtype=np.float64)
        self.has_prev = np.zeros(self.offsets.size - 1, np.int64)
        self.S = np.ascontiguousarray(S, dtype=np.float64).copy()
        self.Sp = self.S.copy()
        self.csign = np.ascontiguousarray(csign, dtype=np.float64)
        self.chas_prev = np.zeros(self.S.size, np.int64)
        self.dt_prev = 0.0
        n = self.offsets.size - 1
        self._summary_valid = False
        self._summary_of = None  # the X array the summary describes (identity)
        self.curve_area = np.zeros(n)
        self.curve_perimeter = np.zeros(n)
        self.curve_box = np.zeros((n, 4))

    @property
    def summary_ok(self) -> bool:
        n = self.offsets.size - 1
        return bool(
            getattr(self, "_summary_valid", False)
            and getattr(self, "_summary_of", None) is self.X
            and self.curve_area.shape == (n,)
        )

    @summary_ok.setter
    def summary_ok(self, value: bool) -> None:
        if value:
            raise ValueError(
                "summary_ok can only be set to False; use set_summary(area, perimeter, box) "
                "to hand in a summary of the current markers"
            )
        self._summary_valid = False

    def set_summary(self, area, perimeter, box) -> None:
        """Declare the per-curve summary of the current ``X``.

        Used when a state replaces another (e.g. after a topology event): kept curves take
        their old values, new curves are computed. :attr:`summary_ok` then holds until ``X``
        is replaced.

        Parameters
        ----------
        area : array_like, shape (n,)
            Signed area of each curve (shoelace incl. the winding term).
        perimeter : array_like, shape (n,)
            Length of each curve.
        box : array_like, shape (n, 4)
            ``(xmin, ymin, xmax, ymax)`` of each curve's unwrapped markers.

        Raises
        ------
        ValueError
            If a shape does not match the ``n`` curves of the state.
        """
        n = self.offsets.size - 1
        area = np.ascontiguousarray(area, dtype=np.float64)
        perimeter = np.ascontiguousarray(perimeter, dtype=np.float64)
        box = np.ascontiguousarray(box, dtype=np.float64)
        if area.shape != (n,) or perimeter.shape != (n,) or box.shape != (n, 4):
            raise ValueError(
                f"area, perimeter and box must have shapes ({n},), ({n},), ({n}, 4); got "
                f"{area.shape}, {perimeter.shape}, {box.shape}"
            )
        self.curve_area, self.curve_perimeter, self.curve_box = area, perimeter, box
        self._summary_valid = True
        self._summary_of = self.X

    def adopt_workspace(self, other: StepperState) -> None:
        """Take over ``other``'s compiled-step workspaces (scratch arrays, grown as needed),
        so that a state built to replace ``other`` (e.g. after a topology event) does not
        allocate and first-touch fresh memory on its first :meth:`advance`. ``other`` keeps
        working but allocates anew on its next :meth:`advance`; results do not depend on it.
        """
        ws = getattr(other, "_ws", None)
        if ws is not None and other is not self:
            self._ws = ws
            other._ws = None

    def _lane_plan(self):
        """The lane batches of the compiled solve (``_stepper_kernels._plan_chunk``) for the
        current ``offsets`` and ``shift``, kept while both hold the same values (compared
        with copies, O(n)): ``(offsets, shift, lanes, bounds, bm, pbase, plan, packed size)``.
        """
        from . import _stepper_kernels as K

        pl = getattr(self, "_plan", None)
        if (
            pl is None
            or pl[0].shape != self.offsets.shape
            or not np.array_equal(pl[0], self.offsets)
            or not np.array_equal(pl[1], self.shift)
        ):
            n = self.offsets.size - 1
            lanes, bm = np.empty(n, np.int64), np.empty(n, np.int64)
            bounds, pbase = np.empty(n + 1, np.int64), np.empty(n + 1, np.int64)
            nb, mmax = K._plan_chunk(self.offsets, self.shift, lanes, bounds, bm, pbase)
            plan = np.array([nb, mmax], np.int64)
            pl = (self.offsets.copy(), self.shift.copy(), lanes, bounds, bm, pbase, plan,
                  int(pbase[nb]))  # fmt: skip
            self._plan = pl
        return pl

    def _workspace(self, M: int, n: int, npk: int = 0):
        """Scratch arrays of the compiled step for ``M`` markers, ``n`` curves and ``npk``
        packed lane values, reused across calls and grown geometrically (never shared between
        states)."""
        from . import _stepper_kernels as K

        mm = getattr(self, "_mmax", None)
        if mm is None or mm[0] is not self.offsets:
            mx = int(np.max(np.diff(self.offsets))) if n else 0
            mm = (self.offsets, mx)
            self._mmax = mm
        mmax = mm[1]
        ws = getattr(self, "_ws", None)
        if ws is None:
            ws = (np.empty((0, 2)), np.empty((0, 4)), np.empty((0, 2)),
                  np.empty((0, K.NSCR)), np.empty((0, K.NCW)), np.empty(0))  # fmt: skip
        W, V, Xs, scr, cw, pka = ws
        if W.shape[0] < M:
            cap = max(M, int(1.25 * W.shape[0]))
            W, V, Xs = np.empty((cap, 2)), np.empty((cap, 4)), np.empty((cap, 2))
        if scr.shape[0] < mmax:
            scr = np.empty((max(mmax, int(1.5 * scr.shape[0]), 64), K.NSCR))
        if cw.shape[0] < n:
            cw = np.empty((max(n, int(1.25 * cw.shape[0])), K.NCW))
        if pka.shape[0] < npk:
            pka = np.empty(max(npk, int(1.25 * pka.shape[0])))
        ws = (W, V, Xs, scr, cw, pka)
        self._ws = ws
        return ws

    def copy(self) -> StepperState:
        new = StepperState.__new__(StepperState)
        for k, v in self.__dict__.items():
            if k not in ("_summary_of", "_ws", "_mmax", "_plan"):
                setattr(new, k, v.copy() if isinstance(v, np.ndarray) else v)
        new._summary_of = new.X if getattr(self, "_summary_of", None) is self.X else None
        return new

    def advance(
        self,
        dt: float,
        n_steps: int,
        *,
        target: float,
        lin: float,
        h_lo: float,
        h_hi: float,
        area_min: float,
        budget: float = math.inf,
        bdf2: bool = True,
        alpha: float = 1e-6,
        allow_negative_circles: bool = False,
        n_min: int = 8,
        x_safe: float = 0.5,
        q_safe: float = 1.5,
        turning: bool = True,
        ratio_max: float = math.inf,
        step_max: float = math.inf,
        circle_scheme: int = 0,
        reuse_strain: bool = False,
        curve_limits=None,
        round_loop=None,
    ) -> tuple[int, int, float, float, int]:
        r"""Run the compiled stepper for up to ``n_steps`` steps of ``dt``.

        Parameters
        ----------
        dt : float
            Step, ``> 0``.
        n_steps : int
            Maximum number of steps, ``>= 1``.
        target, lin : float
            Closure :math:`\sum_c a_c(f) + \pi\sum_k \mathrm{sign}_k S_k + \mathrm{lin}\, f =
            \mathrm{target}` (raw signed areas; ``lin = L^2/mu`` for the reservoir, 0 for area).
        h_lo, h_hi : float
            Remesh band of segment lengths.
        area_min : float
            A closed loop with :math:`|a_c|` below this stops the chunk (``SMALL_LOOP``).
        budget : float
            Sum of per-step maximal marker displacements after which the chunk returns
            (``BUDGET``). With a finite ``step_max`` the displacement of a step is the largest
            *normal* marker displacement (tangential sliding cannot cause contact), the sum of
            the committed steps never exceeds ``budget`` (a step that would is not committed),
            and the chunk also returns when one more step like the last would exceed it.
        bdf2 : bool
            Variable-step BDF2 (second order) where a previous step exists, else backward Euler.
        alpha : float
            Tangential friction (relative) used only on wrapping curves, whose tangential
            translation is otherwise a null mode of the system.
        allow_negative_circles : bool
            Commit a step even if a circle's :math:`S` becomes negative.
        n_min : int
            Curves with at most this many markers never request coarsening.
        x_safe : float
            BDF2 is used on a curve only while the last step changed its geometry little:
            :math:`\omega \max_j \max(|d_{j+1} - d_j| / h_j,\ |d_j| |\sin\phi_j| / \ell_j)
            \le x_{safe}` with :math:`d = X^m - X^{m-1}` (segment strain, and displacement over
            the local radius of curvature). Large steps in fast transients fall back to
            backward Euler, which is unconditionally stable; smooth evolution gets second
            order however far the markers move per step.
        q_safe : float
            ... and only while the curve's max/min segment-length ratio is below ``q_safe``:
            with the extrapolated metric the tangential (marker-spacing) mode of BDF2 is only
            weakly damped, while the backward-Euler BGN step restores equidistribution.
        turning : bool
            Turning-angle-consistent curvature: the BGN curvature is rescaled per marker by
            :math:`\gamma_j = K^{BGN}_j / K^{turn}_j` (measured on :math:`X^*`,
            :math:`K^{turn}_j = \phi_j/\ell_j`, :math:`\phi_j` the turning angle), so that
            :math:`\sum_j \ell_j K_j` is the exact total turning :math:`2\pi` of a closed loop
            and a shrinking loop loses area at the exact rate :math:`2\pi` (docs/methods.md).
        ratio_max : float
            A curve whose max/min segment-length ratio exceeds this requests a remesh.
        step_max : float
            A step that would move a marker farther than this along the normal (of the old
            chord) is not committed (flag ``TOO_FAR``, that displacement is returned).
        circle_scheme : {0, 1}
            0: the circles take the stepper's own linearised BE/BDF2 step in :math:`S` (a
            circle reaching :math:`S < 0` stops the chunk, flag ``CIRCLE_VANISH``, unless
            ``allow_negative_circles``). 1: each step first integrates the circles on their own
            over the step, coupled through the closure's instantaneous :math:`g` (area:
            :math:`g = (K_p + 2\pi\sum s_k)/(P(t) + 2\pi\sum r_k)`; reservoir:
            :math:`g = (\mathrm{target} - A_p - \pi\sum s_k S_k)/\mathrm{lin}` with
            :math:`\dot A_p = g P(t) - K_p`; the curves enter by their total length :math:`P`,
            linear in time through the previous and current level, and total turning
            :math:`K_p`), by RK4 substeps :math:`\le 0.1\,S/|\dot S|` in :math:`S` and the
            final approach to :math:`r = 0` in the smooth r-form
            :math:`dt/dr = r/(s_k r g - 1)`; the curves' :math:`f` then solves the exact closure
            with the circles' end areas. A circle that vanishes gets :math:`S = 0` and its time
            since the chunk's start in :attr:`vanished_at` (k,) (-1 for the others); it leaves
            the closure from then on.
        reuse_strain : bool
            Take the per-curve step strain (the BDF2 switch, O(M) to compute) from the end of
            the previous call instead of recomputing it, when ``X`` and ``Xp`` are still the
            arrays that call returned. Only for callers that never write into ``X``/``Xp``
            between calls (replacing the arrays is fine); the results are identical.
        curve_limits : ndarray, shape (n,), optional
            Per-curve displacement limits (local contact checks; needs a finite
            ``step_max``): a step is not committed when it would make the sum over this
            call's committed steps of some curve's largest normal marker displacement exceed
            ``curve_limits[c]`` (flag ``BUDGET``, the curve in ``curve``), and the call
            returns when one more step like the last would. Afterwards ``curve_used`` (n,)
            holds those sums and ``curve_inc`` (n,) each curve's normal displacement in the
            last step tried (committed or not). None: off (``curve_used``/``curve_inc`` are
            then empty).
        round_loop : tuple of float, optional
            ``(area_round, roundness)``: a closed loop with :math:`|a_c|` below
            ``area_round`` and isoperimetric ratio :math:`4\pi|a_c|/P_c^2 \ge` ``roundness``
            also stops the chunk (``SMALL_LOOP``; the hook's round-loop hand-off). None: off.

        Returns
        -------
        steps, flag, f, displacement, curve : int, int, float, float, int
            Steps committed, :class:`Flag` value, last :math:`f = \mu(n_g - n_g^{eq})`
            (NaN if no step), displacement used (with ``TOO_FAR``: the rejected step's),
            curve index that raised the flag (or -1). Also sets the attributes
            ``disp_done`` (displacement of the committed steps), ``near_budget`` (one more
            step like the last committed one would exceed ``budget``) and ``disp_rate`` (the
            last committed step's displacement per unit time, 0.0 if none).
        """
        from . import _stepper_kernels as K

        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}; allowed range: dt > 0")
        if n_steps < 1:
            raise ValueError(f"n_steps = {n_steps!r}; allowed range: n_steps >= 1")
        cfg = np.zeros(K.N_CFG)
        cfg[K.C_DT] = dt
        cfg[K.C_DT_PREV] = self.dt_prev
        cfg[K.C_NSTEPS] = n_steps
        cfg[K.C_BDF2] = 1.0 if bdf2 else 0.0
        cfg[K.C_TARGET] = target
        cfg[K.C_LIN] = lin
        cfg[K.C_HLO] = h_lo
        cfg[K.C_HHI] = h_hi
        cfg[K.C_AREA_MIN] = area_min
        cfg[K.C_BUDGET] = budget
        cfg[K.C_ALPHA] = alpha
        cfg[K.C_ALLOW_NEG] = 1.0 if allow_negative_circles else 0.0
        cfg[K.C_NMIN] = n_min
        cfg[K.C_XSAFE] = x_safe
        cfg[K.C_QSAFE] = q_safe
        cfg[K.C_TURN] = 1.0 if turning else 0.0
        cfg[K.C_RMAX] = ratio_max
        cfg[K.C_STEP_MAX] = step_max
        if circle_scheme not in (0, 1):
            raise ValueError(f"circle_scheme = {circle_scheme!r}; allowed values: 0, 1")
        cfg[K.C_CSCHEME] = circle_scheme
        if round_loop is not None:
            ar, rd = (float(v) for v in round_loop)
            if not (ar >= 0.0 and 0.0 < rd <= 1.0):
                raise ValueError(
                    f"round_loop = {round_loop!r}; allowed: area_round >= 0, 0 < roundness <= 1"
                )
            cfg[K.C_AREA_ROUND] = ar
            cfg[K.C_ROUND] = rd
        n = self.offsets.size - 1
        cache = getattr(self, "_strain", None)
        if (
            reuse_strain
            and cache is not None
            and cache[1] is self.X
            and cache[2] is self.Xp
            and cache[0].shape == (2, n)
        ):
            strain = cache[0]
            cfg[K.C_STRAIN_IN] = 1.0
        else:
            strain = np.empty((2, n))
        if curve_limits is None:
            clim = np.zeros(0)
        else:
            clim = np.ascontiguousarray(curve_limits, dtype=np.float64)
            if clim.shape != (n,):
                raise ValueError(
                    f"curve_limits must have shape ({n},) (one per curve), got {clim.shape}"
                )
            if not math.isfinite(step_max):
                raise ValueError("curve_limits needs a finite step_max")
        cused = np.zeros(clim.shape[0])
        cinc = np.zeros(clim.shape[0])
        out = np.zeros(K.N_OUT)
        self.vanished_at = np.full(self.S.size, -1.0)
        carea = np.empty(n)
        cper = np.empty(n)
        cbox = np.empty((n, 4))
        X_in = self.X
        pl = self._lane_plan()
        K._run_chunk(
            self.X,
            self.Xp,
            self.offsets,
            self.shift,
            self.has_prev,
            self.S,
            self.Sp,
            self.csign,
            self.chas_prev,
            cfg,
            out,
            self.vanished_at,
            strain,
            clim,
            cused,
            cinc,
            carea,
            cper,
            cbox,
            *self._workspace(self.X.shape[0], n, pl[7]),
            *pl[2:7],
        )
        if out[K.O_SUMMARY] != 0.0:
            self.curve_area = carea
            self.curve_perimeter = cper
            self.curve_box = cbox
            self._summary_valid = True
            self._summary_of = X_in
        # else no step was committed: X is unchanged, and a summary of X still holds
        #: per-curve normal displacement of the committed steps (with ``curve_limits``)
        self.curve_used = cused
        #: per-curve normal displacement of the last step tried (with ``curve_limits``)
        self.curve_inc = cinc
        self._strain = (strain, self.X, self.Xp) if out[K.O_STRAIN_OK] != 0.0 else None
        self.dt_prev = float(out[K.O_DT_PREV])
        #: displacement of the committed steps of this call (with TOO_FAR too)
        self.disp_done = float(out[K.O_DISP_DONE])
        #: whether one more step like the last committed one would exceed ``budget``
        self.near_budget = bool(out[K.O_NEAR] != 0.0)
        #: the last committed step's displacement per unit time (0.0 if none)
        self.disp_rate = float(out[K.O_RATE])
        return (
            int(out[K.O_STEPS]),
            int(out[K.O_FLAG]),
            float(out[K.O_F]),
            float(out[K.O_DISP]),
            int(out[K.O_CURVE]),
        )
