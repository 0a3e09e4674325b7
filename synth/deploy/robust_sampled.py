"""Robust sampled-data certificate: one deployed controller, the sampled-data loop passive
and stable for every plant of a box and every delay of a range.

The per-plant certificate (:mod:`synth.deploy.sampled_exact`) decides the lifted operator
``Herm M(theta) + shift >= required`` on theta boxes in python-flint ball arithmetic, and
the stability of the sampled loop (load fixed and free) by a Lyapunov inertia test in ball
arithmetic.  This module runs *the same* computations with the plant parameters given as
arb **balls** that cover a parameter sub-box instead of exact points.

Method (docs/robust.md, "The sampled-data loop over the set").

* **What runs.**  The controller is the deployed one: the Tustin sections of the design
  (:func:`synth.deploy.discrete.discretize` of ``design``, its own nominal model ``Jh_m,
  Bh_m`` and its own ``K, N`` in ``Pt^-1`` and the gain scale), fixed numbers.  Only the
  *plant* of the loop varies: ``J_m, B_m, K, N`` (motor, spring, gearing) and, in the
  load-free stability loop, ``J_l, B_l``.  A loop of :class:`~synth.deploy.sampled_exact._Loop`
  keeps the deployed ``blocks`` (controller) and gets the plant of the set
  (:func:`_plant_loop`).
* **Why balls prove a whole sub-box.**  Every arb/acb operation returns a ball that contains
  the exact result for *every* choice of the inputs within their balls (arb's containment
  contract).  With ``J_m, B_m, K, N`` balls covering a sub-box, each enclosure of the proof
  -- the ZOH ``Phi, Gamma`` (``arb_mat.exp`` of a ball matrix), the Taylor models in theta
  (series coefficients at the centre and with the whole box as centre: the Lagrange
  remainder of every plant of the sub-box lies in the latter), the alias-tail bounds
  (``_tails``: ``beta``, ``kappa``, ``Dd``, ``eps`` are ball expressions, not monotone
  end-point substitutions), ``r_n - mu`` (a series division whose constant ball contains 0
  raises and the box fails; a point ball that is not provably positive fails the Sylvester
  test), and the Sylvester minors -- contains the value of every plant of the sub-box, so
  a theta box that passes passes for all of them at once.  Correlations between the balls
  are lost, which costs tightness, never soundness.
* **Mean-value form of the port condition** (:func:`mean_value_terms`, run when the plain
  ball proof of a sub-box fails).  Every input q of the 3x3 test is
  ``q(theta, c) + sum_i (p_i - c_i) g_i(theta)`` (c the centre, g_i the average of
  ``dq/dp_i`` along the coordinate path): the centre plant's Taylor models plus those of
  the derivative parts of the same series evaluated on parameter jets (:class:`Jet`, the
  sub-box as balls, Phi and Gamma with their Frechet derivative), so the dependency of
  ``h00 = r_0 + Re(a_0 c_0)`` near theta = 0 is seen through a derivative times the width
  rather than through the balls.
* **B_l and J_l at the load port.**  The lifted operator is ``M(theta) + B_l I`` with ``M``
  built from ``P11, P12, P21`` (load velocity imposed) and the controller: neither contains
  ``J_l`` or ``B_l`` (the ``J_l s`` term is skew, docs/sampled-data.md).  Hence
  ``inf spec(Herm M + B_l I) = inf spec(Herm M) + B_l`` is increasing in ``B_l`` and
  ``B_l = lo`` is the worst case of the port condition, for every ``J_l``; the proof uses
  ``shift = B_l lo`` (an exact float).  ``J_l`` and ``B_l`` do enter the load-free loop
  (the load's own dynamics ``J_l x_l'' = -B_l x_l' - tau_s``), so the load-free stability
  test takes them as balls too.
* **Stability over a sub-box.**  The one-sample map ``W`` of (plant, controller, delay
  line) is an arb matrix built from the plant balls (the held exponential of the ball
  matrix ``[[A, b], [0, 0]] h``); the controller's float state space is enclosed as in the
  per-plant test.  First the *mean-value test* (:func:`_mean_value_stable`): W over the box
  as ``Wc + sum_i (p_i - c_i) D_i`` (``Wc`` the centre's W, ``D_i`` encloses ``dW/dp_i`` over
  the box: the plant matrices' derivatives from first-order jets, the exponential's from
  its Frechet derivative, Van Loan's block exponential), a parameter-dependent Lyapunov
  matrix ``P(p) = Pc + sum_i (p_i - c_i) P_i`` whose first-order terms cancel those of W,
  and ``Q(p) = P(p) - W(p)^T P(p) W(p)`` enclosed by its exact expansion in powers of
  ``p - c`` (:func:`mean_value_pq`); ``Q`` provably positive definite over the box and
  ``Pc`` too: no W(p) has an eigenvalue on the unit circle, W(c) is stable, so every W(p)
  is (continuity over the connected box).  A fixed P cannot do this on wide boxes: the
  true ``P - W(p)^T P W(p)`` of the centre's P turns indefinite at about K +-1e-3.  Else
  the ball test: ``P`` solves the float Lyapunov equation of the midpoint matrix; if
  ``Q = P - W^T P W`` is provably positive definite for the ball ``W`` and ``P`` is
  provably positive definite, then every point matrix of the ball is Schur stable (the
  inertia theorem applies to each of them with the same ``P``).
* **Branch and bound over parameter sub-boxes.**  Start from the whole box; a sub-box is
  proven when both stability tests and the theta proof (at most ``theta_boxes`` theta
  boxes) pass; otherwise it is split in half (geometric midpoint) along the parameter of
  widest relative (log) width among those that can matter (``J_m, B_m, K, N`` for the port
  condition and the load-fixed loop; all six for the load-free loop).  At each failure the
  sub-box's centre gets the numeric margin (floats); a point plant
  whose numeric margin is below the requirement (or numerically unstable) gets the exact
  per-plant certificate (:func:`point_certificate`, the same decision procedure as
  :func:`synth.deploy.sampled_exact.sampled_certificate`, with the deployed controller):
  a proved *not passive* ends the search with that plant.  Budget: ``max_boxes`` sub-boxes
  and ``time_limit`` seconds; when spent the verdict is *not proven*, never passive.
* **Delays.**  A delay range ``[lo, hi]`` is proved delay by delay (every integer).
* **The worst plant.**  Before the proof, the vertices of the box (``B_l = lo``), its
  centre, the nominal plant and ``random_plants`` random plants of the box get the numeric
  margin; the lowest is the reported worst plant (with its frequency and numeric margin),
  and it is tried first by the exact per-plant certificate when it looks not passive.

What is *not* covered: the controller's own model ``Jh_m, Bh_m, Kh, Nh`` as an interval.  The
controller that runs holds one model (the design's); over an interval of nominal models
the sampled proof covers only the deployed one, and the certificate says so
(``covers_model_interval`` False, and ``covered``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import itertools
import math
import time

import numpy as np

from ..display import fmt
from ..model.core import Design, Plant
from ..spec.problem import MODEL_OF, PlantSet, set_coordinates
from ..units import units_of

#: plant parameters of the sampled loop (the controller's Jh_m, Bh_m are the deployed ones)
LOOP_PARAMS = ("J_m", "B_m", "K", "N")
#: and the load, which enters the load-free stability loop only
LOAD_PARAMS = ("J_l", "B_l")
#: the controller's own model (fixed in what runs; an interval is covered in continuous time)
MODEL_PARAMS = tuple(MODEL_OF.values())
#: parameter sub-boxes at most, over all delays
MAX_BOXES = 256
#: theta boxes at most per sub-box proof (the per-plant proof uses 600-1300 on the paper plant)
THETA_BOXES = 4000
#: random plants of the numeric worst-plant search
RANDOM_PLANTS = 24
#: seconds
TIME_LIMIT = 120.0


@dataclass(frozen=True)
class RobustSampledCertificate:
    """The sampled-data loop of one deployed design over a plant set (see the module
    docstring).

    ``verdict`` is ``"passive"`` only when every parameter sub-box and every delay of the
    range was proved (ball arithmetic: port condition at ``required_margin``, the loop with
    the load fixed and free stable); ``"not passive"`` when a plant of the set
    (``worst_plant``, at ``worst_delay``) is proved not passive by the exact per-plant
    certificate; ``"not proven"`` otherwise (budget or time spent).

    ``margin_lower_bound`` is ``required_margin`` when passive (the proof is at that
    margin), else None.  ``worst_margin`` and ``worst_omega`` are the numeric
    (floating-point) margin of the worst plant met and its frequency: the margin of a real
    plant of the set, hence an estimate of an upper bound of the minimum over the set (not
    a proof)."""

    port: str
    verdict: str                    # "passive" | "not passive" | "not proven"
    required_margin: float
    sample_rate_hz: float
    delays: tuple                   # every delay [samples] proved (or tried)
    margin_lower_bound: float | None
    worst_margin: float             # numeric, of worst_plant at worst_delay
    worst_omega: float              # [rad/s]
    worst_plant: dict
    worst_delay: int
    boxes: int                      # parameter sub-boxes examined (all delays)
    theta_boxes: int                # theta boxes of their proofs
    seconds: float
    covered: str                    # what the proof covers, in words
    covers_model_interval: bool     # the DOB's nominal-model interval too (else: deployed one)
    reason: str = ""
    plant_set: dict = field(default_factory=dict)
    kind: str = field(default="linear", compare=False)

    @property
    def passive(self) -> bool:
        return self.verdict == "passive"

    def __repr__(self) -> str:
        return (f"RobustSampledCertificate({self.port} port at {self.sample_rate_hz:g} Hz, "
                f"delays {list(self.delays)}: {self.verdict}; worst numeric margin "
                f"{fmt(self.worst_margin)} {units_of(self.kind).damping} at w = "
                f"{fmt(self.worst_omega)} rad/s; {self.boxes} boxes, {self.seconds:.1f} s)")

    def text(self) -> str:
        """The ``sampled=`` line of the robust certificate."""
        d = (f"{self.delays[0]}" if len(self.delays) == 1
             else f"{self.delays[0]}..{self.delays[-1]}")
        head = f"sampled-data loop at {self.sample_rate_hz:g} Hz, delay {d} sample(s): "
        if self.passive:
            return (head + f"PASSIVE (proved, margin >= {self.required_margin:g}) over "
                    + self.covered)
        return head + f"{self.verdict.upper()}: {self.reason}"

    def to_dict(self) -> dict:
        return {"port": self.port, "verdict": self.verdict,
                "required_margin": self.required_margin, "sample_rate_hz": self.sample_rate_hz,
                "delays": list(self.delays), "margin_lower_bound": self.margin_lower_bound,
                "worst_margin": _num(self.worst_margin), "worst_omega": _num(self.worst_omega),
                "worst_plant": dict(self.worst_plant), "worst_delay": self.worst_delay,
                "boxes": self.boxes, "theta_boxes": self.theta_boxes,
                "seconds": self.seconds, "covered": self.covered,
                "covers_model_interval": self.covers_model_interval, "reason": self.reason,
                "plant_set": dict(self.plant_set)}


def _num(x):
    return None if x is None or not math.isfinite(x) else float(x)


# --- loops with the deployed controller and another plant ------------------------------
def _plant_loop(design: Design, plant: Plant, fs: float, d: int, port: str):
    """The sampled loop of the deployed controller (``design``'s sections) closed around
    ``plant`` (floats): a :class:`Loop` whose ``blocks`` are the design's and whose plant
    numbers, ZOH matrices and ``design.plant`` (read by the stability matrices) are
    ``plant``'s."""
    from .discrete import zoh_plant
    from .sampled_exact import Loop

    loop = Loop(design, fs, d, port)
    loop.design = replace(design, plant=plant)
    Phi, Gam = zoh_plant(plant, fs)
    loop.Phi = tuple(tuple(float(x) for x in row) for row in Phi)
    loop.Gam = tuple(float(x) for x in Gam)
    loop.J_m, loop.B_m, loop.K, loop.N = (float(getattr(plant, n)) for n in LOOP_PARAMS)
    loop.shift = float(plant.B_l) if port == "load" else 0.0
    loop._constants()
    return loop


def _ball(lo: float, hi: float):
    """An arb ball containing [lo, hi] (exact when lo == hi)."""
    from flint import arb

    return arb(lo) if lo == hi else arb(lo).union(arb(hi))


def _box_loop(design: Design, box: dict, fs: float, d: int, port: str, shift: float):
    """A loop whose plant numbers are balls covering ``box`` (for the theta proof; only
    :meth:`Loop.as_arb` is used, which recomputes the ZOH from the balls)."""
    centre = replace(design.plant, **{n: math.sqrt(lo * hi) for n, (lo, hi) in box.items()})
    loop = _plant_loop(design, centre, fs, d, port)
    loop.J_m, loop.B_m, loop.K, loop.N = (_ball(*box[n]) for n in LOOP_PARAMS)
    loop.shift = shift
    return loop


def _stable_box(design: Design, box: dict, fs: float, d: int, free: bool):
    """True if the sampled loop is proved stable for every plant of ``box`` (load fixed or
    free), else None (undecided) or False (proved unstable: only for a point box).  First
    the mean-value test (:func:`_mean_value_stable`), then the ball test of W."""
    from flint import ctx

    from .sampled_exact import balanced

    loop = _plant_loop(design, design.plant, fs, d, "load")
    old = ctx.prec
    ctx.prec = 256
    try:
        ctrl = _controller_ss(loop)
        if _mean_value_stable(loop, box, free, ctrl):
            return True
        W, _ = balanced(_loop_w(loop, _plant_balls(box, free), ctrl))
        n = W.nrows()
        Wm = np.array([[float(W[i, k].mid()) for k in range(n)] for i in range(n)])
        return _lyapunov_robust(W, Wm)
    finally:
        ctx.prec = old


def _controller_ss(loop):
    """(Ac, Bc, Cc row, Dc row): the float state space of the deployed controller."""
    from .runtime import Controller

    b = loop.blocks
    Ac, Bc, Cc, Dc = Controller(b.architecture, b.sections, b.K_imp, b.B_imp,
                                b.sample_rate_hz, loop.d).state_space()
    return Ac, Bc, Cc[0], Dc[0]


def _loop_w(loop, plant, ctrl, E=None):
    """The one-sample map W (arb_mat, not balanced) of the loop with the plant matrices
    ``plant = (A, b_u, Cy)`` (:func:`synth.deploy.sampled_exact.plant_arb_values`): the held
    exponential of ``[[A, b], [0, 0]] h`` (or the given ``E``) closed by
    :func:`synth.deploy.sampled_exact.closed_loop_arb`, the per-plant test's matrix."""
    from .sampled_exact import closed_loop_arb, held_exponential_arb

    Aa, Ba, Cya = plant
    G1 = None
    if E is None:
        E, G1 = held_exponential_arb(loop, Aa, Ba)
    return closed_loop_arb(loop, E, G1, Cya, ctrl)


def _jet(x, k: int):
    """Coefficient k (0 or 1) of a first-order jet (arb_series), or of a constant."""
    from flint import arb, arb_series

    if isinstance(x, arb_series):
        return x[k]
    return arb(x) if k == 0 else arb(0)


def _derivative_w(loop, args: list, i: int, free: bool, ctrl, W0):
    """An enclosure of ``dW/dp_i`` for every plant of the box: ``args`` the six parameter
    balls (``LOOP_PARAMS + LOAD_PARAMS``), i the index of p_i.  The plant matrices' partial
    derivatives are the first-order coefficients of
    :func:`synth.deploy.sampled_exact.plant_arb_values` evaluated on jets (arb_series
    ``[p_i, 1]``, ball coefficients), the exponential's is its Frechet derivative, the
    upper right block of ``exp([[M h, M_i h], [0, M h]])`` (Van Loan), and W is affine in
    (E, Cy) for a delay of at least one sample: ``dW = W(dE, dCy) - W(0, 0)`` (``W0``)."""
    from flint import arb, arb_series

    from .sampled_exact import plant_arb_values

    jets = [arb_series([v, 1], prec=2) if k == i else v for k, v in enumerate(args)]
    Aa, Ba, Cya = plant_arb_values(*jets, free=free)
    _, dE = held_exponential_jet(Aa, Ba, 1 / arb(loop.fs))
    dC = [[_jet(x, 1) for x in row] for row in Cya]
    return _loop_w(loop, (None, None, dC), ctrl, E=dE) - W0


def held_exponential_jet(Aa, Ba, hh):
    """``(E, dE)``: ``E = exp([[A, b], [0, 0]] h)`` and its derivative in one parameter,
    from jets (first-order arb_series, or constants) of the entries of A and b: the Frechet
    derivative of the exponential in the direction of the derivative matrix, the upper
    right block of ``exp([[M h, M' h], [0, M h]])`` (Van Loan).  Ball entries: both enclose
    the value for every plant of the balls."""
    from flint import arb_mat

    n = len(Aa)
    m = n + 1
    X = arb_mat(2 * m, 2 * m)
    for r in range(n):
        for c in range(m):
            x = Aa[r][c] if c < n else Ba[r]
            X[r, c] = X[m + r, m + c] = _jet(x, 0) * hh
            X[r, m + c] = _jet(x, 1) * hh
    X2 = X.exp()
    E, dE = arb_mat(m, m), arb_mat(m, m)
    for r in range(m):
        for c in range(m):
            E[r, c], dE[r, c] = X2[r, c], X2[r, m + c]
    return E, dE


def mean_value_w(loop, box: dict, free: bool, ctrl):
    """The mean-value form of the one-sample map over ``box``: ``(Wc, D, delta, names)``
    with ``Wc`` the ball of W at the centre plant c (the balls' midpoints), ``D[i]`` an
    enclosure of ``dW/dp_i`` over the whole box (:func:`_derivative_w`) and ``delta[i]``
    a ball containing ``p_i - c_i`` for every plant of the box, for the parameters
    ``names`` that vary (those of the loop, and the load's when ``free``).  Mean-value
    theorem along the coordinates: ``W(p) in Wc + sum_i delta_i D_i`` for every p of the
    box (entrywise, each with its own point of the box).  Needs a delay >= 1."""
    from flint import arb, arb_mat

    from .sampled_exact import plant_arb_values

    params = LOOP_PARAMS + LOAD_PARAMS
    balls = [_ball(*box[n]) for n in params]
    centre = [arb(b.mid()) for b in balls]
    plant_c = plant_arb_values(*centre, free=free)
    Wc = _loop_w(loop, plant_c, ctrl)
    live = [k for k, n in enumerate(params) if box[n][0] < box[n][1]
            and (free or n in LOOP_PARAMS)]
    m = len(plant_c[0]) + 1
    W0 = _loop_w(loop, (None, None, [[arb(0)] * (m - 1)] * 4), ctrl, E=arb_mat(m, m))
    D = [_derivative_w(loop, balls, k, free, ctrl, W0) for k in live]
    delta = [balls[k] - centre[k] for k in live]
    return Wc, D, delta, [params[k] for k in live]


def _mean_value_stable(loop, box: dict, free: bool, ctrl) -> bool:
    """True if every plant of ``box`` has a Schur stable loop, proved with a
    parameter-dependent Lyapunov matrix ``P(p) = Pc + sum_i (p_i - c_i) P_i``: Pc from
    :func:`_robust_p` at the centre c, P_i the float solution of the derivative of the
    Lyapunov equation, ``P_i - Wc^T P_i Wc = D_i^T Pc Wc + Wc^T Pc D_i``, so that the
    first-order term of ``Q(p) = P(p) - W(p)^T P(p) W(p)`` nearly cancels.  ``Q(p)`` is
    enclosed for every plant of the box by :func:`mean_value_pq` from the mean-value form
    of W (:func:`mean_value_w`).  If that enclosure and Pc are provably positive definite:

    * no W(p) of the box has an eigenvalue on the unit circle (``W x = lambda x``,
      ``|lambda| = 1`` would give ``x^* Q(p) x = 0``);
    * the centre's W(c) is Schur stable (inertia theorem: ``Q(c) > 0`` is in the enclosure,
      ``Pc > 0``);
    * the eigenvalues of W(p) move continuously over the connected box without crossing
      the circle, so every W(p) is Schur stable (P(p) itself need not be proved definite).

    False when undecided (or not applicable: no parameter varies, or no delay)."""
    from flint import arb

    from .sampled_exact import arb_pd

    parts = _mean_value_parts(loop, box, free, ctrl)
    if parts is None:
        return False
    Pc, Pis, Wc, D, delta, _ = parts
    _, Q = mean_value_pq(Pc, Pis, Wc, D, delta)
    return arb_pd(Q) and arb_pd([[arb(float(x)) for x in row] for row in Pc])


def _mean_value_parts(loop, box: dict, free: bool, ctrl):
    """``(Pc, [P_i], Wc, [D_i], [delta_i], names)`` of :func:`_mean_value_stable`, W and D_i
    in the centre's balanced coordinates (an exact power-of-two similarity), or None
    (no delay, nothing varies, or a float Lyapunov solve failed)."""
    from scipy.linalg import solve_discrete_lyapunov

    from .sampled_exact import apply_scaling, balance_scaling

    if loop.d < 1 or not any(box[n][0] < box[n][1] for n in
                             LOOP_PARAMS + (LOAD_PARAMS if free else ())):
        return None
    Wc, D, delta, names = mean_value_w(loop, box, free, ctrl)
    sc = balance_scaling(_mid(Wc))
    Wc = apply_scaling(Wc, sc)
    D = [apply_scaling(Di, sc) for Di in D]
    Wm = _mid(Wc)
    Pc = _robust_p(Wm)
    if Pc is None:
        return None
    Pis = []
    for Di in D:
        Dm = _mid(Di)
        S = Dm.T @ Pc @ Wm + Wm.T @ Pc @ Dm
        try:
            Pi = solve_discrete_lyapunov(Wm.T, 0.5 * (S + S.T))
        except (ValueError, np.linalg.LinAlgError):
            return None
        Pis.append(0.5 * (Pi + Pi.T))
    if not all(np.all(np.isfinite(Pi)) for Pi in Pis):
        return None
    return Pc, Pis, Wc, D, delta, names


def _mid(W) -> np.ndarray:
    n = W.nrows()
    return np.array([[float(W[i, k].mid()) for k in range(W.ncols())] for i in range(n)])


def mean_value_pq(Pc: np.ndarray, Pis: list, Wc, D: list, delta: list,
                  sizes: list | None = None):
    """Enclosures (nested lists of arb) of ``P = Pc + Pi`` and ``Q = P - W^T P W`` for
    every ``W = Wc + Delta``, ``Delta = sum_i delta_i D_i``, ``Pi = sum_i delta_i P_i``
    (floats Pc, P_i exact; Wc, D_i, delta_i balls), from the exact expansion in powers of
    the delta_i::

        Q = (Pc - Wc^T Pc Wc) + sum_i delta_i L_i - sum_ij delta_i delta_j M_ij
            - Delta^T Pi Delta,
        L_i = P_i - Wc^T P_i Wc - D_i^T Pc Wc - Wc^T Pc D_i,
        M_ij = D_i^T Pc D_j + D_i^T P_j Wc + Wc^T P_j D_i.

    The coefficient matrices are formed first and then scaled by the (scalar) products of
    the delta balls (``delta_i^2 in [0, r_i^2]``), so the cancellations within L_i and
    M_ij are kept; only the third-order term is a plain ball product.  ``sizes`` (a list),
    if given, receives per parameter the Frobenius norm of the upper bounds of
    ``|delta_i L_i| + |delta_i^2 M_ii|`` (for the search's choice of split)."""
    from flint import arb_mat

    def mat(F):
        return arb_mat([[float(x) for x in row] for row in F])

    P0 = mat(Pc)
    Pm = [mat(Pf) for Pf in Pis]
    WcT = Wc.transpose()
    PcWc = P0 * Wc
    Q = P0 - WcT * PcWc
    n, k = Wc.nrows(), len(D)
    Delta, Pi = arb_mat(n, n), arb_mat(n, n)
    lin = []
    for dl, Di, Pi_i in zip(delta, D, Pm):
        lin.append((Pi_i - WcT * (Pi_i * Wc) - Di.transpose() * PcWc - WcT * (P0 * Di)) * dl)
        Q = Q + lin[-1]
        Delta = Delta + Di * dl
        Pi = Pi + Pi_i * dl

    def m(i, j):
        DiT = D[i].transpose()
        return DiT * (P0 * D[j]) + DiT * (Pm[j] * Wc) + WcT * (Pm[j] * D[i])

    for i in range(k):
        sq = m(i, i) * _square(delta[i])
        Q = Q - sq
        if sizes is not None:
            sizes.append(math.sqrt(sum(
                (float(abs(lin[i][r, c]).upper()) + float(abs(sq[r, c]).upper())) ** 2
                for r in range(n) for c in range(n))))
        for j in range(i + 1, k):
            Q = Q - (m(i, j) + m(j, i)) * (delta[i] * delta[j])
    Q = Q - Delta.transpose() * (Pi * Delta)
    P = P0 + Pi
    return ([[P[i, c] for c in range(n)] for i in range(n)],
            [[Q[i, c] for c in range(n)] for i in range(n)])


def _square(x):
    """A ball containing ``[0, max x^2]`` for the ball x (arb's ``x**2`` of a ball that
    contains 0 is not finite; ``x * x`` would be symmetric about 0); ``x * x`` for a point."""
    from flint import arb

    if x.rad() == 0:
        return x * x
    u = (x * x).upper()
    return arb(u / 2, u / 2)


def _robust_p(Wm: np.ndarray):
    """A Lyapunov matrix P (floats) for the float matrix Wm chosen to tolerate the widest
    perturbation: ``P = S^-T Pt S^-1`` with ``S = Z D`` (Z the real Schur vectors of Wm, D =
    diag(delta^i) shrinking the strictly upper part) and Pt the Lyapunov solution of
    ``S^-1 Wm S`` (right-hand side I); the delta maximising ``lambda_min(Q) / ||P||`` at Wm
    (Q = P - Wm^T P Wm).  Any symmetric P serves the inertia test, which is then checked in
    ball arithmetic: the choice affects only whether it closes."""
    from scipy.linalg import schur, solve_discrete_lyapunov

    n = Wm.shape[0]
    T, Z = schur(Wm, output="real")
    best, bestP = -math.inf, None
    for delta in (1.0, 0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3):
        dg = delta ** np.arange(n)
        Wt = (T * dg) / dg[:, None]                  # D^-1 T D
        try:
            Pt = solve_discrete_lyapunov(Wt.T, np.eye(n))
            Si = (Z / dg).T              # S^-1 = D^-1 Z^T for S = Z D (Z orthogonal)
            P = Si.T @ Pt @ Si
        except (ValueError, np.linalg.LinAlgError):
            continue
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)):
            continue
        Q = P - Wm.T @ P @ Wm
        score = np.linalg.eigvalsh(0.5 * (Q + Q.T))[0] / np.linalg.norm(P, 2)
        if score > best:
            best, bestP = score, P
    return bestP


