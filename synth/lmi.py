"""Second, independent passivity certificate: the KYP (positive-real) LMI.

The exact certificate (:mod:`synth.certify`) decides Re Z_s(jw) + shift >= margin by
Sturm root counting on the real-part polynomial.  This module answers the same question
a different way: it builds a state-space realisation of the port from the polynomial
forms, and solves the Kalman-Yakubovich-Popov LMI with cvxpy and Clarabel.  The two
share only the block equations (:func:`synth.model.coefficient_forms`) and the exact
Routh test of Delta.  The transformation (``docs/certification.md``, "Second
certificate: KYP LMI"):

1. **Pole at s = 0.**  Z_s = n / (s Delta) with n = s N_w + (K_imp + B_imp s) N_ref.
   Its residue at 0 is r0 = K_imp N_ref(0) / Delta(0) (must be >= 0); r0/s is lossless
   (Re r0/(jw) = 0), so Z_s = r0/s + Z' with Z' = n'/Delta, n' = (n - r0 Delta)/s, by
   exact division in rational arithmetic (the constant term of n - r0 Delta is exactly 0).
   A polynomial part of n'/Delta of degree 1 with positive slope is lossless too and is
   removed the same way; a higher degree is not positive real.  Delta must be Hurwitz
   (exact Routh array, :func:`synth.certify.routh_hurwitz`).
2. **Scaling.**  Parameters span eleven orders of magnitude, so frequency is scaled,
   s = w0 sigma, with w0 = |Delta(0)/Delta_d|^(1/d) (the geometric mean of the root
   magnitudes of Delta), Delta is made monic in sigma, and impedance is scaled by z0
   (the largest scaled numerator coefficient): Z~(sigma) = Z'(w0 sigma) / z0.  All of
   this is exact on the rational values of w0 and z0; frequency scaling does not change
   the values Re Z' takes on the axis, so nu = z0 nu~.
3. **Realisation.**  Controllable canonical form (A, B, C, D) of Z~ (controllable, so
   the non-strict KYP lemma holds even for a non-minimal realisation with cancelled
   feedforward modes), balanced by a diagonal similarity T from
   :func:`scipy.linalg.matrix_balance` of [[A, B], [C, 0]] normalised so the input and
   output are not scaled (MATLAB's ``ssbal``): A <- T^-1 A T, B <- T^-1 B, C <- C T.
   If Clarabel fails on it (seen for a closed-loop mode with damping ratio ~ 5e-4), the
   SDP is solved again on the Gramian-balanced realisation (equal diagonal Gramians),
   when that exists (the realisation is numerically minimal).
4. **Index SDP.**  maximise nu~ subject to
   [[A'P + PA, PB - C'], [B'P - C, 2 nu~ - 2 D]] <= 0, P = P'.  By the KYP lemma the
   optimum is nu~ = inf_w Re Z~(j sigma) (w = inf included), the input-feedforward
   passivity index; nu = z0 nu~, and the port margin is nu + shift (shift = B_l at the
   load port: Re{J_l s + B_l + Z_s} = Re Z' + B_l and J_l s is lossless).
5. **Boundary.**  A margin within the solver tolerance of the required margin is not
   decided by the index.  When the exact real-part polynomial P(x) of G = Z~ + c
   (c = (shift - required margin)/z0, x = sigma^2) touches 0 at an end of the axis
   (P(0) = 0, or deg P < d, as at the spring port, where Z' is strictly proper and
   Re Z' -> 0), the
   ends are divided out exactly: P_w(x) = (1 + x)^a P(x) / x^b (b the order of the zero
   at x = 0, a = d - deg P + b), a positive weight on x > 0, so P >= 0 iff P_w >= 0; the
   proper F = f/Delta~ with Re F(j sigma) = P_w / |Delta~|^2 is found by solving
   Ev[f(s) Delta~(-s)] = P_w(-s^2) exactly (unique since Delta~ is Hurwitz), and a
   second SDP decides min Re F against its own tolerance.  An interior tangency stays
   "unknown".

Any solver status other than optimal, or an LMI residual at the returned point above
tolerance, gives the verdict "unknown", never "passive".
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from fractions import Fraction
import math
import warnings

import numpy as np
import scipy.linalg

from .certify import PORTS, routh_hurwitz
from .errors import CertificationError
from .model import Design, coefficient_forms

METHOD = "kyp-lmi (cvxpy/clarabel)"
VERDICTS = ("passive", "not passive", "unknown")

#: Clarabel tolerance ladder (gap and feasibility) tried in order when the caller passes
#: no options; the first "optimal" solve is used.  1e-10 is tight enough that
#: |nu_lmi - margin_exact| / z0 stayed below 2e-9 on 2100 random designs; Clarabel
#: sometimes stops at "optimal_inaccurate" there, then the looser rungs are tried.
CLARABEL_LADDER = (1e-10, 1e-9, 1e-8)
#: Decision band on the scaled index nu~ (z0 = 1), as a multiple of the solver tolerance
#: used: a margin closer than DECISION_FACTOR * tol * z0 to the requirement is not decided
#: by the index.  With the Clarabel defaults (1e-8) the worst observed error was
#: 2.6e-7 z0, so the band (1e-4 z0) leaves a factor of ~400; at 1e-10 the factor is ~500.
DECISION_FACTOR = 1e4
#: Tolerance assumed for a caller-chosen solver or options (no ladder).
OTHER_SOLVER_TOL = 1e-6
#: Largest accepted eigenvalue of the LMI at the returned point, relative to its norm.
RESIDUAL_TOL = 1e-7


@dataclass(frozen=True)
class LmiCertificate:
    """KYP-LMI passivity certificate of one port of one design (never a bare bool)."""

    port: str
    verdict: str            # 'passive' | 'not passive' | 'unknown'
    passive: bool           # verdict == 'passive'
    nu: float               # input-feedforward index of Z': inf_w Re Z'(jw) [N s/m] (nan if not solved)
    margin: float           # nu + shift (shift = B_l at the load port) [N s/m]
    solver_status: str
    method: str = METHOD
    tolerances: dict = field(default_factory=dict)
    required_margin: float = 0.0
    stable: bool = False    # Delta Hurwitz (exact Routh)
    residue_ok: bool = False
    reason: str = ""

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("nu", "margin"):
            if not math.isfinite(d[k]):
                d[k] = None  # JSON has no nan
        return d


# --- exact polynomial helpers (ascending Fraction lists) ------------------------

def _trim(c):
    c = list(c)
    while len(c) > 1 and c[-1] == 0:
        c.pop()
    return c


def _add(a, b):
    n = max(len(a), len(b))
    return _trim([(a[i] if i < len(a) else 0) + (b[i] if i < len(b) else 0) for i in range(n)])


def _mul(a, b):
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x:
            for j, y in enumerate(b):
                out[i + j] += x * y
    return _trim(out)


def _divmod(num, den):
    """Exact polynomial division num = q den + r, deg r < deg den."""
    num, den = _trim(num), _trim(den)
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
    return _trim(q), _trim(r[:len(den) - 1] or [Fraction(0)])


def _mirror(a):
    """a(-s)."""
    return [c if k % 2 == 0 else -c for k, c in enumerate(a)]


def even_part_in_x(g, h):
    """P(x) with P(w^2) = Re{g(jw) h(-jw)}, i.e. Ev[g(s) h(-s)] at s^2 = -x (ascending)."""
    p = _mul(g, _mirror(h))
    return _trim([p[2 * i] * (-1) ** i for i in range((len(p) + 1) // 2)])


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
    return _trim(_solve_exact(M, rhs))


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
    # n = s N_w + (K_imp + B_imp s) N_ref
    n = _add(_add([Fraction(0)] + nw, [K_imp * c for c in nref]),
             [Fraction(0)] + [B_imp * c for c in nref])
    return n, _trim(f["Delta"]), nref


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
    nprime = _trim(rest[1:] or [Fraction(0)])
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
    z0f = max([abs(float(c)) for c in num] + [abs(float(d0))])
    z0 = Fraction(z0f) if z0f > 0 else Fraction(1)
    num = [c / z0 for c in num]
    return ScaledPort(w0=w0, z0=z0, num=_trim(num), den=den, d0=d0 / z0, r0=r0,
                      lossless_s=lossless)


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


def _problem(d: int):
    """A DPP-compiled index SDP of state dimension d (cached: the compile is the slow part)."""
    import cvxpy as cp

    if d not in _PROBLEMS:
        A = cp.Parameter((d, d), name="A")
        B = cp.Parameter((d, 1), name="B")
        C = cp.Parameter((1, d), name="C")
        D = cp.Parameter(name="D")
        P = cp.Variable((d, d), symmetric=True, name="P")
        nu = cp.Variable(name="nu")
        top = cp.hstack([A.T @ P + P @ A, P @ B - C.T])
        bot = cp.hstack([B.T @ P - C, cp.reshape(2 * nu - 2 * D, (1, 1), order="C")])
        M = cp.vstack([top, bot])
        # symmetrised expression; cvxpy needs an explicitly symmetric argument
        cons = [(M + M.T) / 2 << 0]
        _PROBLEMS[d] = (cp.Problem(cp.Maximize(nu), cons), (A, B, C, D), P, nu)
    return _PROBLEMS[d]


@dataclass(frozen=True)
class IndexSolve:
    """One index SDP: nu~ (nan unless optimal), status, LMI residual, decision band."""

    nu: float
    status: str
    residual: float
    band: float             # decision band on nu~ (scaled units)
    options: dict


def _solve_once(A, B, C, D, solver, opts):
    import cvxpy as cp

    prob, (pA, pB, pC, pD), P, nu = _problem(A.shape[0])
    pA.value, pB.value, pC.value, pD.value = A, B, C, D
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "solution may be inaccurate": status says it
            # warm_start=False: cvxpy's Clarabel interface otherwise reuses the previous
            # solver object *and its settings* (a max_iter of an earlier call leaks into
            # later ones), and the result depends on the previous design.
            prob.solve(solver=solver, warm_start=False, **opts)
    except cp.error.SolverError as e:
        return math.nan, f"solver error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", math.inf
    status = str(prob.status)
    if prob.status != cp.OPTIMAL or nu.value is None or P.value is None:
        return math.nan, status, math.inf
    Pv = (P.value + P.value.T) / 2
    v = float(nu.value)
    M = np.block([[A.T @ Pv + Pv @ A, Pv @ B - C.T], [B.T @ Pv - C, np.array([[2 * v - 2 * D]])]])
    M = (M + M.T) / 2
    lam = float(np.max(np.linalg.eigvalsh(M)))
    residual = max(lam, 0.0) / max(1.0, float(np.linalg.norm(M, 2)))
    return v, status, residual


def solve_index(A, B, C, D, solver="CLARABEL", solver_opts=None) -> IndexSolve:
    """max nu s.t. the KYP LMI of (A, B, C, D - nu) <= 0 (nu~ in scaled units)."""
    if solver_opts is None and solver == "CLARABEL":
        rungs = [({"tol_gap_abs": t, "tol_gap_rel": t, "tol_feas": t}, t) for t in CLARABEL_LADDER]
    else:
        rungs = [(dict(solver_opts or {}), OTHER_SOLVER_TOL)]
    statuses = []
    for opts, tol in rungs:
        v, status, residual = _solve_once(A, B, C, D, solver, opts)
        statuses.append(status)
        if math.isfinite(v):
            return IndexSolve(v, status, residual, DECISION_FACTOR * tol, opts)
    return IndexSolve(math.nan, " / ".join(statuses), math.inf, math.nan, rungs[-1][0])


def gramian_balanced(A, B, C):
    """Balanced realisation (equal, diagonal Gramians) of a stable (A, B, C), or None.

    None when the realisation is not numerically minimal (the Cholesky factor of the
    controllability Gramian fails, or the transformation is ill-conditioned).
    """
    try:
        Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
        Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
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
    return Ti @ A @ T, Ti @ B, C @ T


def solve_index_robust(A, B, C, D, solver="CLARABEL", solver_opts=None):
    """:func:`solve_index` on the ssbal realisation; if that fails, on a Gramian-balanced one.

    A lightly damped mode (damping ratio ~ 1e-4) makes the companion-form LMI so badly
    conditioned that Clarabel stops with InsufficientProgress; in balanced coordinates
    the same SDP solves.  Returns (IndexSolve, realisation name).
    """
    sol = solve_index(A, B, C, D, solver, solver_opts)
    if math.isfinite(sol.nu):
        return sol, "companion, ssbal"
    bal = gramian_balanced(A, B, C)
    if bal is None:
        return sol, "companion, ssbal (Gramian balancing not applicable)"
    sol2 = solve_index(*bal, D, solver, solver_opts)
    if math.isfinite(sol2.nu):
        return sol2, "Gramian-balanced (companion failed: " + sol.status + ")"
    return IndexSolve(math.nan, sol.status + " ; balanced: " + sol2.status, math.inf,
                      math.nan, sol2.options), "companion, ssbal and Gramian-balanced"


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
    tol = {"solver": solver, "decision_factor": DECISION_FACTOR, "rel_residual": RESIDUAL_TOL}
    shifts = {"spring": 0.0, "load": float(design.plant.B_l)}

    def cert(port, verdict, nu, status, reason, stable, residue_ok, tol):
        margin = nu + shifts[port] if math.isfinite(nu) else math.nan
        return LmiCertificate(port=port, verdict=verdict, passive=verdict == "passive", nu=nu,
                              margin=margin, solver_status=status, tolerances=tol,
                              required_margin=float(required_margin), stable=stable,
                              residue_ok=residue_ok, reason=reason)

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
    sol, how = solve_index_robust(A, B, C, D, solver, solver_opts)
    z0 = float(sp.z0)
    tol = {**tol, "realisation": how, "solver_options": sol.options, "nu_abs": sol.band * z0,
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
        if not math.isfinite(sol.nu) or sol.residual > RESIDUAL_TOL:
            why = (f"solver status {sol.status}" if not math.isfinite(sol.nu) else
                   f"LMI residual {sol.residual:.2g} at the solver's point > {RESIDUAL_TOL:g}")
            out[port] = cert(port, "unknown", nu, sol.status, why, True, True, tol)
            continue
        c = (Fraction(shifts[port]) - Fraction(required_margin)) / sp.z0
        slack = sol.nu + float(c)
        if slack > sol.band:
            out[port] = cert(port, "passive", nu, sol.status, "", True, True, tol)
        elif slack < -sol.band:
            out[port] = cert(port, "not passive", nu, sol.status,
                             f"index below required margin ({nu + shifts[port]:.6g} < "
                             f"{required_margin:g} N s/m)", True, True, tol)
        else:
            verdict, why, wtol = _decide_boundary(sp, c, A, t, solver, solver_opts)
            out[port] = cert(port, verdict, nu, sol.status, why, True, True, {**tol, **wtol})
    return out


def _decide_boundary(sp: ScaledPort, c: Fraction, A, t, solver, solver_opts):
    """Margin within the band of the requirement: divide out exact tangencies at 0 / inf."""
    w = _weighted(sp, c)
    if w == "lossless":
        return "passive", "real part identically equal to the required margin (lossless)", {}
    if w == "interior":
        return "unknown", ("margin within solver tolerance of the requirement at a finite "
                           "frequency (tangency); the exact certificate decides"), {}
    r, q0, a, b = w
    d = len(sp.den) - 1
    # F shares den with Z~: reuse the balanced A, B; only C, D change (C <- C T).
    cf = [float(v) for v in r]
    scale = max([abs(v) for v in cf] + [abs(float(q0))]) or 1.0
    C = np.zeros((1, d))
    C[0, :len(cf)] = cf
    C = C * t[None, :] / scale
    B = np.zeros((d, 1))
    B[-1, 0] = 1.0 / t[-1]
    sol, how = solve_index_robust(A, B, C, float(q0) / scale, solver, solver_opts)
    wtol = {"weighted_end_weights": f"(1 + x)^{a} / x^{b}", "weighted_nu": sol.nu,
            "weighted_realisation": how,
            "weighted_status": sol.status, "weighted_residual": sol.residual,
            "weighted_band": sol.band}
    if not math.isfinite(sol.nu) or sol.residual > RESIDUAL_TOL:
        return ("unknown", f"weighted SDP: solver status {sol.status}, residual "
                f"{sol.residual:.2g}", wtol)
    if sol.nu > sol.band:
        return "passive", (f"margin at the requirement only at an end of the axis; the weighted "
                           f"real part (1 + x)^{a} Re / x^{b} has index {sol.nu:.3g} > 0"), wtol
    if sol.nu < -sol.band:
        return "not passive", f"weighted real part has negative index {sol.nu:.3g}", wtol
    return "unknown", "weighted real part also within solver tolerance of 0", wtol
