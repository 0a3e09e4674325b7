"""The block table: every controller block of every structure, written once.

Each block is a rational function of ``s`` given by two polynomial coefficient lists
(ascending powers) whose entries are arithmetic expressions of the parameters
(:class:`Params`: plant, nominal motor, the gain scale ``g`` and the gains).  Only ``+``,
``-``, ``*`` and ``**`` with integer powers are used, so the same definition evaluates on
sympy symbols (:mod:`.derive`, which generates :mod:`.generated`), on floats and numpy
arrays (:mod:`synth.deploy.discrete`, :mod:`synth.sim.closedloop`), on
:class:`fractions.Fraction` (exact), on CasADi SX/MX (the NLP) and on mpmath intervals
(the infeasibility proof).

Everything downstream is built from this table:

* :func:`loop_matrix`: the polynomial block equations ``A(s) X = b_w w_l + b_r tau_ref +
  b_d d`` (unknowns ``[w_m, tau_s, u, dhat, f]``); :mod:`.derive` takes its determinant in
  sympy, :func:`port_forms` with plain polynomial arithmetic (any of the number types);
* :func:`blocks`: the blocks of one structure (``C``, ``C_ff``, ``Q``, ``P_inv``, ``F``),
  which the discretisation, the sampled-data models and the state space realise.

A structure is an architecture (``none``, ``dobm``, ``dobt``: which signal the
disturbance observer inverts) and a feedforward ``C_ff``.  :func:`register_feedforward`
adds a feedforward at run time (one call: the certificate, the NLP, the discretisation and
the simulation all follow from it); :func:`unregister_feedforward` removes it.

Conventions: ``docs/model.md`` ("Block equations").  Plain Python (no numpy, no sympy).
"""
from __future__ import annotations

from collections import namedtuple
from fractions import Fraction

from .structures import FEEDFORWARDS as BUILTIN_FEEDFORWARDS

PARAM_NAMES = ("J_m", "B_m", "Jh_m", "Bh_m", "Kh", "Nh", "K", "N", "g", "K_p", "K_d", "w_q",
               "zeta")

#: The parameters a block may use: plant (J_m, B_m, K, N: the physics, in the loop's first
#: two rows only), the controller's own model of it (Jh_m, Bh_m, Kh, Nh: what the controller
#: blocks are built from, equal to the plant's unless the spec sets ``plant.nominal``), the
#: scale g of C = g (K_p + K_d s), the gains K_p, K_d, the Q cutoff w_q [rad/s] and damping.
Params = namedtuple("Params", PARAM_NAMES)
#: the entries that come from a plant (its physics and the controller's model of it), in
#: order: the arguments of a generated form before ``g``
PLANT_PARAMS = PARAM_NAMES[:PARAM_NAMES.index("g")]

#: The disturbance observer of each architecture: the measured signal its nominal
#: inverse acts on (None: no DOB) and that inverse P^-1 = num/den.
ARCHITECTURE_TABLE = {
    "none": None,
    "dobm": ("omega_m", lambda p: ([p.Bh_m, p.Jh_m], [1])),                 # Jh s + Bh
    "dobt": ("tau_s", lambda p: ([p.Kh * p.Nh**2, p.Bh_m, p.Jh_m], [p.Kh * p.Nh])),  # Pt^-1
}


def q_filter(p: Params):
    """Q = w_q^2 / (s^2 + 2 zeta w_q s + w_q^2)."""
    return [p.w_q**2], [p.w_q**2, 2 * p.zeta * p.w_q, 1]


def torque_controller(p: Params):
    """C = g (K_p + K_d s) (ideal PD; the discretisation adds its derivative roll-off)."""
    return [p.g * p.K_p, p.g * p.K_d], [1]


def _ff_zero(p):
    return [0], [1]


def _ff_n(p):                       # N (1 - Q) in the limit Q -> 0 (no DOB)
    return [p.Nh], [1]


