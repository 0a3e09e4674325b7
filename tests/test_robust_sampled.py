"""The robust sampled-data certificate (synth.certification.robust_sampled, docs/robust.md).

Known answers come from the per-plant exact sampled-data certificate
(synth.deploy.sampled_exact.sampled_certificate) and its numeric margin: a robust "passive"
must never meet a plant of the set below the required margin, and a robust "not passive"
must name a plant of the set that the per-plant certificate proves not passive.
"""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest

from synth.deploy.robust_sampled import (LOAD_PARAMS, LOOP_PARAMS, _box_loop,
                                                _plant_loop, point_certificate,
                                                robust_sampled_certify)
from synth.deploy.sampled_exact import (_ArbOps, _primitives, numeric_margin,
                                        sampled_certificate)
from synth.model.core import Design, Gains, Plant, Structure
from synth.spec.problem import PLANT_SET_PARAMS, PlantSet

FS = 1000.0
#: the RFSEA of problems/rfsea_1khz.yaml
NOM = Plant(J_m=6.4e-6, B_m=6e-5, J_l=7.0, B_l=100.0, K=141350.0, N=1.2732366e-4)
#: none/proposed at 1 kHz, 1 sample: numeric K_imp limit about 1.4223e5 N/m (bisection on
#: numeric_margin >= 0); 1e5 is well inside (numeric margin 99.83 N s/m)
SOFT = Design(NOM, Structure("none", "proposed"), Gains(3.0, 0.03, 30.0, 1.0e5))
STIFF = Design(NOM, Structure("none", "proposed"), Gains(3.0, 0.03, 30.0, 0.99 * 142234.745))


def _set(**rel):
    """A box around NOM: each named parameter within +-rel (relative)."""
    box = {n: (getattr(NOM, n),) * 2 for n in PLANT_SET_PARAMS}
    for n, r in rel.items():
        v = getattr(NOM, n)
        box[n] = (v * (1 - r), v * (1 + r))
    return PlantSet(box=box, nominal=NOM)


