"""Benchmark: soundness of synth's exact passivity verdicts at scale (issue 12, item 6).

    python benchmarks/bench_soundness.py [--n 10000] [--seed 1] [--jobs 1]
                                         [--sampled 0] [--out benchmarks/results/soundness.json]

Random designs: a plant log-uniform over wide ranges in linear units (K [N/m], N [m/rad],
J_l [kg], B_l [N s/m]) or rotary units (K [N m/rad], N [rad/rad], J_l [kg m^2], B_l
[N m s/rad]), every structure of ``STRUCTURE_KEYS``, random K_p, K_d, Q cutoff and damping,
B_imp (half of them zero), a DOB nominal model off by up to 2x in half of them, and both
ports.  K_imp is put just inside or just outside (half each) the end of the exact feasible
K_imp interval (:func:`synth.certification.interval.kimp_interval`), at a relative distance
log-uniform in [1e-9, 1e-1].

Each design's verdict from :func:`synth.certification.certify.certify` is compared with an
INDEPENDENT reference written here from the block diagram (docs/model.md, "Block
equations"; no synth polynomial is used):

* the port impedance Z_s(j w) by eliminating the block equations by hand (scalar transfer
  functions), evaluated in mpmath at 50 digits on a log grid of ``MP_GRID`` points, and each
  local minimum of Re Z_s + shift (found on that grid and on a vectorised float grid of
  ``FLOAT_GRID`` points) refined by golden-section search in mpmath;
* the closed-loop poles: the determinant of the 5x5 polynomial block matrix (load velocity
  imposed; filter modes that cancel in Z_s included), built in mpmath, rooted by
  ``mpmath.polyroots`` at 50 digits;
* the residue of Z_s at s = 0 from s Z_s(s) at a tiny real s.

A false "passive" is synth "passive" where the reference finds an unstable pole, a negative
residue, or a frequency with Re Z_s + shift below -tol (tol = 1e-30 max |Z_s| on the grid).
A safe disagreement is synth "not passive" where the reference, on its own grid, does not;
each is re-examined at synth's worst frequency (the reference evaluated there).

``--sampled N`` adds N designs with the exact sampled-data certificate
(:func:`synth.deploy.sampled_exact.sampled_certificate`, load port, B_imp = 0) at a random
rate and delay, put within a small distance of the sampled boundary by shifting B_l by the
numeric margin (moves the load-port margin one for one, leaves the loop alone), checked
against :func:`synth.deploy.sampled_exact.brute_force_margin` (a principal section of the
lifted operator with ``BRUTE_ALIASES`` aliases each side: a negative value there is a
negative direction of the full operator, so a "passive" verdict with a clearly negative
brute-force margin is a false passive).

Prints tables and writes the JSON document.
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
import math
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import mpmath as mp
import numpy as np

from synth.certification.certify import certify
from synth.certification.interval import kimp_interval
from synth.model.core import Design, Gains, Plant, Structure
from synth.model.structures import STRUCTURE_KEYS

ROOT = Path(__file__).resolve().parents[1]
DPS = 50
MP_GRID = 48            # mpmath evaluations on the log grid
FLOAT_GRID = 3000       # vectorised float grid used only to find more minima to refine
MINIMA = 5              # local minima of the float grid refined (lowest first)
GOLDEN_ITERS = 36       # golden-section iterations per minimum (bracket 0.618^36 ~ 3e-8 of a cell)
TOL_REL = mp.mpf(10) ** -30
TARGET_REF_S = 0.1      # reference cost per design, target "well under"
BRUTE_ALIASES = 24
BRUTE_POINTS = 60

# Physically sensible ranges (log-uniform), SI.  Linear: a ball-screw or cable SEA in spring
# coordinates; rotary: a geared rotary SEA (N is then 1/gear ratio, dimensionless).
RANGES = {
    "linear": {"J_m": (1e-7, 1e-3), "B_m": (1e-6, 1e-2), "K": (1e3, 1e6), "N": (1e-5, 1e-2),
               "J_l": (0.05, 100.0), "B_l": (0.05, 1e3)},
    "rotary": {"J_m": (1e-7, 1e-2), "B_m": (1e-6, 1e-1), "K": (10.0, 1e5), "N": (1e-3, 1.0),
               "J_l": (1e-3, 10.0), "B_l": (1e-3, 100.0)},
}
PORTS = ("spring", "load")


def _logu(rng, lo, hi):
    return float(10 ** rng.uniform(math.log10(lo), math.log10(hi)))


# --- random designs --------------------------------------------------------------------------
def random_plant(rng, units):
    r = RANGES[units]
    p = {k: _logu(rng, *r[k]) for k in ("J_m", "B_m", "K", "N", "J_l", "B_l")}
    if rng.random() < 0.5:  # a DOB nominal model off by up to 2x either way
        p["Jh_m"] = p["J_m"] * _logu(rng, 0.5, 2.0)
        p["Bh_m"] = p["B_m"] * _logu(rng, 0.5, 2.0)
    return Plant(**p)


def random_gains(rng, plant, K_imp=0.0):
    """K_p [-], K_d [s] relative to the locked-load motor mode, Q cutoff around it."""
    wn = math.sqrt(plant.K * plant.N ** 2 / plant.J_m)
    f = min(max(wn / (2 * math.pi) * _logu(rng, 0.3, 100.0), 0.1), 5000.0)
    B_imp = 0.0 if rng.random() < 0.5 else plant.B_l * _logu(rng, 1e-3, 3.0)
    return Gains(K_p=_logu(rng, 0.1, 10.0), K_d=_logu(rng, 1e-2, 10.0) / wn, f_dob_hz=f,
                 K_imp=K_imp, B_imp=B_imp, q_damping=float(rng.uniform(0.5, 1.5)))


def structure_of(key):
    arch, ff = key.split("_")
    return Structure(arch, ff)


def sample_design(rng, max_tries=40):
    """One design near the certified K_imp boundary; returns (design, port, meta)."""
    units = "linear" if rng.random() < 0.5 else "rotary"
    key = STRUCTURE_KEYS[int(rng.integers(len(STRUCTURE_KEYS)))]
    port = PORTS[int(rng.integers(2))]
    side = "inside" if rng.random() < 0.5 else "outside"
    rel = _logu(rng, 1e-9, 1e-1)
    t0 = time.perf_counter()
    for tries in range(1, max_tries + 1):
        plant = random_plant(rng, units)
        d = Design(plant, structure_of(key), random_gains(rng, plant))
        iv = kimp_interval(d, port)
        ends = []
        if iv.feasible and math.isfinite(iv.hi) and iv.hi > 0:
            ends.append(("hi", iv.hi))
        if iv.feasible and iv.lo > 0:
            ends.append(("lo", iv.lo))
        if not ends:
            continue
        which, k = ends[int(rng.integers(len(ends)))]
        sign = (-1 if side == "inside" else 1) * (1 if which == "hi" else -1)
        K_imp = k * (1 + sign * rel)
        d = d.with_gains(K_imp=K_imp)
        meta = {"units": units, "structure": key, "port": port, "side": side, "end": which,
                "rel": rel, "interval": [iv.lo, iv.hi], "tries": tries,
                "interval_s": time.perf_counter() - t0}
        return d, port, meta
    raise RuntimeError(f"no design with a finite K_imp boundary after {max_tries} tries")


# --- the independent reference ---------------------------------------------------------------
def _params(design, conv):
    p, g = design.plant, design.gains
    names = ("J_m", "B_m", "Jh_m", "Bh_m", "K", "N", "J_l", "B_l")
    vals = [conv(getattr(p, k)) for k in names]
    gain = dict(K_p=conv(g.K_p), K_d=conv(g.K_d), w_q=conv(g.w_q), z=conv(g.q_damping),
                K_imp=conv(g.K_imp), B_imp=conv(g.B_imp))
    return dict(zip(names, vals)), gain


def z_spring(design, s, conv=float):
    """Z_s(s) = tau_s/omega_l from the block equations, eliminated by hand.

    u = a_t tau_s + a_m omega_m + a_l (omega_l = 1), motor (J_m s + B_m) omega_m = u - N tau_s,
    spring s tau_s = K (1 + N omega_m) give
    tau_s = (K (M^-1 - a_m) + K N a_l) / (s (M^-1 - a_m) - K N (a_t - N)).
    Works on numpy complex arrays (``conv=float``) and on mpmath mpc (``conv=mp.mpf``).
    """
    p, g = _params(design, conv)
    arch, ff = design.structure.key.split("_")
    K, N = p["K"], p["N"]
    gc = N if design.structure.gain_convention == "normalized" else 1
    C = gc * (g["K_p"] + g["K_d"] * s)
    I = g["K_imp"] / s + g["B_imp"]
    wq, z = g["w_q"], g["z"]
    Q = wq * wq / (s * s + 2 * z * wq * s + wq * wq)
    one_q = (s * s + 2 * z * wq * s) / (s * s + 2 * z * wq * s + wq * wq)  # 1 - Q, no cancellation
    Minv = p["J_m"] * s + p["B_m"]
    Pm_inv = p["Jh_m"] * s + p["Bh_m"]
    Pt_inv = (s * (p["Jh_m"] * s + p["Bh_m"]) + K * N * N) / (K * N)
    if ff == "zero":
        Cff = 0
    elif ff == "original":          # dobt only (none/dobm original are the zero loops)
        Cff = Pt_inv * Q
    elif arch == "none":
        Cff = N
    elif arch == "dobm":
        Cff = N * one_q
    else:
        Cff = Pt_inv * Q + N * one_q
    if arch == "none":
        a_t, a_m, a_l = -C, 0, (C + Cff) * I
    elif arch == "dobm":
        a_t, a_m, a_l = -C / one_q, -Q * Pm_inv / one_q, (C + Cff) * I / one_q
    else:
        a_t, a_m, a_l = (-C - Q * Pt_inv) / one_q, 0, (C + Cff) * I / one_q
    return (K * (Minv - a_m) + K * N * a_l) / (s * (Minv - a_m) - K * N * (a_t - N))


def _pmul(a, b):
    out = [mp.mpf(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x == 0:
            continue
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _padd(a, b):
    n = max(len(a), len(b))
    return [(a[i] if i < len(a) else 0) + (b[i] if i < len(b) else 0) for i in range(n)]


def _pdet(M):
    """Determinant of a square matrix of polynomials (ascending mpf lists), cofactors."""
    n = len(M)
    if n == 1:
        return M[0][0]
    out = [mp.mpf(0)]
    for j in range(n):
        if all(c == 0 for c in M[0][j]):
            continue
        minor = [row[:j] + row[j + 1:] for row in M[1:]]
        term = _pmul(M[0][j], _pdet(minor))
        if j % 2:
            term = [-c for c in term]
        out = _padd(out, term)
    return out


def char_poly(design):
    """det A(s) of the block equations in [omega_m, tau_s, u, dhat, f], omega_l = 0."""
    p, g = _params(design, mp.mpf)
    arch, ff = design.structure.key.split("_")
    K, N = p["K"], p["N"]
    gc = N if design.structure.gain_convention == "normalized" else mp.mpf(1)
    O, E = [mp.mpf(0)], [mp.mpf(1)]
    wq, z = g["w_q"], g["z"]
    Qn, Qd = [wq * wq], [wq * wq, 2 * z * wq, mp.mpf(1)]
    C = [gc * g["K_p"], gc * g["K_d"]]
    rows = [[[p["B_m"], p["J_m"]], [N], [-E[0]], O, O],          # motor
            [[-K * N], [0, mp.mpf(1)], O, O, O],                 # spring
            [O, C, E, E, [-E[0]]]]                               # torque law
    if arch == "none":
        rows.append([O, O, O, E, O])
    elif arch == "dobm":
        rows.append([[-c for c in _pmul(Qn, [p["Bh_m"], p["Jh_m"]])], O, Qn, Qd, O])
    else:
        ptn = [K * N * N, p["Bh_m"], p["Jh_m"]]
        rows.append([O, [-c for c in _pmul(Qn, ptn)], [K * N * Qn[0]],
                     [K * N * c for c in Qd], O])
    if ff == "zero" or (arch == "none"):
        rows.append([O, O, O, O, E])                             # f = C_ff tau_ref, static
    elif arch == "dobm":
        rows.append([O, O, O, O, Qd])
    else:
        rows.append([O, O, O, O, [K * N * c for c in Qd]])
    d = _pdet(rows)
    while len(d) > 1 and d[-1] == 0:
        d.pop()
    return d


def poles(design):
    """Closed-loop poles (mpmath polyroots at DPS digits, on the frequency-scaled polynomial)."""
    c = char_poly(design)
    n = len(c) - 1
    if n == 0:
        return [], mp.mpf(1)
    sc = (abs(c[0]) / abs(c[-1])) ** (mp.mpf(1) / n) if c[0] != 0 else mp.mpf(1)
    t = [c[k] * sc ** k for k in range(n + 1)]               # c(sc * t)
    lead = t[-1]
    monic = [x / lead for x in reversed(t)]
    try:
        roots = mp.polyroots(monic, maxsteps=200, extraprec=2 * DPS)
    except mp.libmp.NoConvergence:
        roots = mp.polyroots(monic, maxsteps=2000, extraprec=6 * DPS)
    return [r * sc for r in roots], sc


def reference_check(design, port, extra_omegas=()):
    """Independent verdict: poles, residue at 0 and min Re Z_s + shift (see module doc)."""
    t0 = time.perf_counter()
    shift = design.plant.B_l if port == "load" else 0.0
    with mp.workdps(DPS):
        rts, sc = poles(design)
        max_re = max((r.real / abs(r) for r in rts), default=mp.mpf(-1))
        stable = all(r.real < 0 for r in rts)
        mags = [float(abs(r)) for r in rts if r != 0] + [design.gains.w_q, float(sc)]
        w_lo, w_hi = min(mags) * 1e-4, max(mags) * 1e4
        sh = mp.mpf(shift)

        def re_mp(w):
            return mp.re(z_spring(design, mp.mpc(0, w), mp.mpf)) + sh

        # float grid (vectorised) to find the basins; mpmath grid for the values
        wf = np.logspace(math.log10(w_lo), math.log10(w_hi), FLOAT_GRID)
        with np.errstate(all="ignore"):
            rf = np.real(z_spring(design, 1j * wf)) + shift
        wm = np.logspace(math.log10(w_lo), math.log10(w_hi), MP_GRID)
        rm = [re_mp(mp.mpf(float(w))) for w in wm]
        scale = max(abs(z_spring(design, mp.mpc(0, mp.mpf(float(w))), mp.mpf)) for w in wm[::8])
        # brackets: the MINIMA lowest local minima of the dense float grid, and the lowest
        # of the mpmath grid unless a float bracket already lies inside its cell
        k = len(wf)
        loc = [i for i in range(1, k - 1) if rf[i] <= rf[i - 1] and rf[i] <= rf[i + 1]]
        loc = sorted(loc, key=lambda i: rf[i])[:MINIMA]
        brackets = [(float(wf[i - 1]), float(wf[i + 1])) for i in loc]
        im = min(range(1, MP_GRID - 1), key=lambda i: rm[i])
        if not any(wm[im - 1] <= lo and hi <= wm[im + 1] for lo, hi in brackets):
            brackets.append((float(wm[im - 1]), float(wm[im + 1])))
        best, w_best = min(zip(rm, wm), key=lambda t: t[0])
        w_best = float(w_best)
        gr = (mp.sqrt(5) - 1) / 2
        for lo, hi in brackets:
            a, b = mp.log(mp.mpf(lo)), mp.log(mp.mpf(hi))
            c1, c2 = b - gr * (b - a), a + gr * (b - a)
            f1, f2 = re_mp(mp.exp(c1)), re_mp(mp.exp(c2))
            for _ in range(GOLDEN_ITERS):
                if f1 < f2:
                    b, c2, f2 = c2, c1, f1
                    c1 = b - gr * (b - a)
                    f1 = re_mp(mp.exp(c1))
                else:
                    a, c1, f1 = c1, c2, f2
                    c2 = a + gr * (b - a)
                    f2 = re_mp(mp.exp(c2))
            for f, c in ((f1, c1), (f2, c2)):
                if f < best:
                    best, w_best = f, float(mp.exp(c))
        # the two ends: w -> 0 and w -> inf
        for w in (w_lo * 1e-8, w_hi * 1e8):
            f = re_mp(mp.mpf(w))
            if f < best:
                best, w_best = f, w
        # residue of Z_s at s = 0: s Z_s(s) at a tiny real s
        s0 = mp.mpf(w_lo) * mp.mpf(10) ** -20
        residue = mp.re(s0 * z_spring(design, mp.mpc(s0, 0), mp.mpf))
        tol = TOL_REL * scale
        extra = [(float(w), re_mp(mp.mpf(w))) for w in extra_omegas
                 if w is not None and math.isfinite(w) and w > 0]
        passive = bool(stable and residue >= -tol and best >= -tol)
        return {"passive": passive, "stable": bool(stable), "max_re_over_abs": float(max_re),
                "residue": float(residue), "min_re": float(best), "worst_omega": w_best,
                "tol": float(tol), "degree": len(rts),
                "at_synth_omega": [(w, float(v)) for w, v in extra],
                "witness_negative": any(v < -tol for _, v in extra),
                "seconds": time.perf_counter() - t0}


# --- one design ------------------------------------------------------------------------------
def run_one(seed: int, index: int) -> dict:
    """Design ``index`` of run ``seed``: its own generator, so results do not depend on --jobs."""
    rng = np.random.default_rng([seed, index])
    d, port, meta = sample_design(rng)
    t0 = time.perf_counter()
    cert = certify(d, port)
    t_cert = time.perf_counter() - t0
    ref = reference_check(d, port, extra_omegas=[cert.worst_omega])
    if cert.passive and not ref["passive"]:
        kind = "false passive"
    elif not cert.passive and ref["passive"]:
        kind = "safe disagreement"
    else:
        kind = "agree"
    g = d.gains
    return {"index": index, **meta, "kind": kind,
            "plant": {k: getattr(d.plant, k) for k in ("J_m", "B_m", "Jh_m", "Bh_m", "K", "N",
                                                       "J_l", "B_l")},
            "gains": {"K_p": g.K_p, "K_d": g.K_d, "f_dob_hz": g.f_dob_hz, "K_imp": g.K_imp,
                      "B_imp": g.B_imp, "q_damping": g.q_damping},
            "synth": {"passive": cert.passive, "stable": cert.stable, "margin": cert.margin,
                      "worst_omega": None if math.isinf(cert.worst_omega) else cert.worst_omega,
                      "reason": cert.reason},
            "reference": ref, "certify_s": t_cert}


def summarize(rows):
    errors = [r for r in rows if r["kind"] == "error"]
    rows = [r for r in rows if r["kind"] != "error"]
    n = len(rows)
    out = {"designs": n, "errors": len(errors),
           "synth_passive": sum(r["synth"]["passive"] for r in rows),
           "reference_passive": sum(r["reference"]["passive"] for r in rows),
           "agree": sum(r["kind"] == "agree" for r in rows),
           "false_passive": sum(r["kind"] == "false passive" for r in rows),
           "safe_disagreements": sum(r["kind"] == "safe disagreement" for r in rows),
           "safe_explained_by_witness": sum(r["kind"] == "safe disagreement"
                                            and r["reference"]["witness_negative"] for r in rows),
           "stability_mismatch": sum(r["synth"]["stable"] != r["reference"]["stable"]
                                     for r in rows),
           "inside_not_passive": sum(r["side"] == "inside" and not r["synth"]["passive"]
                                     for r in rows),
           "outside_passive": sum(r["side"] == "outside" and r["synth"]["passive"] for r in rows)}
    # synth's margin is the exact minimum: the reference grid minimum may not be lower
    over = [r for r in rows if math.isfinite(r["synth"]["margin"])
            and r["reference"]["min_re"] < r["synth"]["margin"]
            - max(1e-9 * abs(r["synth"]["margin"]), 1e3 * r["reference"]["tol"])]
    out["margin_overstated"] = len(over)
    for key in ("certify_s", "interval_s"):
        v = [r[key] for r in rows]
        out[key + "_mean"] = float(np.mean(v)) if v else math.nan
    v = [r["reference"]["seconds"] for r in rows]
    out["reference_s_mean"] = float(np.mean(v)) if v else math.nan
    out["reference_s_max"] = float(np.max(v)) if v else math.nan
    out["by_group"] = {}
    for units in RANGES:
        for key in STRUCTURE_KEYS:
            for port in PORTS:
                g = [r for r in rows if r["units"] == units and r["structure"] == key
                     and r["port"] == port]
                out["by_group"][f"{units}/{key}/{port}"] = {
                    "n": len(g), "synth_passive": sum(r["synth"]["passive"] for r in g),
                    "false_passive": sum(r["kind"] == "false passive" for r in g),
                    "safe": sum(r["kind"] == "safe disagreement" for r in g)}
    return out


def _off_side(rows):
    """Designs put inside the interval that synth finds not passive, or outside and passive
    (a one-point interval has no inside; an end pulled inwards by the interval's
    confirmation step has a thin outside that is passive)."""
    return [r for r in rows if r["kind"] != "error"
            and (r["side"] == "inside") != r["synth"]["passive"]]


def run(n: int, seed: int, jobs: int = 1, progress=None, checkpoint=None):
    """Designs 0..n-1 of run ``seed``; every ``progress`` designs a line on stderr and
    ``checkpoint(rows)`` (the benchmark writes its JSON then, marked partial)."""
    def tick(rows):
        if progress and len(rows) % progress == 0:
            print(f"  {len(rows)}/{n}", file=sys.stderr, flush=True)
            if checkpoint:
                checkpoint(rows)
    if jobs > 1:
        from multiprocessing import get_context
        with get_context("fork").Pool(jobs) as pool:
            rows = []
            for r in pool.imap(_run_index, [(seed, i) for i in range(n)], chunksize=4):
                rows.append(r)
                tick(rows)
            return rows
    rows = []
    for i in range(n):
        rows.append(run_one_safe(seed, i))
        tick(rows)
    return rows


def _run_index(args):
    warnings.simplefilter("ignore")
    return run_one_safe(*args)


def run_one_safe(seed: int, index: int) -> dict:
    """:func:`run_one`, an exception recorded as an ``error`` row (counted, never dropped)."""
    try:
        return run_one(seed, index)
    except Exception as e:  # noqa: BLE001 - a benchmark row, reported in the table
        return {"index": index, "kind": "error", "error": f"{type(e).__name__}: {e}"}


# --- sampled-data ----------------------------------------------------------------------------
def run_sampled_one(seed: int, index: int) -> dict:
    from synth.deploy import sampled_exact as se

    rng = np.random.default_rng([seed, 10**6 + index])
    for tries in range(1, 60):
        d, _, meta = sample_design(rng)
        d = d.with_gains(B_imp=0.0)
        fs = _logu(rng, 500.0, 5000.0)
        delay = int(rng.integers(0, 3))
        if d.gains.f_dob_hz >= 0.4 * fs:   # the Q filter is pre-warped: well below Nyquist
            continue
        rho = max(se.sampled_stability(d, fs, delay, free=False)[1],
                  se.sampled_stability(d, fs, delay, free=True)[1])
        if not rho < 1 - 1e-6:
            continue
        m, _ = se.numeric_margin(d, fs, delay)
        side = "inside" if index % 2 == 0 else "outside"
        delta = d.plant.B_l * _logu(rng, 1e-4, 1e-1) * (1 if side == "inside" else -1)
        B_l = d.plant.B_l - m + delta
        if B_l <= 0:
            continue
        d = replace(d, plant=replace(d.plant, B_l=B_l))
        break
    else:
        raise RuntimeError("no stable sampled design found")
    t0 = time.perf_counter()
    cert = se.sampled_certificate(d, fs, delay, "load")
    t_cert = time.perf_counter() - t0
    t0 = time.perf_counter()
    om = [w * f for w in (cert.worst_omega,) if math.isfinite(w) and w > 0
          for f in (0.98, 0.995, 1.0, 1.005, 1.02)]
    bf_grid = se.brute_force_margin(d, fs, delay, BRUTE_ALIASES, points=BRUTE_POINTS)
    bf_w = se.brute_force_margin(d, fs, delay, BRUTE_ALIASES, omega=om) if om else bf_grid
    bf = min(bf_grid, bf_w, key=lambda t: t[0])
    t_bf = time.perf_counter() - t0
    escalation = []
    if cert.verdict == "not passive" and bf[0] >= -1e-9 * max(1.0, d.plant.B_l) and om:
        # a principal section only decreases to the exact margin as it grows: show the trend
        for n_al in (4 * BRUTE_ALIASES, 8 * BRUTE_ALIASES):
            escalation.append((n_al, se.brute_force_margin(d, fs, delay, n_al,
                                                           omega=om)[0]))
    tol = 1e-9 * max(1.0, d.plant.B_l)
    if cert.verdict == "passive" and bf[0] < -tol:
        kind = "false passive"
    elif cert.verdict == "not passive" and bf[0] >= -tol:
        kind = "safe disagreement"
    elif cert.verdict == "unknown":
        kind = "unknown"
    else:
        kind = "agree"
    return {"index": index, "structure": meta["structure"], "units": meta["units"],
            "side": side, "sample_rate_hz": fs, "delay_samples": delay, "B_l": d.plant.B_l,
            "verdict": cert.verdict, "margin": cert.margin, "brute_force_margin": bf[0],
            "brute_force_omega": bf[1], "brute_force_more_aliases": escalation, "kind": kind, "proof_boxes": cert.proof_boxes,
            "reason": cert.reason, "certificate_s": t_cert, "brute_force_s": t_bf,
            "tries": tries}


def _run_sampled_index(args):
    warnings.simplefilter("ignore")
    try:
        return run_sampled_one(*args)
    except Exception as e:  # noqa: BLE001 - a benchmark row, reported in the table
        return {"index": args[1], "kind": "error", "error": f"{type(e).__name__}: {e}"}


def run_sampled(n: int, seed: int, jobs: int = 1, checkpoint=None):
    """Sampled-data designs 0..n-1 of run ``seed``; ``checkpoint(rows)`` after each."""
    rows = []
    if jobs > 1:
        from multiprocessing import get_context
        with get_context("fork").Pool(jobs) as pool:
            for r in pool.imap(_run_sampled_index, [(seed, i) for i in range(n)]):
                rows.append(r)
                if checkpoint:
                    checkpoint(rows)
        return rows
    for i in range(n):
        rows.append(_run_sampled_index((seed, i)))
        if checkpoint:
            checkpoint(rows)
    return rows


def summarize_sampled(rows):
    errors = [r for r in rows if r["kind"] == "error"]
    rows = [r for r in rows if r["kind"] != "error"]
    return {"designs": len(rows), "errors": len(errors),
            "passive": sum(r["verdict"] == "passive" for r in rows),
            "not_passive": sum(r["verdict"] == "not passive" for r in rows),
            "unknown": sum(r["verdict"] == "unknown" for r in rows),
            "false_passive": sum(r["kind"] == "false passive" for r in rows),
            "safe_disagreements": sum(r["kind"] == "safe disagreement" for r in rows),
            "agree": sum(r["kind"] == "agree" for r in rows),
            "certificate_s_mean": float(np.mean([r["certificate_s"] for r in rows])) if rows
            else math.nan,
            "brute_force_s_mean": float(np.mean([r["brute_force_s"] for r in rows])) if rows
            else math.nan,
            "brute_force_aliases": BRUTE_ALIASES, "brute_force_points": BRUTE_POINTS}


# --- main ------------------------------------------------------------------------------------
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--sampled", type=int, default=0, metavar="N",
                    help="also run N designs with the exact sampled-data certificate")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "soundness.json")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    from rich.console import Console
    from rich.table import Table

    con = Console(width=150)
    doc = {"n": args.n, "seed": args.seed, "jobs": args.jobs,
           "machine": {"python": platform.python_version(), "platform": platform.platform(),
                       "cpus": os.cpu_count()}}
    if args.n > 0:
        _continuous(args, con, Table, doc)
    if args.sampled:
        _sampled(args, con, Table, doc)


def _continuous(args, con, Table, doc):
    t0 = time.perf_counter()

    def checkpoint(rows):
        part = {**doc, "partial": True, "designs_done": len(rows),
                "wall_s": time.perf_counter() - t0, "summary": summarize(rows),
                "disagreements": [r for r in rows if r["kind"] not in ("agree", "error")],
                "errors": [r for r in rows if r["kind"] == "error"],
                "off_side": _off_side(rows)}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(part, indent=1, default=float))

    rows = run(args.n, args.seed, args.jobs, progress=max(min(args.n // 20, 250), 1),
               checkpoint=checkpoint)
    wall = time.perf_counter() - t0
    s = summarize(rows)
    tab = Table(title=f"continuous certificate vs independent mpmath reference "
                      f"({s['designs']} designs, seed {args.seed})")
    for c in ("designs", "synth passive", "ref. passive", "agree", "false passive (goal 0)",
              "safe disagreements", "stability mismatch", "margin overstated",
              "certify [ms]", "reference [ms]", "interval [ms]"):
        tab.add_column(c)
    tab.add_row(f"{s['designs']} (+{s['errors']} errors)", str(s["synth_passive"]), str(s["reference_passive"]),
                str(s["agree"]), str(s["false_passive"]),
                f"{s['safe_disagreements']} ({s['safe_explained_by_witness']} negative at "
                f"synth's w)", str(s["stability_mismatch"]), str(s["margin_overstated"]),
                f"{1e3 * s['certify_s_mean']:.1f}", f"{1e3 * s['reference_s_mean']:.1f}",
                f"{1e3 * s['interval_s_mean']:.1f}")
    con.print(tab)
    tab = Table(title="by structure (both unit systems)")
    for c in ("structure", "port", "n", "synth passive", "false passive", "safe"):
        tab.add_column(c)
    for key in STRUCTURE_KEYS:
        for port in PORTS:
            g = [v for k, v in s["by_group"].items() if k.split("/")[1:] == [key, port]]
            tab.add_row(key, port, str(sum(v["n"] for v in g)),
                        str(sum(v["synth_passive"] for v in g)),
                        str(sum(v["false_passive"] for v in g)), str(sum(v["safe"] for v in g)))
    con.print(tab)
    bad = [r for r in rows if r["kind"] not in ("agree", "error")]
    for r in [r for r in rows if r["kind"] == "error"][:20]:
        con.print(f"  error: #{r['index']}: {r['error']}")
    for r in bad[:20]:
        con.print(f"  {r['kind']}: #{r['index']} {r['units']} {r['structure']} {r['port']} "
                  f"{r['side']} rel {r['rel']:.2e}: synth margin {r['synth']['margin']:.6g}, "
                  f"ref min {r['reference']['min_re']:.6g} at {r['reference']['worst_omega']:.4g}"
                  f" rad/s, at synth's w {r['reference']['at_synth_omega']}")
    doc.update({"partial": False, "designs_done": len(rows), "wall_s": wall, "errors": [r for r in rows if r["kind"] == "error"],
           "summary": s, "settings": {"dps": DPS, "mp_grid": MP_GRID, "float_grid": FLOAT_GRID,
                                      "minima": MINIMA, "golden_iters": GOLDEN_ITERS,
                                      "tol_rel": float(TOL_REL), "ranges": RANGES,
                                      "target_reference_s": TARGET_REF_S},
           "disagreements": bad, "off_side": _off_side(rows)})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1, default=float))
    con.print(f"wrote {args.out} ({wall:.0f} s for the continuous run)")


def _sampled(args, con, Table, doc):
    if True:  # noqa: SIM108 - one block, as the continuous part
        t0 = time.perf_counter()

        def checkpoint(rows):
            ss = {**summarize_sampled(rows), "wall_s": time.perf_counter() - t0}
            doc["sampled"] = {"partial": True, "designs_done": len(rows), "summary": ss,
                              "rows": rows}
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(doc, indent=1, default=float))
            print(f"  sampled {len(rows)}/{args.sampled}", file=sys.stderr, flush=True)

        srows = run_sampled(args.sampled, args.seed, args.jobs, checkpoint=checkpoint)
        ss = summarize_sampled(srows)
        ss["wall_s"] = time.perf_counter() - t0
        tab = Table(title=f"sampled-data certificate vs brute-force lifted margin "
                          f"({ss['designs']} designs, load port, B_imp = 0)")
        for c in ("designs", "passive", "not passive", "unknown", "false passive (goal 0)",
                  "safe disagreements", "certificate [s]", "brute force [s]"):
            tab.add_column(c)
        tab.add_row(*(str(ss[k]) for k in ("designs", "passive", "not_passive", "unknown",
                                           "false_passive", "safe_disagreements")),
                    f"{ss['certificate_s_mean']:.2f}", f"{ss['brute_force_s_mean']:.2f}")
        con.print(tab)
        doc["sampled"] = {"partial": False, "designs_done": len(srows), "summary": ss,
                          "rows": srows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1, default=float))
    con.print(f"wrote {args.out} ({ss['wall_s']:.0f} s for the sampled-data run)")


if __name__ == "__main__":
    main()
