"""Second, independent passivity certificate: the KYP (positive-real) LMI.

The exact certificate (:mod:`synth.certification.certify`) decides Re Z_s(jw) + shift >= margin by
exact real-root isolation on the real-part polynomial.  This module answers the same question
a different way: it builds a state-space realisation of the port from the polynomial
forms, and solves the Kalman-Yakubovich-Popov LMI with cvxpy and Clarabel.  The two
share only the block equations (:func:`synth.model.core.coefficient_forms`) and the exact
Routh test of Delta.  The transformation (``docs/certification.md``, "Second
certificate: KYP LMI"):

1. **Pole at s = 0.**  Z_s = n / (s Delta) with n = s N_w + (K_imp + B_imp s) N_ref.
   Its residue at 0 is r0 = K_imp N_ref(0) / Delta(0) (must be >= 0); r0/s is lossless
   (Re r0/(jw) = 0), so Z_s = r0/s + Z' with Z' = n'/Delta, n' = (n - r0 Delta)/s, by
   exact division in rational arithmetic (the constant term of n - r0 Delta is exactly 0).
   A polynomial part of n'/Delta of degree 1 with positive slope is lossless too and is
   removed the same way; a higher degree is not positive real.  Delta must be Hurwitz
   (exact Routh array, :func:`synth.certification.certify.routh_hurwitz`).
2. **Scaling.**  Parameters span eleven orders of magnitude, so frequency is scaled,
   s = w0 sigma, with w0 = |Delta(0)/Delta_d|^(1/d) (the geometric mean of the root
   magnitudes of Delta), Delta is made monic in sigma, and impedance is scaled by z0
   (the sampled peak of |Z'| on the axis; only a scale): Z~(sigma) = Z'(w0 sigma) / z0.  All of
   this is exact on the rational values of w0 and z0; frequency scaling does not change
   the values Re Z' takes on the axis, so nu = z0 nu~.
3. **Realisation.**  Controllable canonical form (A, B, C, D) of Z~ (controllable, so
   the non-strict KYP lemma holds even for a non-minimal realisation with cancelled
   feedforward modes), balanced by a diagonal similarity T from
   :func:`scipy.linalg.matrix_balance` of [[A, B], [C, 0]] normalised so the input and
   output are not scaled (MATLAB's ``ssbal``): A <- T^-1 A T, B <- T^-1 B, C <- C T.
   If Clarabel fails on it (seen for a closed-loop mode with damping ratio ~ 5e-4), the
   SDP is solved again on the Gramian-balanced realisation (equal diagonal Gramians),
   when that exists (the realisation is numerically minimal); its P is mapped back.
4. **Index SDP.**  maximise nu~ subject to
   [[A'P + PA, PB - C'], [B'P - C, 2 nu~ - 2 D]] <= 0, P = P'.  By the KYP lemma the
   optimum is nu~ = inf_w Re Z~(j sigma) (w = inf included), the input-feedforward
   passivity index; nu = z0 nu~, and the port margin is nu + shift (shift = B_l at the
   load port: Re{J_l s + B_l + Z_s} = Re Z' + B_l and J_l s is lossless).
5. **Certified bracket.**  The verdict does not rest on solver tolerances.  From the
   solver's P a lower bound is certified exactly: P_e = P + e Q (A'Q + QA = -I) for a few
   e, and in rational arithmetic on the *exact* realisation of Z~ (the float one is its
   rounding; the balancing similarity is powers of two) nu(P_e) = D - R'(-L)^-1 R / 2,
   L = A'P_e + P_e A, R = P_e B - C', is computed when -L is exactly positive definite
   (LDL' pivots).  Then the KYP matrix is <= 0 at nu(P_e) exactly, so Re Z~ >= nu(P_e) at
   every frequency (KYP sufficiency needs P symmetric only, not P >= 0, and A without
   imaginary-axis eigenvalues: Delta is Hurwitz by the exact Routh test).  If the SDP's P
   sits on the boundary of the LMI and certifies less than nu~ - 1e-9 (1 + |nu~|), a
   back-off SDP (max t s.t. KYP(P, nu~ - delta) <= -t I) supplies a strictly feasible P.
   The upper bound is an exact value of Re Z~(j sigma) at the (refined, sampled) minimiser,
   at sigma = 0, or at sigma = inf.  Decision, exact on the float bounds:
   "passive" iff lower + c > 0, "not passive" iff upper + c < 0, c = (shift - required)/z0.
6. **Boundary.**  Otherwise (the requirement inside [lower, upper]): when the exact
   real-part polynomial P(x) of G = Z~ + c
   (x = sigma^2) touches 0 at an end of the axis
   (P(0) = 0, or deg P < d, as at the spring port, where Z' is strictly proper and
   Re Z' -> 0), the
   ends are divided out exactly: P_w(x) = (1 + x)^a P(x) / x^b (b the order of the zero
   at x = 0, a = d - deg P + b), a positive weight on x > 0, so P >= 0 iff P_w >= 0; the
   proper F = f/Delta~ with Re F(j sigma) = P_w / |Delta~|^2 is found by solving
   Ev[f(s) Delta~(-s)] = P_w(-s^2) exactly (unique since Delta~ is Hurwitz), and the
   certified bracket of min Re F decides against 0.  An interior tangency stays
   "unknown".

A failed solve gives no lower bound, hence never "passive" (it can still give "not
passive" from the exact upper bound).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from fractions import Fraction
import math
import warnings

import numpy as np
import scipy.linalg

from .certify import PORTS, routh_hurwitz
from ..display import fmt
from ..errors import CertificationError
from ..model.blocks import port_numerator
from ..model.core import Design, coefficient_forms
from ..status import SolverStatus, Verdict, from_cvxpy
from .polynomials import frac_polyval, trim
from ..units import units_of

METHOD = "kyp-lmi (cvxpy/clarabel)"
VERDICTS = ("passive", "not passive", "unknown")

#: Clarabel tolerance ladder (gap and feasibility) tried in order when the caller passes
#: no options; the first "optimal" solve is used.  The verdict does not rest on these
#: tolerances: it uses the exactly certified bracket of :func:`primal_lower_bound` (from
#: the solver's P) and :func:`point_upper_bound`.
CLARABEL_LADDER = (1e-10, 1e-9, 1e-8)


@dataclass(frozen=True)
class LmiCertificate:
    """KYP-LMI passivity certificate of one port of one design (never a bare bool)."""

    port: str
    verdict: Verdict        # passive | not passive | unknown
    passive: bool           # verdict == 'passive'
    nu: float               # input-feedforward index of Z': inf_w Re Z'(jw) [N s/m] (nan if not solved)
    margin: float           # nu + shift (shift = B_l at the load port) [N s/m]
    solver_status: str      # cvxpy's status text of each solve made (raw)
    method: str = METHOD
    tolerances: dict = field(default_factory=dict)
    required_margin: float = 0.0
    stable: bool = False    # Delta Hurwitz (exact Routh)
    residue_ok: bool = False
    reason: str = ""
    kind: str = field(default="linear", compare=False)   # units of the repr, not in to_dict

    def __repr__(self) -> str:
        return (f"LmiCertificate({self.port} port: {self.verdict}, margin {fmt(self.margin)} "
                f"{units_of(self.kind).damping} (KYP LMI), solver {self.solver}"
                f"{'' if self.passive or not self.reason else '; ' + self.reason})")

    @property
    def solver(self) -> SolverStatus:
        """The translation of the last solve's status (:func:`synth.status.from_cvxpy`)."""
        return from_cvxpy(self.solver_status.rsplit(": ", 1)[-1].split(" / ")[-1])

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("kind")
        d["verdict"] = str(self.verdict)
        d["solver"] = str(self.solver)
        for k in ("nu", "margin"):
            if not math.isfinite(d[k]):
                d[k] = None  # JSON has no nan
        return d