def _lyapunov_robust(W, Wm) -> bool | None:
    """The discrete Lyapunov inertia test of the ball matrix W with P from
    :func:`_robust_p` (else the plain one of
    :func:`synth.deploy.sampled_exact._lyapunov_stability`): True if ``Q = P - W^T P W``
    and P are provably positive definite (then every matrix of the ball is Schur stable:
    the inertia theorem for each, with the same P), else the plain test's answer."""
    from .sampled_exact import arb_pd, lyapunov_pq, lyapunov_stability

    Pf = _robust_p(Wm)
    if Pf is not None:
        P, Q = lyapunov_pq(Pf, W)
        if arb_pd(Q) and arb_pd(P):
            return True
    return lyapunov_stability(W, Wm)


def _plant_balls(box: dict, free: bool):
    """(A, b_u, rows of (tau_s, w_m, theta_l, w_l)) of the plant with balls covering ``box``
    (:func:`synth.deploy.sampled_exact.plant_arb_values`, the matrices of the per-plant
    stability test)."""
    from .sampled_exact import plant_arb_values

    return plant_arb_values(*(_ball(*box[n]) for n in LOOP_PARAMS + LOAD_PARAMS), free=free)


# --- the port condition over a parameter box: mean-value form of the theta Taylor models ---
class Jet:
    """A first-order jet ``v + d e`` (``e^2 = 0``) in one real plant parameter: v the value
    and d the partial derivative, each an arb/acb ball or an acb_series in theta (a ball
    arithmetic evaluation on jets encloses both for every plant of the balls)."""

    __slots__ = ("v", "d")

    def __init__(self, v, d):
        self.v, self.d = v, d

    @staticmethod
    def of(x):
        return x if isinstance(x, Jet) else Jet(x, 0)

    def __add__(self, o):
        if not isinstance(o, Jet):                 # a constant: no derivative
            return Jet(self.v + o, self.d)
        return Jet(self.v + o.v, self.d + o.d)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.v, -self.d)

    def __sub__(self, o):
        return self + (-Jet.of(o))

    def __rsub__(self, o):
        return Jet.of(o) + (-self)

    def __mul__(self, o):
        if not isinstance(o, Jet):
            return Jet(self.v * o, self.d * o)
        return Jet(self.v * o.v, self.d * o.v + self.v * o.d)

    __rmul__ = __mul__

    def __truediv__(self, o):
        if not isinstance(o, Jet):
            return Jet(self.v / o, self.d / o)
        q = self.v / o.v
        return Jet(q, (self.d - q * o.d) / o.v)

    def __rtruediv__(self, o):
        return Jet.of(o) / self

    def __pow__(self, k: int):
        if k != 2:
            raise ValueError("Jet: only squares")
        return self * self


