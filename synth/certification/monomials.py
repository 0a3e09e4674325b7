"""The generated coefficient forms as monomial tables: fast rigorous enclosures over
vectors of parameter boxes.

The forms of :mod:`synth.model.generated` are polynomials with integer coefficients in the
thirteen arguments ``J_m, B_m, Jh_m, Bh_m, Kh, Nh, K, N, g, K_p, K_d, w_q, zeta``, written
fully expanded.  Evaluating them with interval objects costs one Python interval operation
per factor of every term (thousands for the DOBt forms), whatever the number of boxes.

Here each form is parsed once (:func:`term_table`, Python's ``ast``: sums, products and
integer powers of the arguments with integer constants, expanded exactly) into terms
``c_t prod_s a_s^e_ts``.  For one design and one plant set (:class:`MonomialForms`) the
arguments split into the *uncertain* plant parameters ``p`` (those whose interval has
width) and fixed numbers (the other parameters and the gains).  The fixed factors are
multiplied out in floating point and the terms grouped by their monomial ``p^alpha``:

    c_k(p) = sum_alpha A[k, alpha] p^alpha,   A in [A_mid - A_rad, A_mid + A_rad].

**Rigour.**  A product of ``r`` floating-point multiplications has relative error at most
``gamma_r = r u / (1 - r u)`` (``u = 2^-53``, round to nearest; Higham, *Accuracy and
Stability of Numerical Algorithms*, Lemma 3.1), and a sum of ``n`` terms in any order an
absolute error at most ``gamma_(n-1)`` times the sum of the magnitudes (ibid., (3.5)); so
``A_rad`` is ``gamma`` times the sum of the magnitudes, rounded up generously.  Underflow
would void these bounds: a term below ``TINY`` in magnitude (or not finite) makes the
table refuse, and the caller falls back to interval evaluation of the forms.  Over a box of
non-negative parameters every monomial is increasing in each parameter, so its range is
``[prod lo^alpha, prod hi^alpha]`` (products rounded, widened by ``gamma``); the sum
``sum_alpha A[k, alpha] p^alpha`` is then enclosed by matrix products whose rounding is
bounded the same way.  The derivative ``dc_k/dp_i = sum alpha_i A[k, alpha] p^(alpha -
e_i)`` gives the gradient enclosures of the centred forms.
"""
from __future__ import annotations

import ast
from functools import lru_cache
import inspect
import math

import numpy as np

from .bound import ipow


#: unit roundoff of IEEE double, round to nearest
U = 2.0 ** -53
#: smallest magnitude of a term or monomial the error bounds allow (far above underflow)
TINY = 1e-280


def gamma(n: int) -> float:
    """``gamma_n = n u / (1 - n u)``, rounded up (Higham's constant)."""
    return np.nextafter(n * U / (1.0 - n * U), np.inf) * (1.0 + 4 * U)


def _poly(node, names: dict):
    """The polynomial of an expanded expression: {exponent tuple: int}."""
    n = len(names)
    if isinstance(node, ast.Constant) and isinstance(node.value, int):
        return {(0,) * n: node.value} if node.value else {}
    if isinstance(node, ast.Name):
        e = [0] * n
        e[names[node.id]] = 1
        return {tuple(e): 1}
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return {k: -v for k, v in _poly(node.operand, names).items()}
    if isinstance(node, ast.BinOp):
        if isinstance(node.op, ast.Pow):
            if not (isinstance(node.right, ast.Constant) and isinstance(node.right.value, int)
                    and node.right.value >= 0):
                raise ValueError("only non-negative integer powers")
            out = {(0,) * n: 1}
            base = _poly(node.left, names)
            for _ in range(node.right.value):
                out = _mul(out, base)
            return out
        a, b = _poly(node.left, names), _poly(node.right, names)
        if isinstance(node.op, ast.Mult):
            return _mul(a, b)
        if isinstance(node.op, (ast.Add, ast.Sub)):
            sign = 1 if isinstance(node.op, ast.Add) else -1
            out = dict(a)
            for k, v in b.items():
                out[k] = out.get(k, 0) + sign * v
            return {k: v for k, v in out.items() if v}
    raise ValueError(f"unsupported expression {ast.dump(node)[:60]}")