def _ff_n_one_minus_q(p):           # N (1 - Q) = N (q_d - q_n) / q_d, q_n cancelled exactly
    return [0, p.Nh * (2 * p.zeta * p.w_q), p.Nh * 1], [p.w_q**2, 2 * p.zeta * p.w_q, 1]


def _ff_pt_inv_q(p):                # Pt^-1 Q
    kn = p.Kh * p.Nh
    return ([p.w_q**2 * (p.Kh * p.Nh**2), p.w_q**2 * p.Bh_m, p.w_q**2 * p.Jh_m],
            [kn * p.w_q**2, kn * (2 * p.zeta * p.w_q), kn * 1])


def _ff_pt_inv_q_plus_n(p):         # Pt^-1 Q + N (1 - Q)
    kn, kn2 = p.Kh * p.Nh, p.Kh * p.Nh**2
    return ([p.w_q**2 * kn2, p.w_q**2 * p.Bh_m + kn2 * (2 * p.zeta * p.w_q),
             p.w_q**2 * p.Jh_m + kn2 * 1],
            [kn * p.w_q**2, kn * (2 * p.zeta * p.w_q), kn * 1])


#: feedforward name -> architecture -> C_ff(Params) -> (num, den).  ``none/original`` and
#: ``dobm/original`` are the zero feedforward (see :mod:`.structures` for their keys).
FEEDFORWARD_TABLE = {
    "zero": {"none": _ff_zero, "dobm": _ff_zero, "dobt": _ff_zero},
    "original": {"none": _ff_zero, "dobm": _ff_zero, "dobt": _ff_pt_inv_q},
    "proposed": {"none": _ff_n, "dobm": _ff_n_one_minus_q, "dobt": _ff_pt_inv_q_plus_n},
}
_revision = [0]


def register_feedforward(name: str, per_architecture: dict) -> None:
    """Add a feedforward ``name``: ``{architecture: fn(Params) -> (num, den)}``.

    ``num``/``den`` are ascending coefficient lists of a proper C_ff of order <= 2 (one
    runtime section).  Replaces an earlier registration of the same (non-built-in) name.
    """
    if name in BUILTIN_FEEDFORWARDS:
        raise ValueError(f"feedforward {name!r} is built in")
    if not name.isidentifier() or "_" in name:
        raise ValueError(f"feedforward name {name!r}: letters and digits only")
    bad = [a for a in per_architecture if a not in ARCHITECTURE_TABLE]
    if bad or not per_architecture:
        raise ValueError(f"feedforward {name!r}: unknown architectures {bad}")
    FEEDFORWARD_TABLE[name] = dict(per_architecture)
    _revision[0] += 1


def unregister_feedforward(name: str) -> None:
    """Remove a feedforward added by :func:`register_feedforward`."""
    if name in BUILTIN_FEEDFORWARDS:
        raise ValueError(f"feedforward {name!r} is built in")
    FEEDFORWARD_TABLE.pop(name, None)
    _revision[0] += 1


def revision() -> int:
    """Counter of registrations (a key for caches of forms derived from the table)."""
    return _revision[0]


def has_structure(architecture: str, feedforward: str) -> bool:
    return architecture in FEEDFORWARD_TABLE.get(feedforward, {})


def feedforward(architecture: str, feedforward_name: str, p: Params):
    """C_ff of one structure as (num, den)."""
    try:
        fn = FEEDFORWARD_TABLE[feedforward_name][architecture]
    except KeyError:
        raise ValueError(f"no feedforward {feedforward_name!r} for {architecture!r}") from None
    return fn(p)