def _jet_ops():
    """:class:`synth.deploy.sampled_exact.SeriesOps` extended to jets: conj, real, imag and
    the coefficient shift act on value and derivative alike (the parameter is real); exp
    and sinc are only taken of theta (never of a jet)."""
    from .sampled_exact import SeriesOps

    class JetOps(SeriesOps):
        def _both(self, f, x, *a):
            if isinstance(x, Jet):
                return Jet(f(x.v, *a), f(x.d, *a) if not _zero(x.d) else 0)
            return f(x, *a)

        def conj(self, x):
            return self._both(SeriesOps.conj, x)

        def real(self, x):
            return self._both(SeriesOps.real, x)

        def imag(self, x):
            return self._both(SeriesOps.imag, x)

        def shifted(self, x, order):
            return self._both(SeriesOps.shifted, x, order)

    return JetOps()


def _zero(x) -> bool:
    return isinstance(x, int) and x == 0


def mean_value_terms(design: Design, box: dict, fs: float, d: int, port: str, shift: float):
    """The ``terms`` of :func:`synth.deploy.sampled_exact.prove_theta` for the parameter
    sub-box ``box``, or None when none of ``J_m, B_m, K, N`` varies.

    Mean-value form of every input q of the 3x3 test: ``q(theta, p) = q(theta, c) + sum_i
    (p_i - c_i) g_i(theta)`` with ``g_i = int_0^1 dq/dp_i(theta, c + s (p - c)_i) ds`` along
    the coordinates (c the centre of the balls).  The Taylor models in theta of
    ``q(., c)`` are those of the centre plant (:func:`synth.deploy.sampled_exact.
    series_terms` on the point loop); those of g_i have coefficients (and Lagrange
    remainder) inside the derivative parts of the same series evaluated on parameter jets
    (:class:`Jet`, the whole sub-box as balls: a ball contains the average over the path),
    so the sum of the two series, ``delta_i`` a ball of ``p_i - c_i``, is a Taylor model of
    q for every plant of the sub-box.  The alias tails stay ball expressions of the
    sub-box (``_tails`` on the box loop)."""
    from flint import arb, arb_series, ctx

    from .sampled_exact import PROOF_PREC, plant_arb_values, series_terms

    live = [n for n in LOOP_PARAMS if box[n][0] < box[n][1]]
    if not live:
        return None
    old = ctx.prec
    ctx.prec = PROOF_PREC
    try:
        mids = {n: float(_ball(*box[n]).mid()) for n in box}
        al_c = _box_loop(design, {n: (v, v) for n, v in mids.items()}, fs, d, port,
                         shift).as_arb()
        al_b = _box_loop(design, box, fs, d, port, shift).as_arb()
        balls = [_ball(*box[n]) for n in LOOP_PARAMS]
        jets = []
        for n in live:
            k = LOOP_PARAMS.index(n)
            jl = _jet_loop(al_b, balls, k, arb_series, plant_arb_values)
            jets.append((_ball(*box[n]) - arb(mids[n]), jl))
    finally:
        ctx.prec = old
    ops = _jet_ops()

    def terms(al, x0, tbox, order, mu, aliases, near0):
        out = [list(q) for q in series_terms(al_c, x0, tbox, order, mu, aliases, near0)]
        for dl, jl in jets:
            for o, q in zip(out, series_terms(jl, x0, tbox, order, mu, aliases, near0,
                                              ops=ops)):
                for k, x in enumerate(q):
                    if isinstance(x, Jet) and not _zero(x.d):
                        o[k] = o[k] + x.d * dl
        return out

    return terms