def _mul(a: dict, b: dict) -> dict:
    out: dict = {}
    for ka, va in a.items():
        for kb, vb in b.items():
            k = tuple(x + y for x, y in zip(ka, kb))
            out[k] = out.get(k, 0) + va * vb
    return {k: v for k, v in out.items() if v}


@lru_cache(maxsize=None)
def term_table(key: str):
    """``{form: [terms of each coefficient]}`` of a built-in structure, each term list a
    ``(coefficients int array (T,), exponents int array (T, 13))`` over
    :data:`~synth.model.blocks.PARAM_NAMES` + ``g`` + the gains, in the generated
    function's argument order; ``None`` for a structure without a generated function."""
    from ..model import generated

    fn = generated.COEFFS.get(key)
    if fn is None:
        return None
    tree = ast.parse(inspect.getsource(fn))
    fdef = tree.body[0]
    names = {a.arg: i for i, a in enumerate(fdef.args.args)}
    ret = fdef.body[-1].value
    out = {}
    for k, v in zip(ret.keys, ret.values):
        coeffs = []
        for e in v.elts:
            p = _poly(e, names)
            c = np.array([p[t] for t in sorted(p)], dtype=object)
            x = np.array(sorted(p), dtype=np.int64).reshape(-1, len(names))
            coeffs.append((c, x))
        out[k.value] = coeffs
    return out


