"""Performance metrics of a design: Z-region and torque-tracking bandwidth.

Z-region (Haninger, Asignacion & Oh, ICRA 2020, Section "Z-region", after Zhao et al.
2018) with unit weight and omega_2 -> inf::

    Z_region = integral_0^inf | ln |Z_u(j w) / Z_l(j w)| | dw        [rad/s]

with ``Z_l`` the zero-impedance controller (K_imp = B_imp = 0) and ``Z_u`` the same
controller at its largest safe K_imp (``synth.certification.interval.kimp_interval(...).hi``).

Both impedances share the denominator Delta(s) (:mod:`synth.model.derive`), so the ratio is
exact and free of cancellation::

    Z_u / Z_l = 1 + eps(s),   eps(s) = (K_imp + B_imp s) N_ref(s) / (s N_w(s)).

Behaviour at the ends (``docs/reproduction.md``, "Z-region"):

* w -> 0: eps ~ c / (j w)^m with m = 1 (m = 2 for DOBt, whose Z_l = N_w/Delta has a
  zero at s = 0), so the integrand grows like m ln(1/w): integrable.  The integral is
  taken in u = ln w (integrand g(e^u) e^u, which decays like |u| e^u), from
  ``omega_lo`` up; with A >= sup w^m |eps| on (0, omega_lo] and A omega_lo^-m >= 2,
  the head is bounded by omega_lo (ln(2A) - m ln(omega_lo) + m).
* w -> inf: deg N_ref = deg N_w = n for every structure, so with B_imp = 0
  eps = a/(jw) + O(w^-2) and ln|1 + eps| = Re eps + O(|eps|^2) = O(w^-2): the tail
  beyond W is O(1/W).  The bound used is rigorous (up to floating-point rounding of
  the coefficients): for |eps| < 1, |ln|1+eps|| <= |Re eps| + |eps|^2 / (2 (1 - |eps|)),
  and for w >= W, |Re eps| = K_imp |P(x)| / Q(x) <= K_imp A_P / (B_Q x) and
  |eps|^2 <= K_imp^2 A_R / (B_Q x) (x = w^2; P, Q, R polynomial bounds below), hence
  tail <= c / W.  W is doubled until the bound is below ``tail_tol``.
  With B_imp > 0, eps -> B_imp lc(N_ref)/lc(N_w) != 0 and the integral diverges: a
  finite ``omega_max`` must then be given (and no tail bound is claimed).
"""
from __future__ import annotations

from dataclasses import dataclass, asdict
import math

import numpy as np
from scipy import integrate, optimize

from ..errors import SynthError
from .interval import kimp_interval
from ..model.core import Design, PortModel, polyval_asc


class MetricError(SynthError):
    """A metric is undefined for this design (e.g. no finite maximum safe K_imp)."""


@dataclass(frozen=True)
class ZRegion:
    """Z-region value [rad/s] with its error budget."""

    value: float            # integral over [0, omega_max] (or [0, inf) with the tail bound)
    k_imp: float            # K_imp of Z_u [N/m]
    omega_lo: float         # below: head bounded analytically [rad/s]
    omega_max: float        # truncation frequency W [rad/s]
    head_bound: float       # bound on the neglected integral over [0, omega_lo]
    tail_bound: float       # bound on the neglected integral over [W, inf) (inf if none)
    quad_error: float       # scipy.integrate.quad's error estimate on [omega_lo, W]
    breakpoints: int        # kinks / log-singularities passed to quad

    @property
    def error_bound(self) -> float:
        return self.head_bound + self.tail_bound + self.quad_error

    def to_dict(self) -> dict:
        d = asdict(self)
        d["error_bound"] = self.error_bound
        return d


def _abs_poly_sum(c, x0, shift):
    """sum_k |c_k| x0^(k - shift): bounds |sum c_k x^k| / x^shift for x >= x0 when k <= shift."""
    return float(sum(abs(ck) * x0 ** (k - shift) for k, ck in enumerate(c)))


def _poly_mul(a, b):
    return np.polynomial.polynomial.polymul(a, b)


def _axis_parts(c):
    """Real and imaginary parts of sum c_k (j w)^k as ascending polynomials in w."""
    n = len(c)
    re = np.zeros(n)
    im = np.zeros(n)
    for k, ck in enumerate(c):
        ph = k % 4
        if ph == 0:
            re[k] += ck
        elif ph == 1:
            im[k] += ck
        elif ph == 2:
            re[k] -= ck
        else:
            im[k] -= ck
    return re, im


def _even_to_x(c):
    """An even polynomial in w (ascending) as a polynomial in x = w^2."""
    return np.asarray(c[0::2], dtype=float)