def _jet_loop(al_b, balls, k: int, arb_series, plant_arb_values):
    """A copy of the ball loop ``al_b`` whose plant numbers are jets in parameter k of
    ``J_m, B_m, K, N`` (value: the sub-box's ball) and whose ZOH ``Phi, Gamma`` carry their
    derivative (:func:`held_exponential_jet`)."""
    import copy

    from flint import arb

    jl = copy.copy(al_b)
    vals = [Jet(b, arb(1)) if i == k else b for i, b in enumerate(balls)]
    jl.J_m, jl.B_m, jl.K, jl.N = vals
    jl._constants()
    ser = [arb_series([b, 1], prec=2) if i == k else b for i, b in enumerate(balls)]
    Aa, Ba, _ = plant_arb_values(*ser, arb(0), arb(0), free=False)
    E, dE = held_exponential_jet(Aa, Ba, jl.h)
    jl.Phi = tuple(tuple(Jet(E[r, c], dE[r, c]) for c in range(2)) for r in range(2))
    jl.Gam = (Jet(E[0, 2], dE[0, 2]), Jet(E[1, 2], dE[1, 2]))
    return jl


# --- point plants: numeric margin and the exact per-plant certificate --------------------
def _numeric(design: Design, plant: Plant, fs: float, d: int, port: str):
    """(numeric margin, worst omega, numerically stable) of the deployed controller on
    ``plant`` (floats, not a proof)."""
    from .sampled_exact import loop_margin, numeric_pole_modulus

    loop = _plant_loop(design, plant, fs, d, port)
    m, w = loop_margin(loop)
    return float(m), float(w), numeric_pole_modulus(loop) < 1.0 - 1e-9