def _random_plants(pset, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        kw = {k: (lo if lo == hi else math.exp(rng.uniform(math.log(lo), math.log(hi))))
              for k, (lo, hi) in pset.box.items()}
        out.append(replace(NOM, **kw))
    return out


def test_proved_over_a_set_and_every_sampled_plant_agrees():
    """Passive over a (narrow) box of K, J_l and B_l: 200 random plants of it have a numeric
    margin >= the required one, and three of them are proved passive one by one."""
    pset = _set(K=2e-6, J_l=3e-4, B_l=3e-3)
    rc = robust_sampled_certify(SOFT, pset, FS, 1, "load", 1.0, random_plants=4)
    assert rc.verdict == "passive" and rc.passive, rc.reason
    assert rc.margin_lower_bound == 1.0 and rc.covers_model_interval and rc.boxes >= 2
    assert pset.contains(replace(NOM, **rc.worst_plant))
    plants = _random_plants(pset, 200, 1)
    margins = [numeric_margin(replace(SOFT, plant=p), FS, 1)[0] for p in plants]
    assert min(margins) >= 1.0, min(margins)
    assert rc.worst_margin >= 1.0
    for p in plants[:3]:
        c = sampled_certificate(replace(SOFT, plant=p), FS, 1, "load", 1.0)
        assert c.passive, c.reason


def test_nominal_only_design_is_not_passive_somewhere_in_the_set():
    """Proved passive at the rate for the nominal plant only (0.99 of its numeric K_imp
    limit); over B_m +-25 % and K +-10 % a plant is proved not passive, and the per-plant
    certificate agrees."""
    assert sampled_certificate(STIFF, FS, 1, "load", 1.0, max_boxes=3000).passive
    pset = _set(B_m=0.25, K=0.1)
    rc = robust_sampled_certify(STIFF, pset, FS, 1, "load", 1.0)
    assert rc.verdict == "not passive" and not rc.passive and rc.margin_lower_bound is None
    wp = replace(NOM, **rc.worst_plant)
    assert pset.contains(wp) and wp != NOM
    c = sampled_certificate(replace(STIFF, plant=wp), FS, rc.worst_delay, "load", 1.0)
    assert c.verdict == "not passive" and c.margin == pytest.approx(rc.worst_margin)


def test_budget_spent_is_not_proven_never_passive():
    pset = _set(K=1e-3, B_m=1e-3)          # the ball proof does not close on the whole box
    rc = robust_sampled_certify(SOFT, pset, FS, (1, 2), "load", 1.0, max_boxes=2,
                                random_plants=2)
    assert rc.verdict == "not proven" and not rc.passive and rc.margin_lower_bound is None
    assert "budget of 2 parameter boxes spent" in rc.reason and rc.delays == (1, 2)
    rc = robust_sampled_certify(SOFT, pset, FS, 1, "load", 1.0, time_limit=0.0,
                                random_plants=0)
    assert rc.verdict == "not proven" and "time limit" in rc.reason
    assert "NOT PROVEN" in rc.text() and "PASSIVE (proved" not in rc.text()


@pytest.mark.slow
def test_every_delay_of_a_range_is_proved():
    """A delay range [1, 2]: each delay proved (the numeric margin at the nominal plant is
    above the requirement at both, and the per-plant certificate proves delay 2)."""
    pset = _set(K=2e-6, J_l=3e-4, B_l=3e-3)
    rc = robust_sampled_certify(SOFT, pset, FS, (1, 2), "load", 1.0, random_plants=4)
    assert rc.passive and rc.delays == (1, 2), rc.reason
    assert "every delay of [1, 2]" in rc.reason and "delay 1..2 sample(s)" in rc.text()
    assert sampled_certificate(SOFT, FS, 2, "load", 1.0).passive


def test_the_nominal_model_interval_is_not_claimed():
    """The controller runs one nominal model: over an interval of Jh_m the sampled proof
    covers the deployed model only, and says so."""
    pset = _set(Jh_m=0.3)
    rc = robust_sampled_certify(SOFT, pset, FS, 1, "load", 1.0, max_boxes=0,
                                random_plants=0)
    assert not rc.covers_model_interval and "NOT covered" in rc.covered
    assert rc.verdict == "not proven"


def test_ball_loop_encloses_every_plant_of_its_box():
    """The inputs of the 3x3 test computed with plant balls over a sub-box contain the
    values of random point plants of the sub-box (the containment the proof rests on)."""
    from flint import acb, arb, ctx

    box = {"J_m": (6.3e-6, 6.5e-6), "B_m": (5.5e-5, 6.5e-5), "K": (1.40e5, 1.43e5),
           "N": (1.27e-4, 1.28e-4), "J_l": (7.0, 7.0), "B_l": (100.0, 100.0)}
    old = ctx.prec
    ctx.prec = 106
    try:
        ball = _box_loop(SOFT, box, FS, 1, "load", 100.0).as_arb()
        phi = acb(arb(0.3))
        enc = _primitives(ball, phi, _ArbOps(), arb(0.5), 3)
        rng = np.random.default_rng(3)
        for _ in range(20):
            p = replace(NOM, **{n: rng.uniform(*box[n]) for n in LOOP_PARAMS + LOAD_PARAMS})
            pt = _plant_loop(SOFT, p, FS, 1, "load").as_arb()
            vals = _primitives(pt, phi, _ArbOps(), arb(0.5), 3)
            for e, v in zip(enc, vals):
                assert acb(e).contains(acb(v)), (e, v)
    finally:
        ctx.prec = old


def test_point_certificate_is_the_per_plant_certificate():
    """With a controller that does not use the parameters that differ (none: K enters no
    block), the deployed-controller certificate is the per-plant one."""
    p = replace(NOM, K=1.2e5, B_m=5e-5)
    v, m, w, _ = point_certificate(STIFF, p, FS, 1, "load", 1.0, prove=False)
    c = sampled_certificate(replace(STIFF, plant=p), FS, 1, "load", 1.0, prove=False)
    assert (m, w) == (c.margin, c.worst_omega)
    assert v == c.verdict


# ------------------------------------------------------------ wiring: gain file, check
NARROW_SPEC = """\
name: rfsea-narrow-set
plant:
  J_m: 6.4e-6
  B_m: 6.0e-5
  J_l: [6.9979, 7.0021]
  B_l: [99.7, 100.3]
  K: [141349.717, 141350.283]
  N: 1.2732366e-4
controller:
  architecture: none
  feedforward: proposed
  K_p: 3.0
  K_d: 0.03
  f_dob_hz: 30.0
  B_imp: 0.0
  K_imp: 100000.0
safety:
  port: load
  margin: 1.0
export:
  sample_rate_hz: 1000.0
  delay_samples: 1
"""


def _cli(args, cwd):
    import os
    import subprocess
    import sys

    env = {**os.environ, "COLUMNS": "250"}
    r = subprocess.run([sys.executable, "-m", "synth", *args], cwd=cwd, capture_output=True,
                       timeout=900, text=True, env=env)
    return r.returncode, r.stdout, r.stderr


@pytest.mark.slow
def test_gain_file_records_the_sampled_proof_over_the_set_and_check_reproves_it(tmp_path):
    """A gain file over a set at a rate is written only with the sampled-data loop proved
    over the set; ``check --gains`` proves it again; ``check`` reports it."""
    import yaml

    from synth.certification.robust import robust_certify_spec
    from synth.deploy.robust_sampled import with_sampled_proof
    from synth.deploy.gainfile import write_gain_file
    from synth.errors import NotCertifiedError
    from synth.spec.problem import load_spec

    path = tmp_path / "narrow.yaml"
    path.write_text(NARROW_SPEC)
    s = load_spec(path)
    d = Design(s.plant_model, Structure("none", "proposed"), Gains(3.0, 0.03, 30.0, 1.0e5))
    cert = with_sampled_proof(robust_certify_spec(d, s), d, s)
    assert cert.passive and cert.sampled_proof is not None and cert.sampled_proof.passive
    assert "PASSIVE (proved, margin >= 1)" in cert.sampled
    gf = write_gain_file(tmp_path / "g.gains.yaml", s, d, {}, require_port="load",
                         plant_set=cert)
    doc = yaml.safe_load(gf.read_text())
    assert doc["plant_set"]["sampled"] == cert.sampled
    rc, out, err = _cli(["check", str(path), "--gains", str(gf)], tmp_path)
    assert rc == 0, (out, err)
    rc, out, err = _cli(["check", str(path)], tmp_path)
    assert rc == 0, (out, err)
    assert "sampled-data loop at 1000 Hz, delay 1 sample(s): PASSIVE (proved" in out
    # a certificate whose sampled proof over the set is missing or not passive: refused
    with pytest.raises(NotCertifiedError, match="sampled-data loop over the plant set"):
        write_gain_file(tmp_path / "h.gains.yaml", s, d, {}, require_port="load",
                        plant_set=replace(cert, sampled_proof=None))
    bad = replace(cert.sampled_proof, verdict="not proven", reason="budget")
    with pytest.raises(NotCertifiedError, match="not proven: budget"):
        write_gain_file(tmp_path / "h.gains.yaml", s, d, {}, require_port="load",
                        plant_set=replace(cert, sampled_proof=bad))
    assert not (tmp_path / "h.gains.yaml").exists()


# ------------------------------------------------ mean-value form of the stability test
#: a moderately wide box (relative): the load-free loop's ball test of W fails on it
MV_REL = {"J_m": 3e-4, "B_m": 2e-2, "K": 2e-3, "N": 1e-4, "J_l": 3e-3, "B_l": 1e-2}


def _mv_setup(free, rel=MV_REL):
    from synth.deploy.robust_sampled import _controller_ss, mean_value_w

    box = _set(**rel).box
    loop = _plant_loop(SOFT, NOM, FS, 1, "load")
    ctrl = _controller_ss(loop)
    return box, loop, ctrl, mean_value_w(loop, box, free, ctrl)


def _point_w(loop, ctrl, p, free):
    """W of one plant by the per-plant path (point balls through the same functions)."""
    from synth.deploy.robust_sampled import _loop_w, _plant_balls

    pt = {n: (float(getattr(p, n)),) * 2 for n in LOOP_PARAMS + LOAD_PARAMS}
    return _loop_w(loop, _plant_balls(pt, free), ctrl)


def _mv_plants(box, n, seed):
    """The vertices of the box in its first three varying parameters and random plants."""
    rng = np.random.default_rng(seed)
    out = [replace(NOM, **{k: lo if rng.random() < 0.5 else hi for k, (lo, hi) in box.items()})
           for _ in range(8)]
    for _ in range(n):
        out.append(replace(NOM, **{k: rng.uniform(lo, hi) for k, (lo, hi) in box.items()}))
    return out


@pytest.mark.parametrize("free", [False, True])
def test_mean_value_form_of_w_contains_every_plant_of_the_box(free):
    """``W(p) in Wc + sum_i (p_i - c_i) D_i`` entrywise, with the exact offsets of each
    plant: the per-plant W of vertices and random plants of a wide box (the containment the
    mean-value stability test rests on; a wrong sign of the exponential's derivative or a
    dropped output-row derivative breaks it, checked by hand)."""
    from flint import arb, ctx

    old = ctx.prec
    ctx.prec = 256
    try:
        box, loop, ctrl, (Wc, D, delta, names) = _mv_setup(free)
        centre = [dl_c for dl_c in (arb(_ball_mid(box[n])) for n in names)]
        for p in _mv_plants(box, 16, 5):
            W = _point_w(loop, ctrl, p, free)
            enc = Wc
            for n, c, Di in zip(names, centre, D):
                enc = enc + Di * (arb(float(getattr(p, n))) - c)
            for i in range(W.nrows()):
                for k in range(W.ncols()):
                    assert enc[i, k].contains(W[i, k]), (i, k, enc[i, k], W[i, k])
    finally:
        ctx.prec = old


def _ball_mid(lohi):
    from synth.deploy.robust_sampled import _ball

    return _ball(*lohi).mid()


def test_mean_value_q_contains_q_of_every_plant_of_the_box():
    """The enclosure of ``Q(p) = P(p) - W(p)^T P(p) W(p)`` (``P(p) = Pc + sum_i delta_i
    P_i``, any float Pc, P_i) contains Q computed directly from the per-plant W of vertices
    and random plants: with the offsets as the box's balls (the proof's use) and, sharper,
    as each plant's exact offsets (then the radius comes from D_i's only, and the P_i are
    taken large, so that a sign error in L_i, a dropped M_ij, M_ii or the third-order term
    breaks it; checked by hand)."""
    from flint import arb, arb_mat, ctx

    from synth.deploy.robust_sampled import mean_value_pq

    old = ctx.prec
    ctx.prec = 256
    try:
        box, loop, ctrl, (Wc, D, delta, names) = _mv_setup(True)
        n = Wc.nrows()
        rng = np.random.default_rng(7)
        Pc = np.eye(n) + 0.1 * rng.standard_normal((n, n))
        Pc = Pc + Pc.T
        Pis = [(lambda X: (X + X.T) * 30.0 / abs(float(d.rad())))(rng.standard_normal((n, n)))
               for d in delta]
        _, Q = mean_value_pq(Pc, Pis, Wc, D, delta)
        for p in _mv_plants(box, 12, 8):
            dl = [arb(float(getattr(p, k))) - arb(_ball_mid(box[k])) for k in names]
            Pp = arb_mat(Pc.tolist())
            for d, Pi in zip(dl, Pis):
                Pp = Pp + arb_mat(Pi.tolist()) * d
            W = _point_w(loop, ctrl, p, True)
            Qp = Pp - W.transpose() * (Pp * W)
            _, Qd = mean_value_pq(Pc, Pis, Wc, D, dl)
            for i in range(n):
                for k in range(n):
                    assert Q[i][k].contains(Qp[i, k]), (i, k, Q[i][k], Qp[i, k])
                    assert Qd[i][k].contains(Qp[i, k]), (i, k, Qd[i][k], Qp[i, k])
    finally:
        ctx.prec = old


def test_mean_value_q_expansion_is_exact_on_point_matrices():
    """With point (exact) Wc, D_i and offsets delta_i the expansion of
    :func:`mean_value_pq` is an identity: its balls contain ``P - W^T P W`` of ``W = Wc +
    sum delta_i D_i``, ``P = Pc + sum delta_i P_i`` with radii at rounding level (any
    dropped or mis-signed term of any order is seen; checked by hand)."""
    from flint import arb, arb_mat, ctx

    from synth.deploy.robust_sampled import mean_value_pq

    old = ctx.prec
    ctx.prec = 256
    try:
        rng = np.random.default_rng(11)
        n, k = 5, 3
        mats = lambda: rng.standard_normal((n, n))          # noqa: E731
        Wc, D = arb_mat(mats().tolist()), [arb_mat(mats().tolist()) for _ in range(k)]
        Pc = mats()
        Pis = [mats() for _ in range(k)]
        Pc, Pis = Pc + Pc.T, [X + X.T for X in Pis]
        delta = [arb(float(x)) for x in rng.uniform(-0.5, 0.5, k)]
        P, Q = mean_value_pq(Pc, Pis, Wc, D, delta)
        W, Pp = Wc, arb_mat(Pc.tolist())
        for d, Di, Pi in zip(delta, D, Pis):
            W, Pp = W + Di * d, Pp + arb_mat(Pi.tolist()) * d
        Qp = Pp - W.transpose() * (Pp * W)
        for i in range(n):
            for c in range(n):
                assert Q[i][c].contains(Qp[i, c]) and P[i][c].contains(Pp[i, c])
                assert float(Q[i][c].rad()) < 1e-60 and abs(float((Q[i][c] - Qp[i, c]).mid())) < 1e-60
    finally:
        ctx.prec = old


def test_mean_value_stability_closes_a_box_the_ball_test_does_not():
    """On the wide box the load-free and load-fixed loops are proved stable by the
    mean-value test, where the ball test of W (fixed P) is undecided; every random plant of
    the box is numerically stable (largest pole modulus < 1)."""
    from flint import ctx

    from synth.deploy.robust_sampled import (_lyapunov_robust, _mean_value_stable,
                                             _plant_balls, _loop_w, _stable_box)
    from synth.deploy.sampled_exact import balanced, numeric_pole_modulus

    box, loop, ctrl, _ = _mv_setup(True)
    for free in (False, True):
        assert _stable_box(SOFT, box, FS, 1, free) is True
        old = ctx.prec
        ctx.prec = 256
        try:
            assert _mean_value_stable(loop, box, free, ctrl)
            W, Wm = balanced(_loop_w(loop, _plant_balls(box, free), ctrl))
            assert _lyapunov_robust(W, Wm) is None
        finally:
            ctx.prec = old
    for p in _mv_plants(box, 8, 9):
        assert numeric_pole_modulus(_plant_loop(SOFT, p, FS, 1, "load")) < 1.0


def test_split_follows_the_weights_else_the_widest_log_width():
    """The search's choice only: the heaviest splittable parameter, else the widest."""
    from synth.deploy.robust_sampled import _split, stability_weights

    box = _set(K=1e-2, J_l=0.3).box
    a, b = _split(box, LOOP_PARAMS + LOAD_PARAMS)
    assert a["J_l"][1] == b["J_l"][0] and a["K"] == box["K"]
    a, b = _split(box, LOOP_PARAMS + LOAD_PARAMS, {"K": 2.0, "J_l": 1.0, "B_l": 9.0})
    assert a["K"][1] == b["K"][0] and a["J_l"] == box["J_l"]
    w = stability_weights(SOFT, box, FS, 1, True)
    assert set(w) == {"K", "J_l"} and all(v > 0 for v in w.values())
    assert stability_weights(SOFT, box, FS, 0, True) == {}


# ------------------------------------------ mean-value form of the port condition's inputs
@pytest.mark.parametrize("lo,hi", [(0.0, 2e-3), (0.3, 0.32)])
def test_mean_value_taylor_models_contain_every_plant_of_the_box(lo, hi):
    """The Taylor models of :func:`mean_value_terms` (centre plant plus the jets'
    derivative parts times the offsets) on a theta box contain the 3x3 test's inputs of
    random point plants of a wide parameter box at random phases of the theta box, each
    computed by the per-plant path (``_primitives`` at a point).  Near phi = 0 (the
    near-0 form of Im X/phi) and away from it.  A dropped derivative of Phi/Gamma or a
    wrong sign in the jets' quotient rule breaks it (checked by hand); the narrow box is
    the sharper check of the derivative parts (their error is of first order in the
    width, the models' radii of second)."""
    for rel in ({"K": 3e-3, "B_m": 1e-2, "J_m": 1e-3}, {"K": 1e-4, "B_m": 1e-4, "N": 1e-4}):
        _check_mean_value_terms(_set(**rel).box, lo, hi)


def _check_mean_value_terms(box, lo, hi):
    from flint import acb, arb, ctx

    from synth.deploy.robust_sampled import mean_value_terms
    from synth.deploy.sampled_exact import PROOF_PREC, _taylor_enclose

    terms = mean_value_terms(SOFT, box, FS, 1, "load", 100.0)
    old, old_cap = ctx.prec, ctx.cap
    ctx.prec, ctx.cap = PROOF_PREC, 9
    try:
        x0 = 0.5 * (lo + hi)
        r = math.nextafter(0.5 * (hi - lo), math.inf)
        mu = arb(0.5)
        point, boxed = terms(None, x0, arb(x0, r), 7, mu, 4, lo == 0.0)
        rng = np.random.default_rng(13)
        for _ in range(6):
            p = replace(NOM, **{n: rng.uniform(*box[n]) for n in LOOP_PARAMS})
            phi = float(rng.uniform(max(lo, 1e-4), hi))
            pt = _plant_loop(SOFT, p, FS, 1, "load").as_arb()
            vals = _primitives(pt, acb(arb(phi)), _ArbOps(), mu, 4)
            for k, (sp, sb, v) in enumerate(zip(point, boxed, vals)):
                e = (_taylor_enclose(sp, sb, acb(arb(phi) - x0)) if hasattr(sp, "coeffs")
                     else acb(sb))
                if k in (3, 4, 5, 6, 11):             # real quantities
                    assert e.real.contains(acb(v).real), (k, e, v)
                else:
                    assert e.contains(acb(v)), (k, e, v)
    finally:
        ctx.prec, ctx.cap = old, old_cap