class _Ratio:
    """eps(j w) = (K_imp + B_imp j w) N_ref(j w) / (j w N_w(j w)), vectorised."""

    def __init__(self, pm: PortModel, k_imp: float, b_imp: float):
        self.nw = [float(v) for v in pm.forms["N_w"]]
        self.nr = [float(v) for v in pm.forms["N_ref"]]
        while len(self.nw) > 1 and self.nw[-1] == 0:
            self.nw.pop()
        while len(self.nr) > 1 and self.nr[-1] == 0:
            self.nr.pop()
        self.k, self.b = k_imp, b_imp

    def eps(self, w):
        sj = 1j * np.asarray(w, dtype=float)
        return (self.k + self.b * sj) * polyval_asc(self.nr, sj) / (sj * polyval_asc(self.nw, sj))

    def integrand(self, w):
        """|ln|1 + eps(j w)|| (log1p form, accurate where eps is small)."""
        e = self.eps(w)
        # |1+e|^2 = 1 + 2 Re e + |e|^2
        return np.abs(0.5 * np.log1p(2.0 * e.real + (e.real ** 2 + e.imag ** 2)))

    def tail_constant(self, W: float):
        """c with integrand(w) <= c / w^2 for all w >= W (B_imp = 0), or None if not shown."""
        n = len(self.nw) - 1
        if len(self.nr) - 1 > n:
            return None
        X0 = W * W
        rw, iw = _axis_parts(self.nw)
        rr, ir = _axis_parts(self.nr)
        # Q(x) = |N_w|^2, R(x) = |N_ref|^2, w P(x) = Im[N_ref conj(N_w)] = ir rw - rr iw
        Q = _even_to_x(np.polynomial.polynomial.polyadd(_poly_mul(rw, rw), _poly_mul(iw, iw)))
        R = _even_to_x(np.polynomial.polynomial.polyadd(_poly_mul(rr, rr), _poly_mul(ir, ir)))
        im = np.polynomial.polynomial.polysub(_poly_mul(ir, rw), _poly_mul(rr, iw))
        # Re eps = K Im[N_ref conj N_w] / (w |N_w|^2) = K P(x)/Q(x); im is odd in w
        P = _even_to_x(np.asarray(im[1:], dtype=float))
        Q = np.asarray(Q[: n + 1], dtype=float)
        qn = Q[n]
        BQ = qn - sum(abs(Q[k]) * X0 ** (k - n) for k in range(n))
        if BQ <= 0:
            return None
        if n < 1 or (len(P) > n and any(v != 0 for v in P[n:])):
            return None  # deg P <= n - 1 holds for every structure; otherwise no bound
        AP = _abs_poly_sum(P[:n], X0, n - 1)
        AR = _abs_poly_sum(R[: n + 1], X0, n)
        k = abs(self.k)
        u2 = k * k * AR / (BQ * X0)   # bound on |eps|^2 at w >= W
        if u2 >= 0.25:
            return None
        u = math.sqrt(u2)
        return k * AP / BQ + k * k * AR / (2.0 * BQ * (1.0 - u))

    @property
    def dc_order(self) -> int:
        """m with eps ~ 1/s^m at s -> 0: 1 + the multiplicity of the zero of N_w at 0."""
        z = 0
        while z < len(self.nw) - 1 and self.nw[z] == 0:
            z += 1
        return 1 + z

    def head_constant(self, w0: float):
        """A with w^m |eps(j w)| <= A for 0 < w <= w0 (B_imp = 0, m = dc_order), or None."""
        nw = self.nw[self.dc_order - 1:]
        den = abs(nw[0]) - sum(abs(c) * w0 ** k for k, c in enumerate(nw) if k > 0)
        if den <= 0:
            return None
        num = sum(abs(c) * w0 ** k for k, c in enumerate(self.nr))
        return abs(self.k) * num / den


def _breakpoints(r: _Ratio, w_lo: float, w_hi: float, n: int = 4000) -> list[float]:
    """Frequencies where ln|1+eps| changes sign (kinks of |.|) or has a sharp minimum."""
    w = np.geomspace(w_lo, w_hi, n)
    e = r.eps(w)
    lg = 0.5 * np.log1p(2.0 * e.real + (e.real ** 2 + e.imag ** 2))
    pts = []

    def f(lw):
        ee = r.eps(math.exp(lw))
        return 0.5 * math.log1p(2.0 * ee.real + abs(ee) ** 2)

    for i in np.nonzero(np.sign(lg[:-1]) * np.sign(lg[1:]) < 0)[0]:
        try:
            pts.append(math.exp(optimize.brentq(f, math.log(w[i]), math.log(w[i + 1]), xtol=1e-13)))
        except ValueError:
            pts.append(float(w[i]))
    mag = np.abs(1.0 + e)
    for i in range(1, n - 1):  # deep minima of |1 + eps| (near-zeros of Z_u on the axis)
        if mag[i] < mag[i - 1] and mag[i] <= mag[i + 1] and mag[i] < 0.5:
            pts.append(float(w[i]))
    return sorted(set(pts))