def point_certificate(design: Design, plant: Plant, sample_rate_hz: float, delay_samples: int,
                      port: str = "load", required_margin: float = 0.0, *, prove: bool = True,
                      max_boxes: int | None = None):
    """The exact per-plant sampled-data certificate of the deployed controller of ``design``
    on ``plant``: the decision procedure of
    :func:`synth.deploy.sampled_exact.sampled_certificate` (stability load fixed and free by
    the Lyapunov inertia test, disproof at the numeric worst frequency, ball-arithmetic
    proof), with the controller's sections from ``design`` (its nominal model, K and N) and
    the plant from ``plant``.  Where the controller does not depend on the parameters that
    differ, this is ``sampled_certificate(replace(design, plant=plant), ...)``.

    Returns
    -------
    (verdict, margin, worst_omega, reason) : tuple
        verdict ``passive`` | ``not passive`` | ``unknown`` (proved), margin numeric.
    """
    from .sampled_exact import PROOF_ALIASES, PROOF_MAX_BOXES, decide, loop_margin

    fs, d = float(sample_rate_hz), int(delay_samples)
    point = {n: (float(getattr(plant, n)),) * 2 for n in LOOP_PARAMS + LOAD_PARAMS}
    if design.gains.B_imp != 0:
        return "not passive", -math.inf, math.nan, "B_imp != 0: direct velocity sampling"
    loop = _plant_loop(design, plant, fs, d, port)
    margin, w = loop_margin(loop)
    st = [_stable_box(design, point, fs, d, free) for free in (False, True)]
    if False in st:
        return "not passive", float(margin), float(w), "sampled loop unstable (proved)"
    verdict, reasons, _ = decide(loop, margin, w, float(required_margin),
                                  prove and all(st), prove, PROOF_ALIASES,
                                  max_boxes or PROOF_MAX_BOXES)
    return verdict, float(margin), float(w), "; ".join(reasons)