def blocks(architecture: str, feedforward_name: str, p: Params) -> dict:
    """The blocks of one structure: ``C``, ``C_ff``, ``Q``, ``P_inv`` and ``F = Q P^-1``
    (each (num, den), ``None`` when not in the loop), and ``dob_input`` (the signal F
    acts on: ``"omega_m"``, ``"tau_s"`` or ``None``)."""
    out = {"C": torque_controller(p), "C_ff": feedforward(architecture, feedforward_name, p)}
    dob = ARCHITECTURE_TABLE[architecture]
    if dob is None:
        out.update(Q=None, P_inv=None, F=None, dob_input=None)
        return out
    signal, inv = dob
    qn, qd = q_filter(p)
    pn, pd = inv(p)
    out.update(Q=(qn, qd), P_inv=(pn, pd), F=(poly_mul(qn, pn), poly_mul(qd, pd)),
               dob_input=signal)
    return out


# --- polynomial arithmetic on ascending lists of any number type ------------------------
def is_zero(c) -> bool:
    """True only for a coefficient that is a plain number equal to 0 (symbols never are)."""
    return isinstance(c, (int, float, Fraction)) and c == 0


def poly_add(a, b):
    n = max(len(a), len(b))
    a = list(a) + [0] * (n - len(a))
    b = list(b) + [0] * (n - len(b))
    return [x if is_zero(y) else (y if is_zero(x) else x + y) for x, y in zip(a, b)]


def poly_neg(a):
    return [c if is_zero(c) else -c for c in a]