def z_region_value(design: Design, k_imp: float | None = None, *, omega_max: float | None = None,
                   omega_lo: float = 1e-12, tail_tol: float = 1e-9, epsrel: float = 1e-10) -> ZRegion:
    """Z-region [rad/s] of ``design`` with Z_u at ``k_imp`` (default: the design's K_imp).

    ``omega_max`` None integrates to infinity with a rigorous tail bound <= ``tail_tol``
    (B_imp must be 0); a finite ``omega_max`` truncates there (tail not bounded).
    """
    g = design.gains
    k = g.K_imp if k_imp is None else float(k_imp)
    if not (math.isfinite(k) and k >= 0):
        raise MetricError(f"Z-region needs a finite K_imp >= 0, got {k!r}")
    pm = PortModel.from_design(design.with_gains(K_imp=k))
    r = _Ratio(pm, k, g.B_imp)
    if k == 0.0 and g.B_imp == 0.0:
        return ZRegion(0.0, k, omega_lo, 0.0 if omega_max is None else omega_max, 0.0, 0.0, 0.0, 0)
    if all(c == 0 for c in r.nw):
        raise MetricError("Z_l is identically zero: Z-region undefined")
    if omega_max is None and g.B_imp != 0.0:
        raise MetricError("with B_imp > 0, Z_u and Z_l differ at high frequency and the "
                          "Z-region diverges; give a finite omega_max")
    # head [0, omega_lo]
    head = math.inf
    if g.B_imp == 0.0:
        A, m = r.head_constant(omega_lo), r.dc_order
        if A is not None and A / omega_lo ** m >= 2.0:
            # |eps| >= 2 on (0, omega_lo] so 0 < ln|1+eps| <= ln(1 + A w^-m) <= ln(2 A w^-m)
            head = omega_lo * (math.log(2.0 * A) - m * math.log(omega_lo) + m)
    # truncation W
    if omega_max is None:
        roots = np.concatenate([np.abs(np.polynomial.polynomial.polyroots(r.nw)),
                                np.abs(np.polynomial.polynomial.polyroots(r.nr))
                                if len(r.nr) > 1 else np.zeros(0)])
        W = 10.0 * max(1.0, float(np.max(roots)) if roots.size else 1.0, abs(k) * abs(r.nr[-1] / r.nw[-1]))
        tail = math.inf
        for _ in range(200):
            c = r.tail_constant(W)
            if c is not None and c / W <= tail_tol:
                tail = c / W
                break
            W *= 2.0
        if not math.isfinite(tail):
            raise MetricError("could not bound the Z-region tail")
    else:
        W, tail = float(omega_max), math.inf
    pts = _breakpoints(r, omega_lo, W)
    lpts = [math.log(p) for p in pts if omega_lo < p < W]

    def h(u):
        w = math.exp(u)
        return float(r.integrand(w)) * w

    a, b = math.log(omega_lo), math.log(W)
    edges = [a] + lpts + [b]
    val, errsum = 0.0, 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):  # one quad per smooth piece
        if hi <= lo:
            continue
        v, e = integrate.quad(h, lo, hi, epsabs=0.0, epsrel=epsrel, limit=400)
        val += v
        errsum += e
    return ZRegion(val, k, omega_lo, W, head, tail, errsum, len(lpts))


def z_region_result(design: Design, port: str = "load", **kw) -> ZRegion:
    """Z-region with Z_u at the maximum safe K_imp at ``port`` (the design's K_imp ignored)."""
    iv = kimp_interval(design, port)
    if not iv.feasible:
        raise MetricError(f"{design.structure.label}: no passive K_imp at the {port} port")
    if not math.isfinite(iv.hi):
        raise MetricError(f"{design.structure.label}: K_imp is unbounded at the {port} port")
    return z_region_value(design, iv.hi, **kw)


def z_region(design: Design, port: str = "load") -> float:
    """Z-region [rad/s] of ``design`` at its maximum safe K_imp at ``port`` (a float)."""
    return z_region_result(design, port).value


@dataclass(frozen=True)
class Bandwidth:
    """-3 dB torque-tracking bandwidth with the load fixed."""

    omega: float        # [rad/s]; inf if |T| never falls 3 dB below |T(0)|
    dc_gain: float      # T(0) = N_ref(0)/Delta(0)

    @property
    def f_hz(self) -> float:
        return self.omega / (2.0 * math.pi)


def torque_bandwidth(design: Design, omega_min: float = 1e-3, omega_max: float = 1e7,
                     points: int = 4000) -> Bandwidth:
    """Lowest w where |T(j w)| = |T(0)|/sqrt(2), T = tau_s/tau_ref with omega_l = 0.

    Relative to the DC gain T(0) (which is K_p/(K_p+1) < 1 for the PD loop without
    feedforward), not to 1.  Bracketed on a log grid, refined by Brent's method.
    """
    pm = PortModel.from_design(design)
    dc = float(pm.forms["N_ref"][0] / pm.forms["Delta"][0])
    if dc == 0.0:
        raise MetricError("torque tracking has zero DC gain")
    target = abs(dc) / math.sqrt(2.0)
    w = np.geomspace(omega_min, omega_max, points)
    m = np.abs(pm.torque_tracking(w)) - target
    below = np.nonzero(m < 0)[0]
    if below.size == 0:
        return Bandwidth(math.inf, dc)
    i = int(below[0])
    if i == 0:
        return Bandwidth(omega_min, dc)

    def f(lw):
        return float(np.abs(pm.torque_tracking(math.exp(lw)))) - target

    lw = optimize.brentq(f, math.log(w[i - 1]), math.log(w[i]), xtol=1e-14)
    return Bandwidth(math.exp(lw), dc)