class _Search:
    """The worst plant met (numeric) and the exact per-plant disproofs."""

    def __init__(self, design, pset, fs, port, req):
        self.design, self.pset, self.fs, self.port, self.req = design, pset, fs, port, req
        self.worst = (math.inf, math.nan, design.plant, None)    # margin, omega, plant, delay
        self.tried = set()

    def plant(self, values: dict) -> Plant:
        kw = {n: float(v) for n, v in values.items()}
        if self.port == "load":
            kw.setdefault("B_l", float(self.pset.box["B_l"][0]))
        return replace(self.design.plant, **kw)

    def look(self, p: Plant, d: int):
        """Numeric margin of p at delay d (-inf if numerically unstable); keeps the worst."""
        try:
            m, w, ok = _numeric(self.design, p, self.fs, d, self.port)
        except (ValueError, np.linalg.LinAlgError):
            m, w, ok = -math.inf, math.nan, False
        m = m if ok else -math.inf
        if m < self.worst[0]:
            self.worst = (m, w, p, d)
        return m

    def disproof(self):
        """The exact certificate of the worst plant when it looks not passive: the reason
        when it is proved not passive, else None (each plant once)."""
        m, _, p, d = self.worst
        key = (p, d)
        if not m < self.req or key in self.tried:
            return None
        self.tried.add(key)
        try:
            v, _, _, why = point_certificate(self.design, p, self.fs, d, self.port, self.req,
                                             prove=False)
        except (ValueError, np.linalg.LinAlgError):      # e.g. not discretisable: no proof
            return None
        return f"{why or 'unstable'}" if v == "not passive" else None