def poly_mul(a, b):
    if not a or not b:
        return []
    out = [0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if is_zero(x):
            continue
        for j, y in enumerate(b):
            if not is_zero(y):
                out[i + j] = x * y if is_zero(out[i + j]) else out[i + j] + x * y
    return out


def poly_trim(a):
    """Drop trailing exact zeros (at least one coefficient is kept)."""
    a = list(a)
    while len(a) > 1 and is_zero(a[-1]):
        a.pop()
    return a or [0]


def port_numerator(N_w, N_ref, K_imp, B_imp):
    """n(s) = s N_w + (K_imp + B_imp s) N_ref of Z_s = n / (s Delta) (ascending, untrimmed).

    Coefficient k is ``(N_w[k-1] + K_imp N_ref[k]) + B_imp N_ref[k-1]`` in that order.
    """
    size = max(len(N_w), len(N_ref)) + 1
    zero = 0 * K_imp
    n = [zero] * size
    for i, c in enumerate(N_w):
        n[i + 1] = n[i + 1] + c
    for i, c in enumerate(N_ref):
        n[i] = n[i] + K_imp * c
    for i, c in enumerate(N_ref):
        n[i + 1] = n[i + 1] + B_imp * c
    return n


# --- the loop: polynomial block equations --------------------------------------------------
def loop_matrix(architecture: str, feedforward_name: str, p: Params):
    """Polynomial block equations ``A(s) X = b_w w_l + b_r tau_ref + b_d d``.

    Unknowns ``X = [w_m, tau_s, u, dhat, f]`` with ``f = C_ff tau_ref``; every entry is an
    ascending coefficient list.  Each block stays numerator/denominator (never reduced), so
    ``det A`` is the unreduced characteristic polynomial with the load velocity imposed.
    Returns ``(A, b_w, b_r, b_d)``.
    """
    b = blocks(architecture, feedforward_name, p)
    cn, cd = b["C"]
    fn, fd = b["C_ff"]
    Z, one = [0], [1]
    A = [[[p.B_m, p.J_m], [p.N], [-1], Z, Z],            # (J_m s + B_m) w_m + N tau_s - u = d
         [[-(p.K * p.N)], [0, 1], Z, Z, Z],              # s tau_s - K N w_m = K w_l
         [Z, cn, cd, cd, poly_neg(cd)]]                   # c_d (u + dhat - f) + c_n tau_s = c_n tau_ref
    rhs = [(Z, Z, one), ([p.K], Z, Z), (Z, cn, Z)]
    if b["Q"] is None:
        A.append([Z, Z, Z, one, Z])                       # dhat = 0
    else:                                                 # q_d p_d dhat = q_n (p_n y - p_d u)
        (qn, qd), (pn, pd) = b["Q"], b["P_inv"]
        row = [Z, Z, poly_mul(qn, pd), poly_mul(qd, pd), Z]
        row[0 if b["dob_input"] == "omega_m" else 1] = poly_neg(poly_mul(qn, pn))
        A.append(row)
    rhs.append((Z, Z, Z))
    A.append([Z, Z, Z, Z, fd])                            # c_d f = c_n tau_ref
    rhs.append((Z, fn, Z))
    return A, [r[0] for r in rhs], [r[1] for r in rhs], [r[2] for r in rhs]


def _det(M):
    """Determinant of a square matrix of polynomials (Laplace along the first row)."""
    if len(M) == 1:
        return M[0][0]
    out = []
    for j, a in enumerate(M[0]):
        if all(is_zero(c) for c in a):
            continue
        minor = [row[:j] + row[j + 1:] for row in M[1:]]
        term = poly_mul(a, _det(minor))
        out = poly_add(out, term if j % 2 == 0 else poly_neg(term))
    return out or [0]


def _even_odd(c):
    """(a, b) with c(j w) = a(w^2) + j w b(w^2)."""
    a = [c[k] if (k // 2) % 2 == 0 else -c[k] for k in range(0, len(c), 2)]
    b = [c[k] if ((k - 1) // 2) % 2 == 0 else -c[k] for k in range(1, len(c), 2)]
    return a, b


def port_forms(architecture: str, feedforward_name: str, p: Params) -> dict:
    """Delta, N_w, N_ref, N_d (in s) and R_0, R_B, R_K, D (in x = omega^2) of one structure,
    by Cramer's rule on :func:`loop_matrix` and the real-part identities of
    :func:`synth.model.derive.real_part_polynomials`, in the number type of ``p``.

    The same polynomials as :mod:`.generated` (exactly, on Fractions), which are derived
    from the same table in sympy; trailing exact zeros are dropped.
    """
    A, b_w, b_r, b_d = loop_matrix(architecture, feedforward_name, p)

    def cramer(b):
        return _det([row[:1] + [b[i]] + row[2:] for i, row in enumerate(A)])

    delta, nw, nr, nd = _det(A), cramer(b_w), cramer(b_r), cramer(b_d)
    ad, bd = _even_odd(delta)
    aw, bw = _even_odd(nw)
    ar, br = _even_odd(nr)
    x = [0, 1]
    R_0 = poly_add(poly_mul(aw, ad), poly_mul(x, poly_mul(bw, bd)))
    R_B = poly_add(poly_mul(ar, ad), poly_mul(x, poly_mul(br, bd)))
    R_K = poly_add(poly_mul(br, ad), poly_neg(poly_mul(ar, bd)))
    D = poly_add(poly_mul(ad, ad), poly_mul(x, poly_mul(bd, bd)))
    return {k: tuple(poly_trim(v)) for k, v in (
        ("Delta", delta), ("N_w", nw), ("N_ref", nr), ("N_d", nd),
        ("R_0", R_0), ("R_B", R_B), ("R_K", R_K), ("D", D))}


def is_generated(key: str) -> bool:
    """True for a built-in structure key (its forms come from the generated module)."""
    from . import generated

    return key in generated.COEFFS


def forms_function(key: str):
    """``fn(J_m, B_m, Jh_m, Bh_m, Kh, Nh, K, N, g, K_p, K_d, w_q, zeta) -> forms`` of a
    structure key.

    Built-in keys use the generated module (derived from this table in sympy, expanded);
    a registered feedforward evaluates :func:`port_forms` on the arguments' number type.
    """
    from . import generated

    fn = generated.COEFFS.get(key)
    if fn is not None:
        return fn
    arch, ff = key.split("_", 1)
    if not has_structure(arch, ff):
        raise ValueError(f"unknown structure {key!r}")
    return lambda *args: port_forms(arch, ff, Params(*args))