class MonomialForms:
    """The forms of one design over boxes of its uncertain parameters (module docstring).

    ``values``: the 13 arguments of the generated function, ``None`` where the argument is
    uncertain; ``uncertain``: their indices, in the order of the box columns; ``alias``:
    argument index -> the uncertain argument it equals (the gain scale ``g = Nh``)."""

    def __init__(self, key: str, values: list, uncertain: list[int], alias: dict | None = None):
        table = term_table(key)
        if table is None:
            raise ValueError(f"no generated forms for {key!r}")
        alias = alias or {}
        self.d = len(uncertain)
        col = {a: j for j, a in enumerate(uncertain)}
        col.update({a: col[b] for a, b in alias.items()})
        self.forms = {}
        monos: dict = {}
        rows = []   # (form, k, alpha, value, magnitude, roundings)
        for name, coeffs in table.items():
            for k, (c, x) in enumerate(coeffs):
                self.forms.setdefault(name, []).append(None if len(c) == 0 else k)
                for ct, et in zip(c, x):
                    alpha = [0] * self.d
                    v, r = float(ct), 1 if abs(int(ct)) > 2 ** 53 else 0
                    for s, e in enumerate(et):
                        if not e:
                            continue
                        if s in col:
                            alpha[col[s]] += int(e)
                        else:
                            v *= ipow(float(values[s]), int(e))
                            r += int(e)
                    if not math.isfinite(v) or (v != 0 and abs(v) < TINY):
                        raise ArithmeticError("a term of the forms under- or overflows")
                    rows.append((name, k, tuple(alpha), v, r))
                    monos.setdefault(tuple(alpha), len(monos))
        self._build(rows, monos)

    def _build(self, rows, monos) -> None:
        names = sorted({(r[0], r[1]) for r in rows})
        self.index = {nk: i for i, nk in enumerate(names)}
        # every monomial and its first derivatives' monomials
        alphas = list(monos)
        for a in list(alphas):
            for i in range(self.d):
                if a[i]:
                    b = tuple(x - (j == i) for j, x in enumerate(a))
                    if b not in monos:
                        monos[b] = len(monos)
                        alphas.append(b)
        self.alpha = np.array(alphas, dtype=np.int64).reshape(len(alphas), self.d)
        nr, nm = len(names), len(alphas)
        mid, mag, cnt = np.zeros((nr, nm)), np.zeros((nr, nm)), np.zeros((nr, nm))
        rmax = 0
        for name, k, a, v, r in rows:
            i, j = self.index[(name, k)], monos[a]
            mid[i, j] += v
            mag[i, j] += abs(v)
            cnt[i, j] += 1
            rmax = max(rmax, r)
        # each term: <= rmax + 1 roundings (its products, the integer); the sum: cnt - 1
        g = gamma(rmax + 2 + int(cnt.max(initial=1)))
        self.mid, self.rad = mid, mag * g * 2.0
        self.grad = []
        for i in range(self.d):
            gm, gr = np.zeros((nr, nm)), np.zeros((nr, nm))
            for a, j in monos.items():
                if a[i] and np.any(mid[:, j] != 0):
                    b = tuple(x - (jj == i) for jj, x in enumerate(a))
                    jb = monos[b]
                    gm[:, jb] += a[i] * mid[:, j]
                    gr[:, jb] += a[i] * self.rad[:, j] + 2 * U * a[i] * np.abs(mid[:, j])
            self.grad.append((gm, gr * (1 + 8 * U)))
        self.depends = np.any(self.alpha != 0, axis=1)

    def monomials(self, lo: np.ndarray, hi: np.ndarray):
        """Enclosures ``[mlo, mhi]`` (n x M) of every monomial over boxes ``lo, hi`` (n x d,
        non-negative)."""
        n = lo.shape[0]
        mlo, mhi = np.ones((n, len(self.alpha))), np.ones((n, len(self.alpha)))
        top = int(self.alpha.max(initial=0))
        for i in range(self.d):
            plo, phi = [np.ones(n)], [np.ones(n)]
            for _ in range(top):
                plo.append(plo[-1] * lo[:, i])
                phi.append(phi[-1] * hi[:, i])
            plo, phi = np.stack(plo, axis=1), np.stack(phi, axis=1)
            mlo *= plo[:, self.alpha[:, i]]
            mhi *= phi[:, self.alpha[:, i]]
        if np.any((mlo > 0) & (mlo < TINY)) or not np.all(np.isfinite(mhi)):
            raise ArithmeticError("a monomial of the forms under- or overflows")
        g = gamma(int(self.alpha.sum(axis=1).max(initial=0)) + self.d + 1)
        return (np.nextafter(mlo * (1 - g), -np.inf).clip(min=0.0),
                np.nextafter(mhi * (1 + g), np.inf))

    def combine(self, mid: np.ndarray, rad: np.ndarray, mlo: np.ndarray, mhi: np.ndarray):
        """``(lo, hi)`` (n x rows) of ``sum_alpha A[k, alpha] m_alpha`` with ``A`` in
        ``[mid - rad, mid + rad]`` and ``m`` in ``[mlo, mhi]``, ``m >= 0``."""
        alo = np.nextafter(mid - rad, -np.inf)
        ahi = np.nextafter(mid + rad, np.inf)
        ap, an = np.maximum(alo, 0.0).T, np.minimum(alo, 0.0).T
        bp, bn = np.maximum(ahi, 0.0).T, np.minimum(ahi, 0.0).T
        lo = mlo @ ap + mhi @ an
        hi = mhi @ bp + mlo @ bn
        size = mid.shape[1] + 2
        e_lo = gamma(size) * (mlo @ ap - mhi @ an)
        e_hi = gamma(size) * (mhi @ bp - mlo @ bn)
        return (np.nextafter(lo - 2 * e_lo, -np.inf) - TINY,
                np.nextafter(hi + 2 * e_hi, np.inf) + TINY)


    def enclose(self, lo: np.ndarray, hi: np.ndarray, ad: bool):
        """Over boxes ``lo, hi``: ``(vlo, vhi)`` (n x rows) of every coefficient (row
        :attr:`index` ``[(form, k)]``), and with ``ad`` per uncertain parameter ``(glo, ghi,
        nonzero)`` of its derivative (``nonzero`` per row: the derivative is not
        structurally 0); ``depends`` per row: the coefficient varies over the box."""
        mlo, mhi = self.monomials(lo, hi)
        vlo, vhi = self.combine(self.mid, self.rad, mlo, mhi)
        grads = []
        if ad:
            for gm, gr in self.grad:
                glo, ghi = self.combine(gm, gr, mlo, mhi)
                grads.append((glo, ghi, np.any(gm != 0, axis=1) | np.any(gr != 0, axis=1)))
        depends = ((self.mid != 0) | (self.rad != 0))[:, self.depends].any(axis=1)
        return vlo, vhi, grads, depends


def supported(key: str) -> bool:
    """A generated (tabulated) structure."""
    return term_table(key) is not None


__all__ = ["MonomialForms", "gamma", "supported", "term_table"]