def _scan(search: _Search, pset: PlantSet, d: int, n_random: int, seed: int) -> None:
    """Numeric margins of the vertices (B_l = lo), the centre, the nominal plant and random
    plants of the box, at delay d."""
    unc = [n for n in LOOP_PARAMS if pset.box[n][0] < pset.box[n][1]]
    pts = [dict(zip(unc, v)) for v in itertools.product(*[pset.box[n] for n in unc])]
    pts.append({n: math.sqrt(pset.box[n][0] * pset.box[n][1]) for n in unc})
    rng = np.random.default_rng(seed)
    for _ in range(n_random):
        pts.append({n: math.exp(rng.uniform(*np.log(pset.box[n]))) for n in unc})
    search.look(search.design.plant, d)
    for v in pts:
        search.look(search.plant(v), d)


def _split(box: dict, names, weights: dict | None = None) -> tuple | None:
    """The two halves of ``box`` along the parameter of ``names`` of largest weight
    (``weights``, e.g. :func:`stability_weights`), else of widest relative (log) width, or
    None when none of them can be split."""
    cand = [((weights or {}).get(n, 0.0), math.log(box[n][1] / box[n][0]), n) for n in names
            if box[n][0] < box[n][1]]
    if not cand:
        return None
    *_, n = max(cand)
    lo, hi = box[n]
    m = math.sqrt(lo * hi)
    if not lo < m < hi:
        m = 0.5 * (lo + hi)
        if not lo < m < hi:
            return None
    return {**box, n: (lo, m)}, {**box, n: (m, hi)}


def stability_weights(design: Design, box: dict, fs: float, d: int, free: bool) -> dict:
    """How much each varying parameter widens the mean-value enclosure of Q over ``box``
    (the ``sizes`` of :func:`mean_value_pq`), for the split of a box whose stability test
    failed (a choice of the search, not part of any proof).  Empty when not applicable."""
    from flint import ctx

    loop = _plant_loop(design, design.plant, fs, d, "load")
    old = ctx.prec
    ctx.prec = 64
    try:
        parts = _mean_value_parts(loop, box, free, _controller_ss(loop))
        if parts is None:
            return {}
        sizes = []
        mean_value_pq(*parts[:5], sizes=sizes)
        return dict(zip(parts[5], sizes))
    finally:
        ctx.prec = old


class _Budget:
    def __init__(self, max_boxes: int, time_limit: float):
        self.t0 = time.perf_counter()
        self.max_boxes, self.time_limit = max_boxes, time_limit
        self.boxes = self.theta = 0

    def spent(self) -> str | None:
        if self.boxes >= self.max_boxes:
            return f"budget of {self.max_boxes} parameter boxes spent"
        if time.perf_counter() - self.t0 > self.time_limit:
            return f"time limit {self.time_limit:g} s spent"
        return None


def _prove_delay(search: _Search, box0: dict, d: int, budget: _Budget, theta_boxes: int):
    """Branch and bound over parameter sub-boxes at delay d, in two parts: the port
    condition and the load-fixed loop over ``J_m, B_m, K, N`` (``shift = B_l lo`` of the
    set: the port condition is increasing in B_l and J_l does not enter it), then the
    load-free loop over all six.  Returns (verdict, reason): ``passive`` (every sub-box
    proved), ``not passive`` (a plant proved not passive) or ``not proven``."""
    port_box = {n: (box0[n] if n in LOOP_PARAMS else (box0[n][0],) * 2)
                for n in LOOP_PARAMS + LOAD_PARAMS}
    for part, box, names in (("port", port_box, LOOP_PARAMS),
                             ("free", box0, LOOP_PARAMS + LOAD_PARAMS)):
        verdict, reason = _bnb(search, box, names, d, budget, theta_boxes, part)
        if verdict != "passive":
            return verdict, reason
    return "passive", ""


def _bnb(search: _Search, box0: dict, names, d: int, budget: _Budget, theta_boxes: int,
         part: str):
    """One part of :func:`_prove_delay`: ``port`` (load-fixed stability, then the theta
    proof at ``shift = B_l lo``) or ``free`` (load-free stability) on every sub-box."""
    design, fs, port, req = search.design, search.fs, search.port, search.req
    shift = float(box0["B_l"][0])
    stack = [box0]
    while stack:
        why = budget.spent()
        if why:
            return "not proven", (f"{why} at delay {d} ({len(stack)} sub-box(es) of the "
                                  f"{'port condition' if part == 'port' else 'load-free loop'}"
                                  " open)")
        box = stack.pop()
        budget.boxes += 1
        weights = None
        if part == "free":
            ok, what = (_stable_box(design, box, fs, d, free=True),
                        "loop (load free) stability not proved")
            weights = ok or stability_weights(design, box, fs, d, True)
        elif not _stable_box(design, box, fs, d, free=False):
            ok, what = False, "loop (load fixed) stability not proved"
            weights = stability_weights(design, box, fs, d, False)
        else:
            ok, used = _port_proof(design, box, fs, d, port, shift, req, theta_boxes)
            budget.theta += used
            what = f"port condition not proved in {used} theta boxes"
        if ok:
            continue
        centre = {n: math.sqrt(lo * hi) for n, (lo, hi) in box.items()}
        search.look(search.plant(centre), d)
        cex = search.disproof()
        if cex is not None:
            return "not passive", f"a plant of the set is not passive at delay {d}: {cex}"
        halves = _split(box, names, weights)
        if halves is None:
            return "not proven", f"{what} on a sub-box that cannot be split (delay {d})"
        stack.extend(halves[::-1])
    return "passive", ""