# --- exact polynomial helpers (ascending Fraction lists) ------------------------

def _add(a, b):
    n = max(len(a), len(b))
    return trim([(a[i] if i < len(a) else 0) + (b[i] if i < len(b) else 0) for i in range(n)])


def _mul(a, b):
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x:
            for j, y in enumerate(b):
                out[i + j] += x * y
    return trim(out)


def _divmod(num, den):
    """Exact polynomial division num = q den + r, deg r < deg den."""
    num, den = trim(num), trim(den)
    r = list(num)
    dq = len(num) - len(den)
    if dq < 0:
        return [Fraction(0)], r
    q = [Fraction(0)] * (dq + 1)
    for k in range(dq, -1, -1):
        coef = r[k + len(den) - 1] / den[-1]
        q[k] = coef
        if coef:
            for j, dj in enumerate(den):
                r[k + j] -= coef * dj
    return trim(q), trim(r[:len(den) - 1] or [Fraction(0)])


def _mirror(a):
    """a(-s)."""
    return [c if k % 2 == 0 else -c for k, c in enumerate(a)]


def even_part_in_x(g, h):
    """P(x) with P(w^2) = Re{g(jw) h(-jw)}, i.e. Ev[g(s) h(-s)] at s^2 = -x (ascending)."""
    p = _mul(g, _mirror(h))
    return trim([p[2 * i] * (-1) ** i for i in range((len(p) + 1) // 2)])


def _solve_exact(M, rhs):
    """Gauss-Jordan elimination over the rationals."""
    n = len(rhs)
    a = [list(row) + [r] for row, r in zip(M, rhs)]
    for col in range(n):
        piv = next((i for i in range(col, n) if a[i][col] != 0), None)
        if piv is None:
            raise CertificationError("singular system while weighting the real part")
        a[col], a[piv] = a[piv], a[col]
        pv = a[col][col]
        a[col] = [v / pv for v in a[col]]
        for i in range(n):
            if i != col and a[i][col] != 0:
                f = a[i][col]
                a[i] = [v - f * w for v, w in zip(a[i], a[col])]
    return [a[i][n] for i in range(n)]


def numerator_with_real_part(delta, pw):
    """f with deg f <= d and Ev[f(s) delta(-s)] = pw(-s^2) (delta Hurwitz, deg pw <= d)."""
    d = len(delta) - 1
    dm = _mirror(delta)
    M = [[Fraction(0)] * (d + 1) for _ in range(d + 1)]
    for i in range(d + 1):          # coefficient of s^(2i)
        for j in range(d + 1):      # unknown f_j
            k = 2 * i - j
            if 0 <= k <= d:
                M[i][j] = dm[k]
    rhs = [(pw[i] if i < len(pw) else Fraction(0)) * (-1) ** i for i in range(d + 1)]
    return trim(_solve_exact(M, rhs))


# --- the port, scaled -------------------------------------------------------------

@dataclass(frozen=True)
class ScaledPort:
    """Z'(w0 sigma) / z0 = num(sigma) / den(sigma) + d0, exact; den monic and Hurwitz."""

    w0: Fraction            # frequency scale [rad/s]
    z0: Fraction            # impedance scale [N s/m]
    num: list               # strictly proper part numerator, ascending in sigma
    den: list               # monic Delta~(sigma), ascending
    d0: Fraction            # feedthrough of Z~
    r0: Fraction            # residue of Z_s at s = 0 [N/m]
    lossless_s: Fraction    # coefficient of a removed lossless s term [N s^2/m]


def port_polynomials(design: Design):
    """Exact (n, Delta, N_ref) of Z_s = n / (s Delta), ascending Fraction lists."""
    g = design.gains
    f = coefficient_forms(design.plant, design.structure, g.K_p, g.K_d, g.w_q, g.q_damping,
                          exact=True)
    K_imp, B_imp = Fraction(g.K_imp), Fraction(g.B_imp)
    nw, nref = list(f["N_w"]), list(f["N_ref"])
    n = port_numerator(nw, nref, K_imp, B_imp)   # s N_w + (K_imp + B_imp s) N_ref
    return n, trim(f["Delta"]), nref


def _log_abs(q: Fraction) -> float:
    return math.log(abs(q.numerator)) - math.log(q.denominator)


def scale_port(n, delta) -> ScaledPort:
    """Remove the pole at 0 and lossless s term, scale s = w0 sigma and Z = z0 Z~ (exact)."""
    if delta[0] == 0:
        raise CertificationError("Delta(0) = 0: the pole of Z_s at s = 0 is not simple")
    r0 = n[0] / delta[0]
    rest = _add(n, [-r0 * c for c in delta])
    if rest[0] != 0:  # cannot happen: n(0) = r0 Delta(0) by definition of r0
        raise CertificationError("internal: n - r0 Delta not divisible by s")
    nprime = trim(rest[1:] or [Fraction(0)])
    q, r = _divmod(nprime, delta)
    if len(q) > 2:
        raise ValueError("improper")
    lossless = q[1] if len(q) == 2 else Fraction(0)
    d0 = q[0]
    d = len(delta) - 1
    w0 = Fraction(math.exp((_log_abs(delta[0]) - _log_abs(delta[-1])) / d)) if d else Fraction(1)
    lead = delta[-1] * w0 ** d
    den = [c * w0 ** k / lead for k, c in enumerate(delta)]
    num = [c * w0 ** k / lead for k, c in enumerate(r)]
    z0f = _peak_magnitude(num, den, float(d0))
    z0 = Fraction(z0f) if z0f > 0 and math.isfinite(z0f) else Fraction(1)
    num = [c / z0 for c in num]
    return ScaledPort(w0=w0, z0=z0, num=trim(num), den=den, d0=d0 / z0, r0=r0,
                      lossless_s=lossless)


def _log_sigma_span(den, pad: float):
    """log10 of the scaled-frequency range to sample: ``pad`` decades beyond the smallest
    and largest root magnitudes of ``den`` (ascending coefficients); [-pad, pad] if none."""
    dn = [float(c) for c in den]
    mags = np.abs(np.roots(dn[::-1])) if len(dn) > 1 else np.array([])
    mags = mags[mags > 0]
    if not len(mags):
        return -pad, pad
    return np.log10(mags.min()) - pad, np.log10(mags.max()) + pad


def _peak_magnitude(num, den, d0) -> float:
    """max |num/den + d0| on the axis, sampled (only a scale: the certificate never uses it
    as a bound), over sigma from 1e-2 x the smallest to 1e2 x the largest root magnitude."""
    dn = np.array([float(c) for c in den])
    nn = np.array([float(c) for c in num])
    lo, hi = _log_sigma_span(den, 2)
    sig = 1j * np.logspace(lo, hi, 200)
    z = np.polyval(nn[::-1], sig) / np.polyval(dn[::-1], sig) + d0
    return float(np.max(np.abs(z)))


def realisation(num, den, d0):
    """Balanced controllable canonical form of num/den + d0 (den monic, float arrays)."""
    d = len(den) - 1
    a = np.array([float(c) for c in den[:-1]])
    A = np.zeros((d, d))
    A[:-1, 1:] = np.eye(d - 1)
    A[-1, :] = -a
    B = np.zeros((d, 1))
    B[-1, 0] = 1.0
    C = np.zeros((1, d))
    cf = [float(c) for c in num]
    C[0, :len(cf)] = cf
    M = np.block([[A, B], [C, np.zeros((1, 1))]])
    _, (scale, _perm) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    t = scale[:d] / scale[d]
    A = A * t[None, :] / t[:, None]
    B = B / t[:, None]
    C = C * t[None, :]
    return A, B, C, float(d0), t


# --- the SDP ------------------------------------------------------------------------

_PROBLEMS: dict = {}


def _kyp(A, B, C, P, nu, D):
    import cvxpy as cp

    top = cp.hstack([A.T @ P + P @ A, P @ B - C.T])
    bot = cp.hstack([B.T @ P - C, cp.reshape(2 * nu - 2 * D, (1, 1), order="C")])
    M = cp.vstack([top, bot])
    return (M + M.T) / 2  # cvxpy needs an explicitly symmetric argument


def _problem(d: int, backoff: bool = False):
    """A DPP-compiled SDP of state dimension d (cached: the compile is the slow part).

    ``backoff=False``: the index SDP, max nu s.t. KYP(P, nu) <= 0.
    ``backoff=True``: max t s.t. KYP(P, nu_b) <= -t I, t <= 1, for a fixed nu_b below the
    index: a P with a strict margin, so that the exact check of :func:`primal_lower_bound`
    succeeds where the index SDP's P sits on the boundary (-L nearly singular).
    """
    import cvxpy as cp

    key = (d, backoff)
    if key not in _PROBLEMS:
        A = cp.Parameter((d, d), name="A")
        B = cp.Parameter((d, 1), name="B")
        C = cp.Parameter((1, d), name="C")
        D = cp.Parameter(name="D")
        P = cp.Variable((d, d), symmetric=True, name="P")
        if backoff:
            nub = cp.Parameter(name="nu_b")
            t = cp.Variable(name="t")
            cons = [_kyp(A, B, C, P, nub, D) + t * np.eye(d + 1) << 0, t <= 1]
            _PROBLEMS[key] = (cp.Problem(cp.Maximize(t), cons), (A, B, C, D, nub), P, t, cons[0])
        else:
            nu = cp.Variable(name="nu")
            cons = [_kyp(A, B, C, P, nu, D) << 0]
            _PROBLEMS[key] = (cp.Problem(cp.Maximize(nu), cons), (A, B, C, D), P, nu, cons[0])
    return _PROBLEMS[key]


@dataclass(frozen=True)
class IndexSolve:
    """One index SDP (scaled units): the solver's nu~, and a certified bracket of inf Re G.

    ``lower`` <= inf_w Re G(jw) <= ``upper`` for the exact rational G (not its float
    realisation): ``lower`` from the solver's P by an exact-rational Schur complement
    (:func:`primal_lower_bound`), ``upper`` an exact value of Re G at one frequency
    (:func:`point_upper_bound`).  Both are rounded outwards to floats.  nan if unavailable.
    """

    nu: float
    status: str
    residual: float
    lower: float
    upper: float
    options: dict
    worst_sigma: float = math.nan   # scaled frequency of ``upper`` (inf: sigma -> inf)


def _round_down(q: Fraction) -> float:
    f = float(q)
    return math.nextafter(f, -math.inf) if Fraction(f) > q else f


def _round_up(q: Fraction) -> float:
    f = float(q)
    return math.nextafter(f, math.inf) if Fraction(f) < q else f


def exact_realisation(num, den, d0, t, scale=Fraction(1)):
    """The balanced companion form of (num/den + d0)/scale in exact rationals.

    The float :func:`realisation` is this with every entry rounded (the similarity t is a
    vector of powers of two, so it is exact); this one realises the exact rational function.
    Returns (A, B, C, D): A a list of rows, B and C lists, D a Fraction.
    """
    d = len(den) - 1
    tq = [Fraction(float(v)) for v in t]
    A = [[Fraction(0)] * d for _ in range(d)]
    for i in range(d - 1):
        A[i][i + 1] = tq[i + 1] / tq[i]
    for j in range(d):
        A[d - 1][j] = -Fraction(den[j]) / den[-1] * tq[j] / tq[d - 1]
    B = [Fraction(0)] * (d - 1) + [1 / tq[d - 1]]
    C = [(Fraction(num[j]) if j < len(num) else Fraction(0)) * tq[j] / scale for j in range(d)]
    return A, B, C, Fraction(d0) / scale


def exact_schur_index(Aq, Bq, Cq, Dq, P):
    """nu(P) = D - R' (-L)^-1 R / 2 exactly (L = A'P + PA, R = PB - C'), or None unless
    -L is positive definite.  Then [[L, R], [R', 2 nu - 2 D]] <= 0 at nu = nu(P) exactly,
    and by the KYP lemma (sufficiency; P symmetric of any sign, A without imaginary-axis
    eigenvalues) Re G(jw) >= nu(P) at every w, w = inf included.

    Aq is a companion form (superdiagonal and last row), Bq = b e_d: L is formed in O(d^2).
    """
    d = len(Aq)
    Pq = [[Fraction(float(P[i, j])) for j in range(d)] for i in range(d)]
    for i in range(d):  # exactly symmetric
        for j in range(i):
            Pq[i][j] = Pq[j][i]
    last = Aq[d - 1]
    # (PA)[i][j] = P[i][j-1] A[j-1][j] + P[i][d-1] A[d-1][j]
    PA = [[(Pq[i][j - 1] * Aq[j - 1][j] if j > 0 else Fraction(0)) + Pq[i][d - 1] * last[j]
           for j in range(d)] for i in range(d)]
    H = [[-(PA[i][j] + PA[j][i]) for j in range(d)] for i in range(d)]
    R = [Pq[i][d - 1] * Bq[d - 1] - Cq[i] for i in range(d)]
    q = Fraction(0)
    for k in range(d):  # symmetric Gaussian elimination = LDL'
        piv = H[k][k]
        if piv <= 0:
            return None
        q += R[k] * R[k] / piv
        for i in range(k + 1, d):
            f = H[i][k] / piv
            if f:
                Hi, Hk = H[i], H[k]
                for j in range(k + 1, d):
                    Hi[j] -= f * Hk[j]
                R[i] -= f * R[k]
    return Dq - q / 2


def _float_schur_index(A, B, C, D, P):
    L = A.T @ P + P @ A
    L = (L + L.T) / 2
    try:
        F = np.linalg.cholesky(-L)
    except np.linalg.LinAlgError:
        return -math.inf
    w = scipy.linalg.solve_triangular(F, P @ B - C.T, lower=True)
    return D - (w.T @ w).item() / 2


#: e-shifts tried on the solver's P (P + e ||P|| Q / ||Q||, A'Q + QA = -I)
E_SHIFTS = (0.0, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)


def primal_lower_bound(exact, A, B, C, D, P, tries: int = 3) -> float:
    """A certified lower bound of inf_w Re G(jw) for the exact G of ``exact``, from a P.

    P is shifted along Q (A'Q + QA = -I, so that L_e = A'P_e + P_e A < 0 for e large
    enough); the shifts are screened in floating point and the best ``tries`` are checked
    exactly (:func:`exact_schur_index`, in rationals on the exact realisation: no rounding
    and no realisation error enter).  The best exact value, rounded down, is returned; nan
    if no shift gives an exactly negative definite L_e.
    """
    d = A.shape[0]
    try:
        Q = lyapunov(A.T, -np.eye(d))
    except (np.linalg.LinAlgError, ValueError, scipy.linalg.LinAlgError):
        Q = -np.eye(d)
    Q = (Q + Q.T) / 2
    k = max(float(np.linalg.norm(P, 2)), 1e-300) / max(float(np.linalg.norm(Q, 2)), 1e-300)
    cand = []
    for e in E_SHIFTS:
        Pe = P + (e * k) * Q
        v = _float_schur_index(A, B, C, D, Pe)
        if math.isfinite(v):
            cand.append((v, e, Pe))
    cand.sort(key=lambda c: -c[0])
    best = None
    for v, e, Pe in cand[:tries]:
        val = exact_schur_index(*exact, Pe)
        if val is not None and (best is None or val > best):
            best = val
            if v - float(val) <= 1e-12 * (1 + abs(v)):
                break  # the exact value confirms the float screen
    return _round_down(best) if best is not None else math.nan


def point_upper_bound(num, den, d0, scale=Fraction(1)):
    """(upper, sigma): the exact value of Re (num/den + d0)(j sigma) / scale at the sampled
    minimiser (refined), and at sigma = 0 and inf; the smallest, rounded up.  Any value of
    Re G is an upper bound of inf Re G: nothing is assumed.  (This replaces a weak-duality
    bound from the dual matrix: at the optimum the dual X has rank <= 2, one worst
    frequency, so X could not be certified positive definite and that bound was unavailable
    for most designs.)
    """
    import scipy.optimize

    pn = even_part_in_x(num, den)      # Re{num(j s) den(-j s)} in x = s^2
    dd = even_part_in_x(den, den)      # |den(j s)|^2
    d0q = Fraction(d0)

    def exact(x: Fraction):
        return (d0q + frac_polyval(pn, x) / frac_polyval(dd, x)) / scale

    pnf = np.array([float(c) for c in pn][::-1])
    ddf = np.array([float(c) for c in dd][::-1])

    def re(ls):  # float Re at sigma = 10**ls
        x = 10.0 ** (2 * ls)
        return float(np.polyval(pnf, x) / np.polyval(ddf, x))

    lo, hi = _log_sigma_span(den, 3)
    ls = np.linspace(lo, hi, 300)
    vals = np.array([re(v) for v in ls])
    best = (exact(Fraction(0)), 0.0)
    inf_val = d0q / scale  # num/den strictly proper: Re -> d0 as sigma -> inf
    if inf_val < best[0]:
        best = (inf_val, math.inf)
    for i in np.argsort(vals)[:4]:
        a, b = ls[max(i - 1, 0)], ls[min(i + 1, len(ls) - 1)]
        try:
            r = scipy.optimize.minimize_scalar(re, bounds=(a, b), method="bounded",
                                               options={"xatol": 1e-13})
            cands = (ls[i], float(r.x))
        except (ValueError, FloatingPointError):
            cands = (ls[i],)
        for c in cands:
            sig = 10.0 ** c
            v = exact(Fraction(sig) ** 2)
            if v < best[0]:
                best = (v, sig)
    return _round_up(best[0]), best[1]


def _solve_once(A, B, C, D, solver, opts):
    import cvxpy as cp

    prob, (pA, pB, pC, pD), P, nu, _con = _problem(A.shape[0])
    pA.value, pB.value, pC.value, pD.value = A, B, C, D
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "solution may be inaccurate": status says it
            # warm_start=False: cvxpy's Clarabel interface otherwise reuses the previous
            # solver object *and its settings* (a max_iter of an earlier call leaks into
            # later ones), and the result depends on the previous design.
            prob.solve(solver=solver, warm_start=False, **opts)
    except cp.error.SolverError as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        return math.nan, f"solver error: {msg}", math.inf, None
    status = str(prob.status)
    if prob.status != cp.OPTIMAL or nu.value is None or P.value is None:
        return math.nan, status, math.inf, None
    Pv = (P.value + P.value.T) / 2
    v = float(nu.value)
    M = np.block([[A.T @ Pv + Pv @ A, Pv @ B - C.T], [B.T @ Pv - C, np.array([[2 * v - 2 * D]])]])
    M = (M + M.T) / 2
    lam = float(np.max(np.linalg.eigvalsh(M)))
    residual = max(lam, 0.0) / max(1.0, float(np.linalg.norm(M, 2)))
    return v, status, residual, Pv


def _backoff_P(A, B, C, D, nub, solver, opts):
    """P with KYP(P, nub) <= -t I, t > 0 maximal (None if the solve fails)."""
    import cvxpy as cp

    prob, (pA, pB, pC, pD, pn), P, t, _con = _problem(A.shape[0], backoff=True)
    pA.value, pB.value, pC.value, pD.value, pn.value = A, B, C, D, nub
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob.solve(solver=solver, warm_start=False, **opts)
    except cp.error.SolverError:
        return None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or P.value is None:
        return None
    return (P.value + P.value.T) / 2


#: relative back-offs (of 1 + |nu~|) tried when the index SDP's own P certifies less
BACKOFFS = (1e-9, 1e-7)


def solve_index(A, B, C, D, solver="CLARABEL", solver_opts=None):
    """max nu s.t. the KYP LMI of (A, B, C, D - nu) <= 0 (nu~ in scaled units).

    Returns (nu, status, residual, P, options); nu is nan unless a solve was optimal.
    """
    if solver_opts is None and solver == "CLARABEL":
        rungs = [{"tol_gap_abs": t, "tol_gap_rel": t, "tol_feas": t} for t in CLARABEL_LADDER]
    else:
        rungs = [dict(solver_opts or {})]
    statuses = []
    for opts in rungs:
        v, status, residual, P = _solve_once(A, B, C, D, solver, opts)
        statuses.append(status)
        if math.isfinite(v):
            return v, status, residual, P, opts
    return math.nan, " / ".join(statuses), math.inf, None, rungs[-1]


def lyapunov(A, Q):
    """X with A X + X A' = Q (scipy), silent on A's near-zero eigenvalue sums.

    scipy warns ("eigenvalue pair whose sum is very close to or exactly zero") for a
    lightly damped or near-integrating A and perturbs the solve.  Neither use here can
    change a verdict: the shift direction of :func:`primal_lower_bound` and the balanced
    coordinates of :func:`gramian_balanced` only propose a P, which is then checked exactly
    in rationals (:func:`exact_schur_index`); a bad X gives a worse or no bound, never a
    false one.  So the warning is handled here and not shown.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*eigenvalue pair whose sum", category=RuntimeWarning)
        return scipy.linalg.solve_continuous_lyapunov(A, Q)


def gramian_balanced(A, B, C):
    """Balanced realisation (equal, diagonal Gramians) of a stable (A, B, C), or None.

    Returns (Ti A T, Ti B, C T, Ti).  None when the realisation is not numerically
    minimal (the Cholesky factor of the controllability Gramian fails, or the
    transformation is ill-conditioned).
    """
    try:
        Wc = lyapunov(A, -B @ B.T)
        Wo = lyapunov(A.T, -C.T @ C)
        L = np.linalg.cholesky((Wc + Wc.T) / 2)
        U, S, _ = np.linalg.svd(L.T @ ((Wo + Wo.T) / 2) @ L)
        if S[-1] <= 1e-24 * S[0]:
            return None
        T = L @ U @ np.diag(S ** -0.25)
        if np.linalg.cond(T) > 1e12:
            return None
        Ti = np.linalg.inv(T)
    except (np.linalg.LinAlgError, ValueError, scipy.linalg.LinAlgError):
        return None
    return Ti @ A @ T, Ti @ B, C @ T, Ti


def certified_bracket(exact, A, B, C, D, upper, solver="CLARABEL", solver_opts=None):
    """Solve the index SDP and certify a lower bound of inf Re G.  Returns (IndexSolve, name).

    ``exact`` is the exact realisation of which (A, B, C, D) is the float rounding, and
    ``upper`` = (value, sigma) from :func:`point_upper_bound`.  The SDP runs on the ssbal
    companion realisation; if it fails there (a lightly damped mode, damping ratio ~ 1e-4,
    makes that LMI so badly conditioned that Clarabel stops short), on a Gramian-balanced
    one.  A P found in balanced coordinates is mapped back, P = Ti' P_b Ti: any symmetric
    P is a valid candidate, since the exact check runs on the exact companion form.  If the
    SDP's own P certifies a bound more than 1e-9 (1 + |nu~|) below nu~ (it sits on the
    boundary of the LMI), a back-off SDP at nu~ - delta (1 + |nu~|), delta in
    :data:`BACKOFFS`, supplies a strictly feasible P.
    """
    up, sig = upper
    nu, status, residual, P, opts = solve_index(A, B, C, D, solver, solver_opts)
    how, coords = "companion, ssbal", (A, B, C, None)
    if not math.isfinite(nu):
        bal = gramian_balanced(A, B, C)
        if bal is None:
            how = "companion, ssbal (Gramian balancing not applicable)"
        else:
            nu2, status2, residual2, P2, opts2 = solve_index(*bal[:3], D, solver, solver_opts)
            if math.isfinite(nu2):
                how = f"Gramian-balanced (companion: {status})"
                nu, status, residual, opts, coords = nu2, status2, residual2, opts2, bal
                P = bal[3].T @ P2 @ bal[3]
                P = (P + P.T) / 2
            else:
                status = f"companion: {status}; Gramian-balanced: {status2}"
    if not math.isfinite(nu):
        return IndexSolve(math.nan, status, math.inf, math.nan, up, opts, sig), how
    lower = primal_lower_bound(exact, A, B, C, D, P)
    for delta in BACKOFFS:
        if math.isfinite(lower) and nu - lower <= 1e-9 * (1 + abs(nu)):
            break
        nub = nu - delta * (1 + abs(nu))
        Ab, Bb, Cb, Ti = coords
        Pb = _backoff_P(Ab, Bb, Cb, D, nub, solver, opts)
        if Pb is None:
            continue
        if Ti is not None:
            Pb = Ti.T @ Pb @ Ti
            Pb = (Pb + Pb.T) / 2
        lb = primal_lower_bound(exact, A, B, C, D, Pb)
        if math.isfinite(lb) and not lower >= lb:
            lower = lb
    return IndexSolve(nu, status, residual, lower, up, opts, sig), how


def _decide(lower, upper, c):
    """'passive' if lower + c > 0, 'not passive' if upper + c < 0, else None.

    Compared exactly (Fraction of the float bounds and of c): lower <= inf Re G <= upper.
    """
    c = Fraction(c)
    if math.isfinite(lower) and Fraction(lower) + c > 0:
        return "passive"
    if math.isfinite(upper) and Fraction(upper) + c < 0:
        return "not passive"
    return None


def _end_weights(P, d):
    """(a, b): P_w = (1 + x)^a P / x^b has P_w(0) != 0 and degree d."""
    b = next(i for i, c in enumerate(P) if c != 0)
    a = d - (len(P) - 1) + b
    return a, b


def _weighted(sp: ScaledPort, c: Fraction):
    """Divide the exact end tangencies out of Re(Z~ + c).

    Returns ``"lossless"`` (Re(Z~ + c) = 0 identically), ``"interior"`` (no tangency at an
    end of the axis), or ``(r, q0, a, b)``: F = r/den + q0 with
    Re F(j sigma) = (1 + x)^a Re(Z~ + c)(j sigma) / x^b, x = sigma^2.
    """
    d = len(sp.den) - 1
    g = _add(_add(sp.num, [sp.d0 * v for v in sp.den]), [c * v for v in sp.den])
    P = even_part_in_x(g, sp.den)
    if all(v == 0 for v in P):
        return "lossless"
    a, b = _end_weights(P, d)
    if a == 0 and b == 0:
        return "interior"
    pw = P[b:]
    for _ in range(a):
        pw = _mul(pw, [Fraction(1), Fraction(1)])
    f = numerator_with_real_part(sp.den, pw)
    q, r = _divmod(f, sp.den)  # deg f <= d: q is the feedthrough
    return r, q[0], a, b


def lmi_certify(design: Design, port: str = "load", required_margin: float = 0.0,
                solver: str = "CLARABEL", solver_opts: dict | None = None) -> LmiCertificate:
    """KYP-LMI passivity certificate of ``design`` at ``port`` (``spring`` or ``load``)."""
    return lmi_certify_ports(design, (port,), required_margin, solver, solver_opts)[port]


def lmi_certify_ports(design: Design, ports=PORTS, required_margin: float = 0.0,
                      solver: str = "CLARABEL", solver_opts: dict | None = None) -> dict:
    """LMI certificates of several ports of one design, sharing the index SDP."""
    for port in ports:
        if port not in PORTS:
            raise ValueError(f"port must be one of {PORTS}, got {port!r}")
    n, delta, _nref = port_polynomials(design)
    tol = {"solver": solver, "bounds": "exact-rational: lower from the solver's P (Schur "
           "complement on the exact realisation), upper = exact Re Z~ at one frequency"}
    shifts = {"spring": 0.0, "load": float(design.plant.B_l)}

    def cert(port, verdict, nu, status, reason, stable, residue_ok, tol):
        margin = nu + shifts[port] if math.isfinite(nu) else math.nan
        verdict = Verdict(verdict)
        return LmiCertificate(port=port, verdict=verdict, passive=verdict is Verdict.PASSIVE, nu=nu,
                              margin=margin, solver_status=status, tolerances=tol,
                              required_margin=float(required_margin), stable=stable,
                              residue_ok=residue_ok, reason=reason, kind=design.plant.kind)

    stable = routh_hurwitz(delta)
    if not stable:
        return {p: cert(p, "not passive", math.nan, "not solved", "closed loop unstable "
                        "(Delta not Hurwitz)", False, False, tol) for p in ports}
    r0 = n[0] / delta[0]
    residue_ok = r0 >= 0
    try:
        sp = scale_port(n, delta)
    except ValueError:
        return {p: cert(p, "not passive", math.nan, "not solved", "Z_s improper",
                        True, residue_ok, tol) for p in ports}
    A, B, C, D, t = realisation(sp.num, sp.den, sp.d0)
    exact = exact_realisation(sp.num, sp.den, sp.d0, t)
    upper = point_upper_bound(sp.num, sp.den, sp.d0)
    sol, how = certified_bracket(exact, A, B, C, D, upper, solver, solver_opts)
    z0 = float(sp.z0)
    # scaled back to N s/m (the products round; the decision uses the scaled bounds)
    tol = {**tol, "realisation": how, "solver_options": sol.options,
           "nu_lower": sol.lower * z0, "nu_upper": sol.upper * z0, "nu_solver": sol.nu * z0,
           "worst_omega_upper_rad_per_s": sol.worst_sigma * float(sp.w0),
           "w0_rad_per_s": float(sp.w0), "z0_N_s_per_m": z0, "lmi_residual": sol.residual}
    nu = sol.nu * z0 if math.isfinite(sol.nu) else math.nan
    out = {}
    for port in ports:
        reasons = []
        if sp.lossless_s < 0:
            reasons.append("negative s coefficient in Z_s (not positive real)")
        if not residue_ok:
            reasons.append("negative residue of Z_s at s = 0")
        if reasons:
            out[port] = cert(port, "not passive", nu, sol.status, "; ".join(reasons), True,
                             residue_ok, tol)
            continue
        cq = (Fraction(shifts[port]) - Fraction(required_margin)) / sp.z0
        verdict = _decide(sol.lower, sol.upper, cq)
        if verdict == "not passive":
            out[port] = cert(port, "not passive", nu, sol.status,
                             f"real part below required margin (exact value "
                             f"{(sol.upper + float(cq)) * z0 + required_margin:.6g} < "
                             f"{required_margin:g} {units_of(design.plant.kind).damping} at w = "
                             f"{sol.worst_sigma * float(sp.w0):.6g} rad/s)", True, True, tol)
        elif not math.isfinite(sol.nu):
            out[port] = cert(port, "unknown", nu, sol.status, f"solver status {sol.status}",
                             True, True, tol)
        elif verdict == "passive":
            out[port] = cert(port, "passive", nu, sol.status, "", True, True, tol)
        else:
            verdict, why, wtol = _decide_boundary(sp, cq, A, t, solver, solver_opts)
            out[port] = cert(port, verdict, nu, sol.status, why, True, True, {**tol, **wtol})
    return out


def _decide_boundary(sp: ScaledPort, c: Fraction, A, t, solver, solver_opts):
    """The requirement is inside the certified bracket: divide out exact end tangencies."""
    w = _weighted(sp, c)
    if w == "lossless":
        return "passive", "real part identically equal to the required margin (lossless)", {}
    if w == "interior":
        return "unknown", ("required margin inside the certified bracket [lower, upper] of "
                           "the index, no exact tangency at w = 0 or inf; the exact "
                           "certificate decides"), {}
    r, q0, a, b = w
    # F shares den with Z~: reuse the balanced A, B; only C, D change (C <- C T).
    scale = Fraction(_peak_magnitude(r, sp.den, float(q0)) or 1.0)
    exact = exact_realisation(r, sp.den, q0, t, scale)
    Af = np.array([[float(v) for v in row] for row in exact[0]])
    Bf = np.array([[float(v)] for v in exact[1]])
    Cf = np.array([[float(v) for v in exact[2]]])
    upper = point_upper_bound(r, sp.den, q0, scale)
    sol, how = certified_bracket(exact, Af, Bf, Cf, float(exact[3]), upper, solver, solver_opts)
    wtol = {"weighted_end_weights": f"(1 + x)^{a} / x^{b}", "weighted_nu": sol.nu,
            "weighted_lower": sol.lower, "weighted_upper": sol.upper,
            "weighted_realisation": how, "weighted_status": sol.status,
            "weighted_residual": sol.residual}
    verdict = _decide(sol.lower, sol.upper, 0)
    if verdict is None and not math.isfinite(sol.nu):
        return "unknown", f"weighted SDP: solver status {sol.status}", wtol
    if verdict == "passive":
        return "passive", (f"margin at the requirement only at an end of the axis; the weighted "
                           f"real part (1 + x)^{a} Re / x^{b} has certified index >= "
                           f"{sol.lower:.3g} > 0"), wtol
    if verdict == "not passive":
        return "not passive", (f"weighted real part has certified index <= {sol.upper:.3g} "
                               "< 0"), wtol
    return "unknown", "weighted real part: 0 inside its certified bracket too", wtol