def _port_proof(design, box, fs, d, port, shift, req, theta_boxes):
    """(proved, theta boxes used): the theta proof of the port condition on the parameter
    sub-box, first with the plant balls (fast, enough on narrow sub-boxes), and when that
    fails with the mean-value form of :func:`mean_value_terms` (about ten times the cost
    per theta box, about ten times wider parameter sub-boxes)."""
    from .sampled_exact import prove_theta

    loop = _box_loop(design, box, fs, d, port, shift)
    ok, used, _ = prove_theta(loop, req, max_boxes=theta_boxes)
    if ok:
        return True, used
    terms = mean_value_terms(design, box, fs, d, port, shift)
    if terms is None:
        return False, used
    ok, more, _ = prove_theta(loop, req, max_boxes=theta_boxes, terms=terms)
    return ok, used + more


def _coverage(design: Design, pset: PlantSet, port: str) -> tuple[str, bool]:
    """(what the sampled proof covers, in words; whether the nominal-model interval too)."""
    unc = [n for n in LOOP_PARAMS + LOAD_PARAMS if pset.box[n][0] < pset.box[n][1]]
    model = [n for n in MODEL_PARAMS if pset.box[n][0] < pset.box[n][1]]
    p = design.plant
    where = (f"every plant of the box ({', '.join(unc) or 'a point'}"
             + ("; B_l >= lo is the worst case of the port condition, J_l does not enter it, "
                "both enter the load-free stability test" if port == "load" else "") + ")")
    txt = (f"{where}, with the deployed controller (its model Jh_m={p.Jh_m:g}, "
           f"Bh_m={p.Bh_m:g}, Kh={p.Kh:g}, Nh={p.Nh:g})")
    if model:
        txt += (f"; the nominal-model interval of {', '.join(model)} is NOT covered at the "
                "rate (continuous time only): the controller runs one model")
    return txt, not model


def robust_sampled_certify(design: Design, plant_set: PlantSet, sample_rate_hz: float,
                           delays=1, port: str = "load", required_margin: float = 0.0, *,
                           time_limit: float = TIME_LIMIT, max_boxes: int = MAX_BOXES,
                           theta_boxes: int = THETA_BOXES, random_plants: int = RANDOM_PLANTS,
                           seed: int = 0) -> RobustSampledCertificate:
    """Prove the sampled-data loop of the deployed ``design`` passive (``port``, at
    ``required_margin``) and stable for every plant of ``plant_set`` and every delay.

    Parameters
    ----------
    design : Design
        The deployed design: its gains, structure and plant's nominal model (``Jh_m, Bh_m``)
        and ``K, N`` define the controller that runs (the gain file's).
    plant_set : PlantSet
        The box of plants; ``J_m, B_m, K, N, J_l, B_l`` of the loop's plant vary over it.
    sample_rate_hz : float
        f_s [Hz].
    delays : int or (int, int)
        Whole samples of delay, or a range [lo, hi] (every integer is proved).
    port : {"load"}
        The load port (the spring port is never sampled-data passive, docs/sampled-data.md).
    required_margin : float
        [N s/m] (or N m s/rad).
    time_limit, max_boxes, theta_boxes
        Budget: seconds, parameter sub-boxes (over all delays), theta boxes per sub-box.
    random_plants, seed
        The numeric worst-plant search.

    Returns
    -------
    RobustSampledCertificate
        ``passive`` only on proof; never passive when the budget is spent.
    """
    lo_d, hi_d = (delays, delays) if isinstance(delays, int) else (int(delays[0]), int(delays[1]))
    ds = tuple(range(lo_d, hi_d + 1))
    fs, req = float(sample_rate_hz), float(required_margin)
    budget = _Budget(max_boxes, time_limit)
    search = _Search(design, plant_set, fs, port, req)
    covered, model_ok = _coverage(design, plant_set, port)
    box0 = {n: tuple(float(v) for v in plant_set.box[n]) for n in LOOP_PARAMS + LOAD_PARAMS}

    def finish(verdict, reason):
        m, w, p, d = search.worst
        return RobustSampledCertificate(
            port=port, verdict=verdict, required_margin=req, sample_rate_hz=fs, delays=ds,
            margin_lower_bound=req if verdict == "passive" else None, worst_margin=float(m),
            worst_omega=float(w), worst_plant=set_coordinates(p),
            worst_delay=ds[0] if d is None else d, boxes=budget.boxes, theta_boxes=budget.theta,
            seconds=time.perf_counter() - budget.t0, covered=covered,
            covers_model_interval=model_ok, reason=reason, plant_set=plant_set.to_dict(),
            kind=design.plant.kind)

    if port != "load":
        return finish("not proven", "the spring port is never sampled-data passive "
                      "(docs/sampled-data.md): not proven")
    for d in ds:                                # the numeric search first, every delay
        _scan(search, plant_set, d, random_plants, seed + d)
        cex = search.disproof()
        if cex is not None:
            return finish("not passive", f"a plant of the set is not passive at delay {d}: {cex}")
    for d in ds:
        verdict, reason = _prove_delay(search, box0, d, budget, theta_boxes)
        if verdict != "passive":
            return finish(verdict, reason)
    return finish("passive", f"proved: {budget.boxes} parameter sub-box(es), "
                  f"{budget.theta} theta boxes, every delay of {list(ds)}")


def with_sampled_proof(cert, design: Design, spec, sample_rate_hz: float | None = None,
                       delays=None):
    """The robust certificate ``cert`` (:class:`synth.certification.robust.RobustCertificate`,
    continuous time) with the sampled-data loop of the deployed ``design`` over the spec's
    set: :func:`robust_sampled_certify` at the spec's rate and delay (every delay of a
    range), or the given ones, with the spec's margin and ``robust.time_limit_s``; stored as
    ``sampled_proof`` and summarised in ``sampled``.  Not run (``sampled`` says so, no
    ``sampled_proof``) when ``cert`` is not passive."""
    if not cert.passive:
        return replace(cert, sampled="sampled-data loop over the set: not attempted (the "
                                     "continuous-time certificate over the set is not passive)")
    ex = spec.export
    fs = ex.sample_rate_hz if sample_rate_hz is None else sample_rate_hz
    if delays is None:
        delays = ex.delay_range if ex.delay_range is not None else ex.delay_samples
    rs = robust_sampled_certify(design, spec.plant_set, fs, delays, cert.port,
                                spec.safety.margin, time_limit=spec.robust.time_limit_s)
    return replace(cert, sampled=rs.text(), sampled_proof=rs)
