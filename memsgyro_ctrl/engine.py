"""The fast engine: the whole closed loop as one compiled step, for long runs and batches.

The step is composed of the kernels of :mod:`memsgyro_ctrl.kernels` (the same functions
the python-control blocks call), so no equation is written here. What is written here is
the wiring (the same as :func:`memsgyro_ctrl.build_closed_loop`'s block diagram) and the
time stepping:

- ``mode="continuous"``: classical RK4 with fixed step ``dt`` over the whole closed loop;
  the law and the quantizer are evaluated at every stage.
- ``mode="sampled"``: a digital controller at ``1/dt``: ``u`` and ``Q(u)`` are computed at
  ``t_k = k dt`` and held over ``[t_k, t_k+1)``; the plant and the controller states
  (DSC filter, estimator) are integrated over each sample by RK4 with that held input.

State layout of one scenario: ``[x_p1, x_p2, x_v1, x_v2, abar1, abar2, est...]`` with the
estimator state of axis i at ``6 + i*ne ... 6 + (i+1)*ne`` (``ne = 1`` for the MLP's W,
``ne = n_nodes`` for the RBFNN's w). The backstepping baseline has no DSC filter: its
``abar`` slots stay constant.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .kernels.dsc import dsc_rate
from .kernels.estimators import basis, basis_sq_norm, mlp_output, mlp_rate, rbf_output, rbf_rate
from .kernels.funnel import ZETA_GUARD, inside, performance, ppc
from .kernels.law import auxiliary_control, backstepping_law, quantized_law
from .kernels.plant import disturbance, lumped_disturbance, velocity_rate
from .kernels.quantizers import quantize
from .kernels.reference import reference

# ---------------------------------------------------------------------------- codes
CONTROLLERS = {"ppc": 0, "backstepping": 1}
ESTIMATORS = {"mlp": 0, "rbf": 1}
QUANTIZERS = {None: 0, "none": 0, "log": 1, "uniform": 2}
MODES = {"continuous": 0, "sampled": 1}

STATUS_OK, STATUS_FUNNEL, STATUS_NONFINITE, STATUS_DIVERGED = 0, 1, 2, 3

# ---------------------------------------------------------------------------- layouts
GLOBAL_PARAMS = ("K11", "K12", "K21", "K22", "D11", "D12", "D21", "D22", "Omega_z")
AXIS_PARAMS = (
    "ref_amp", "ref_freq", "dist_cos_amp", "dist_cos_freq", "dist_sin_amp", "dist_sin_freq",
    "l", "rho_0", "rho_inf", "eps_up", "eps_lo", "u_min", "level_ratio", "levels", "uq_step",
    "width", "Gamma", "kappa", "tau", "k1", "k2", "beta1", "beta2", "g",
)
NG = len(GLOBAL_PARAMS)
NA = len(AXIS_PARAMS)
NPAR = NG + 2 * NA
(REF_AMP, REF_FREQ, DCA, DCF, DSA, DSF, L, RHO0, RHOINF, EPSUP, EPSLO, UMIN, LR, LEVELS, UQSTEP,
 WIDTH, GAMMA, KAPPA, TAU, K1, K2, BETA1, BETA2, G) = range(NA)

#: Recorded signals per axis, in the order of the engine's signal array.
SIGNALS = (
    "x_pd", "x_pd_dot", "x_pd_ddot", "rho", "rho_dot", "e_p", "zeta", "z", "alpha", "abar",
    "abar_dot", "e_v", "F_hat", "v", "u", "u_q", "F", "xi",
)
NSIG = len(SIGNALS)
(S_XPD, S_XPDD, S_XPDDD, S_RHO, S_RHOD, S_EP, S_ZETA, S_Z, S_ALPHA, S_ABAR, S_ABARD, S_EV, S_FHAT,
 S_V, S_U, S_UQ, S_F, S_XI) = range(NSIG)


def state_size(estimator: str, n_nodes: int) -> int:
    return 6 + 2 * (1 if estimator == "mlp" else n_nodes)


def pack_params(cfg) -> np.ndarray:
    """The flat float64 parameter vector of one configuration (layout ``GLOBAL_PARAMS``,
    then ``AXIS_PARAMS`` of axis 1, then of axis 2)."""
    p = np.empty(NPAR)
    K, D = np.asarray(cfg.plant.K), np.asarray(cfg.plant.D)
    p[:4] = K.ravel()
    p[4:8] = D.ravel()
    p[8] = cfg.plant.Omega_z
    q, f, e, r, d, law = cfg.quantizer, cfg.funnel, cfg.estimator, cfg.reference, cfg.disturbance, cfg.law
    levels = math.inf if q.levels is None else float(q.levels)
    g = cfg.gain_denominator
    for i in range(2):
        vals = (
            r.amp[i], r.freq[i], d.cos_amp[i], d.cos_freq[i], d.sin_amp[i], d.sin_freq[i],
            f.l[i], f.rho_0[i], f.rho_inf[i], f.eps_up[i], f.eps_lo[i], q.u_min[i], q.level_ratio[i],
            levels, q.uq_step[i], e.width, e.Gamma[i], e.kappa[i], cfg.dsc.tau[i], law.k1[i], law.k2[i],
            law.beta1[i], law.beta2[i], g[i],
        )
        p[NG + i * NA: NG + (i + 1) * NA] = vals
    return p


def initial_state(cfg, controller: str, estimator: str) -> np.ndarray:
    """``x(0)``: plant (x_p0, x_v0); ``abar(0) = alpha(0)`` (27); estimator weights zero."""
    n = cfg.estimator.n_nodes
    x0 = np.zeros(state_size(estimator, n))
    x0[0:2] = cfg.plant.x_p0
    x0[2:4] = cfg.plant.x_v0
    if controller == "ppc":
        f = cfg.funnel
        for i in range(2):
            xpd, xpdd, _ = reference(0.0, cfg.reference.amp[i], cfg.reference.freq[i])
            *_, alpha0 = ppc(0.0, cfg.plant.x_p0[i], xpd, xpdd, f.rho_0[i], f.rho_inf[i], f.l[i],
                             f.eps_lo[i], f.eps_up[i], cfg.law.k1[i])
            x0[4 + i] = alpha0
    return x0


# ---------------------------------------------------------------------------- one evaluation
#: What an evaluation writes into ``sig``: nothing (an inner RK stage), the signals that the
#: checks and the in-loop metrics read (``e_p, rho, zeta, u, u_q``), or every signal.
SIG_NONE, SIG_CHECK, SIG_ALL = 0, 1, 2


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def evaluate_into(t, x, p, centers, ctrl, est, quant, hold, uq_hold, dx, sig, h, level):
    """Closed-loop right-hand side at ``(t, x)`` into ``dx``; signals into ``sig`` by ``level``.

    ``level`` is ``SIG_NONE`` (inner Runge-Kutta stages: only ``dx``), ``SIG_CHECK``
    (``e_p, rho, zeta, u, u_q``) or ``SIG_ALL`` (every signal of ``SIGNALS``). The values
    written are the same at every level. With ``hold`` the plant input is ``uq_hold``
    (sampled mode) instead of ``Q(u)`` of this evaluation. Returns the number of axes on
    which the error transform's guard was active (zeta outside the funnel).
    """
    n = centers.shape[0]
    ne = 1 if est == 0 else n
    guarded = 0
    uq0 = 0.0
    uq1 = 0.0
    xi0 = 0.0
    xi1 = 0.0
    for i in range(2):
        b = NG + i * NA
        xp = x[i]
        xv = x[2 + i]
        xpd, xpdd, xpddd = reference(t, p[b + REF_AMP], p[b + REF_FREQ])
        s0 = 6 + i * ne
        # estimator output (22) or (10): depends on the state only
        if est == 0:
            hsq = basis_sq_norm(xp, xv, centers, p[b + WIDTH])
            F_hat = mlp_output(x[s0], hsq)
        else:
            hsq = 0.0
            basis(xp, xv, centers, p[b + WIDTH], h)
            F_hat = rbf_output(x[s0:s0 + n], h)
        if ctrl == 0:
            e_p, rho, zeta, z, alpha = ppc(t, xp, xpd, xpdd, p[b + RHO0], p[b + RHOINF], p[b + L],
                                           p[b + EPSLO], p[b + EPSUP], p[b + K1])
            if not inside(zeta, (1.0 - ZETA_GUARD) * p[b + EPSLO], (1.0 - ZETA_GUARD) * p[b + EPSUP]):
                guarded += 1
            abar = x[4 + i]
            abar_dot = dsc_rate(alpha, abar, p[b + TAU])  # (27)
            e_v = xv - abar  # e_v = x_v - abar
            v = auxiliary_control(e_v, F_hat, abar_dot, p[b + K2])  # (43)
            u = quantized_law(e_v, v, p[b + UMIN], p[b + BETA1], p[b + BETA2], p[b + G])  # (45)
            dx[4 + i] = abar_dot
        else:
            rho = performance(t, p[b + RHO0], p[b + RHOINF], p[b + L])[0]
            e_p = xp - xpd
            zeta = e_p / rho
            z = e_p
            u, alpha, e_v, abar_dot = backstepping_law(e_p, xv, xpdd, xpddd, F_hat, p[b + K1], p[b + K2])
            abar = alpha
            v = 0.0
            dx[4 + i] = 0.0
        # estimator update (23) or the RBFNN law
        if est == 0:
            dx[s0] = mlp_rate(x[s0], e_v, hsq, p[b + GAMMA], p[b + KAPPA])
        else:
            rbf_rate(x[s0:s0 + n], e_v, h, p[b + GAMMA], p[b + KAPPA], dx[s0:s0 + n])
        if hold:
            uq = uq_hold[i]
        else:
            uq = quantize(quant, u, p[b + UMIN], p[b + LR], p[b + LEVELS], p[b + UQSTEP])
        xi = disturbance(t, p[b + DCA], p[b + DCF], p[b + DSA], p[b + DSF])  # (60)
        if i == 0:
            uq0 = uq
            xi0 = xi
        else:
            uq1 = uq
            xi1 = xi
        if level >= SIG_CHECK:
            sig[S_RHO, i] = rho
            sig[S_EP, i] = e_p
            sig[S_ZETA, i] = zeta
            sig[S_U, i] = u
            sig[S_UQ, i] = uq
        if level == SIG_ALL:
            sig[S_XPD, i] = xpd
            sig[S_XPDD, i] = xpdd
            sig[S_XPDDD, i] = xpddd
            sig[S_RHOD, i] = performance(t, p[b + RHO0], p[b + RHOINF], p[b + L])[1]
            sig[S_Z, i] = z
            sig[S_ALPHA, i] = alpha
            sig[S_ABAR, i] = abar
            sig[S_ABARD, i] = abar_dot
            sig[S_EV, i] = e_v
            sig[S_FHAT, i] = F_hat
            sig[S_V, i] = v
            sig[S_XI, i] = xi
    F1, F2 = lumped_disturbance(x[0], x[1], x[2], x[3], p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7],
                                p[8], xi0, xi1)  # (2)
    if level == SIG_ALL:
        sig[S_F, 0] = F1
        sig[S_F, 1] = F2
    dx[0] = x[2]  # (4)
    dx[1] = x[3]
    dx[2] = velocity_rate(uq0, F1)
    dx[3] = velocity_rate(uq1, F2)
    return guarded


@numba.njit(cache=True, nogil=True, error_model="numpy")
def evaluate(t, x, p, centers, ctrl, est, quant, hold, uq_hold, dx, sig, h):
    """Closed-loop right-hand side and every signal at ``(t, x)`` (``evaluate_into`` at ``SIG_ALL``).

    Writes ``dx`` (state derivative) and ``sig`` (NSIG x 2). With ``hold`` the plant input
    is ``uq_hold`` (sampled mode) instead of ``Q(u)`` of this evaluation. Returns the number
    of axes on which the error transform's guard was active (zeta outside the funnel).
    """
    return evaluate_into(t, x, p, centers, ctrl, est, quant, hold, uq_hold, dx, sig, h, SIG_ALL)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _check(t, x, sig, p, ctrl, bound):
    """Status of an accepted point: (status, where, value)."""
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return STATUS_NONFINITE, j, x[j]
        if abs(x[j]) > bound:
            return STATUS_DIVERGED, j, x[j]
    for i in range(2):
        if not math.isfinite(sig[S_U, i]):
            return STATUS_NONFINITE, -1 - i, sig[S_U, i]
    if ctrl == 0:
        for i in range(2):
            b = NG + i * NA
            if not inside(sig[S_ZETA, i], p[b + EPSLO], p[b + EPSUP]):
                return STATUS_FUNNEL, i, sig[S_ZETA, i]
    return STATUS_OK, 0, 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _advance(t, dt, x, p, centers, ctrl, est, quant, hold, uq, k1, k2, k3, k4, xs, sig_s, h):
    """One classical RK4 step from ``(t, x)`` whose first stage ``k1`` is already evaluated:
    stages 2-4 (signals not recorded) and the update of ``x`` in place. Returns the
    number of guarded evaluations."""
    nx = x.shape[0]
    guarded = 0
    for j in range(nx):
        xs[j] = x[j] + 0.5 * dt * k1[j]
    guarded += evaluate_into(t + 0.5 * dt, xs, p, centers, ctrl, est, quant, hold, uq, k2, sig_s, h, SIG_NONE)
    for j in range(nx):
        xs[j] = x[j] + 0.5 * dt * k2[j]
    guarded += evaluate_into(t + 0.5 * dt, xs, p, centers, ctrl, est, quant, hold, uq, k3, sig_s, h, SIG_NONE)
    for j in range(nx):
        xs[j] = x[j] + dt * k3[j]
    guarded += evaluate_into(t + dt, xs, p, centers, ctrl, est, quant, hold, uq, k4, sig_s, h, SIG_NONE)
    for j in range(nx):
        x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return guarded


def _make_run_one(SC, SE, SQ):
    """The loop of :func:`run_one`. Structure codes ``SC, SE, SQ`` >= 0 are compile-time constants that
    replace the ``ctrl, est, quant`` arguments (the compiler then drops the other
    structures' branches); -1 takes them from the arguments."""

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def loop(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, stride, bound, out_x, out_sig, info):
        if SC >= 0:
            ctrl = SC
        if SE >= 0:
            est = SE
        if SQ >= 0:
            quant = SQ
        nx = x0.shape[0]
        n = centers.shape[0]
        x = x0.copy()
        xs = np.empty(nx)
        k1 = np.empty(nx)
        k2 = np.empty(nx)
        k3 = np.empty(nx)
        k4 = np.empty(nx)
        sig = np.zeros((NSIG, 2))
        sig_s = np.zeros((NSIG, 2))
        h = np.empty(n)
        uq = np.zeros(2)
        hold = mode == 1
        guarded = 0
        rec = 0
        for k in range(n_steps + 1):
            t = t0 + k * dt
            # the accepted point: signals for the record, the first RK stage, the held input
            record = k % stride == 0 or k == n_steps
            guarded += evaluate_into(t, x, p, centers, ctrl, est, quant, False, uq, k1, sig, h,
                                     SIG_ALL if record else SIG_CHECK)
            if record:
                status, where, val = _check(t, x, sig, p, ctrl, bound)
                out_x[rec, :] = x
                out_sig[rec, :, :] = sig
                rec += 1
                if status != STATUS_OK:
                    info[0] = status
                    info[1] = rec - 1
                    info[2] = where
                    info[3] = val
                    info[4] = guarded
                    info[5] = rec
                    return
            if k == n_steps:
                break
            if hold:
                uq[0] = sig[S_UQ, 0]
                uq[1] = sig[S_UQ, 1]
            guarded += _advance(t, dt, x, p, centers, ctrl, est, quant, hold, uq, k1, k2, k3, k4, xs, sig_s, h)
        info[0] = STATUS_OK
        info[4] = guarded
        info[5] = rec
    return loop


_run_one_any = _make_run_one(-1, -1, -1)
_run_one_ppc_mlp_log = _make_run_one(CONTROLLERS['ppc'], ESTIMATORS['mlp'], QUANTIZERS['log'])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def run_one(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, stride, bound, out_x, out_sig, info):
    """Integrate one scenario for ``n_steps`` steps of ``dt``.

    Records ``x`` and the signals every ``stride`` steps into ``out_x`` (m x nx) and
    ``out_sig`` (m x NSIG x 2), m = n_steps // stride + 1. ``info`` (length 6) receives:
    status, index of the failing record, failing state/axis, the value, the number of
    guarded stage evaluations, the number of recorded points.
    """
    if ctrl == 0 and est == 0 and quant == 1:  # the paper's structure, compiled for itself
        _run_one_ppc_mlp_log(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, stride, bound, out_x, out_sig, info)
    else:
        _run_one_any(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, stride, bound, out_x, out_sig, info)


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def run_batch(P, C, X0, ctrl, est, quant, mode, t0, dt, n_steps, stride, bound, out_x, out_sig, info):
    """``run_one`` over a leading batch axis (``P``: B x NPAR, ``C``: B x n x 2, ``X0``: B x nx)."""
    for b in numba.prange(P.shape[0]):
        run_one(P[b], C[b], X0[b], ctrl, est, quant, mode, t0, dt, n_steps, stride, bound,
                out_x[b], out_sig[b], info[b])


def record_length(n_steps: int, stride: int) -> int:
    m = n_steps // stride + 1
    if n_steps % stride:
        m += 1
    return m


# ---------------------------------------------------------------------------- metrics inside the loop
#: Layout of the per-scenario metrics vector written by :func:`run_metrics`. Per-axis
#: entries are pairs (axis 1, axis 2).
METRICS = (
    "status", "step", "where", "value", "guarded", "points", "transmissions_1", "transmissions_2",
    "steady_std_1", "steady_std_2", "steady_max_1", "steady_max_2", "funnel_margin_1", "funnel_margin_2",
    "peak_u_1", "peak_u_2", "steady_points",
)
NMET = len(METRICS)
(M_STATUS, M_STEP, M_WHERE, M_VALUE, M_GUARDED, M_POINTS, M_TRANS, _M_TRANS2, M_STD, _M_STD2, M_MAX, _M_MAX2,
 M_MARGIN, _M_MARGIN2, M_PEAKU, _M_PEAKU2, M_NSTEADY) = range(NMET)


def _make_run_metrics(SC, SE, SQ):
    """The loop of :func:`run_metrics`. Structure codes ``SC, SE, SQ`` >= 0 are compile-time constants that
    replace the ``ctrl, est, quant`` arguments (the compiler then drops the other
    structures' branches); -1 takes them from the arguments.

    Its scratch arrays are allocated here as in :func:`_make_run_one`, on purpose: moving the
    allocation into a shared helper that returns them as a tuple made this loop 25-35 % slower
    (``benchmarks/bench_engine.py``: 1.17x of the baseline became 1.45-1.60x)."""

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def loop(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, t_from, bound, out):
        if SC >= 0:
            ctrl = SC
        if SE >= 0:
            est = SE
        if SQ >= 0:
            quant = SQ
        nx = x0.shape[0]
        n = centers.shape[0]
        x = x0.copy()
        xs = np.empty(nx)
        k1 = np.empty(nx)
        k2 = np.empty(nx)
        k3 = np.empty(nx)
        k4 = np.empty(nx)
        sig = np.zeros((NSIG, 2))
        sig_s = np.zeros((NSIG, 2))
        h = np.empty(n)
        uq = np.zeros(2)
        hold = mode == 1
        guarded = 0
        cnt = 0
        mean = np.zeros(2)
        m2 = np.zeros(2)
        emax = np.zeros(2)
        margin = np.full(2, np.inf)
        peak = np.zeros(2)
        prev = np.zeros(2)
        trans = np.zeros(2)
        status = STATUS_OK
        where = 0
        val = 0.0
        k_last = n_steps
        for k in range(n_steps + 1):
            t = t0 + k * dt
            guarded += evaluate_into(t, x, p, centers, ctrl, est, quant, False, uq, k1, sig, h, SIG_CHECK)
            steady = t >= t_from - 1e-12
            if steady:
                cnt += 1
            for i in range(2):
                b = NG + i * NA
                zeta = sig[S_ZETA, i]
                mg = min(p[b + EPSUP] - zeta, zeta + p[b + EPSLO])
                if not mg >= margin[i]:  # NaN propagates
                    margin[i] = mg
                au = abs(sig[S_U, i])
                if not au <= peak[i]:
                    peak[i] = au
                if steady:
                    e = sig[S_EP, i]
                    d = e - mean[i]
                    mean[i] += d / cnt
                    m2[i] += d * (e - mean[i])
                    if not abs(e) <= emax[i]:
                        emax[i] = abs(e)
            status, where, val = _check(t, x, sig, p, ctrl, bound)
            if status != STATUS_OK:
                k_last = k
                break
            if k == n_steps:
                break
            for i in range(2):
                q = sig[S_UQ, i]
                if k == 0 or q != prev[i]:
                    trans[i] += 1.0
                prev[i] = q
            if hold:
                uq[0] = sig[S_UQ, 0]
                uq[1] = sig[S_UQ, 1]
            guarded += _advance(t, dt, x, p, centers, ctrl, est, quant, hold, uq, k1, k2, k3, k4, xs, sig_s, h)
        out[M_STATUS] = status
        out[M_STEP] = k_last if status != STATUS_OK else -1
        out[M_WHERE] = where
        out[M_VALUE] = val
        out[M_GUARDED] = guarded
        out[M_POINTS] = k_last + 1
        out[M_NSTEADY] = cnt
        for i in range(2):
            # a run stopped at its first sample: that sample, as metrics.transmissions counts it
            out[M_TRANS + i] = trans[i] if k_last > 0 else 1.0
            out[M_STD + i] = math.sqrt(m2[i] / cnt) if cnt > 0 else np.nan
            out[M_MAX + i] = emax[i] if cnt > 0 else np.nan
            out[M_MARGIN + i] = margin[i]
            out[M_PEAKU + i] = peak[i]
    return loop


_run_metrics_any = _make_run_metrics(-1, -1, -1)
_run_metrics_ppc_mlp_log = _make_run_metrics(CONTROLLERS['ppc'], ESTIMATORS['mlp'], QUANTIZERS['log'])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def run_metrics(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, t_from, bound, out):
    """Integrate one scenario as :func:`run_one` does, keeping only its figures of merit.

    The trajectory is the same as ``run_one``'s (the same evaluations in the same order);
    instead of recording it, the loop accumulates into ``out`` (length ``NMET``, layout
    ``METRICS``) what :mod:`memsgyro_ctrl.metrics` computes from a full record:

    - ``transmissions``: samples of ``u_q`` at ``t_k < T`` that differ from the previous
      one, the first counted (``metrics.transmissions``; a run stopped at its first sample
      counts that sample);
    - ``steady_std`` / ``steady_max``: population standard deviation (Welford's update) and
      largest ``|e_p|`` over ``t >= t_from``; ``steady_points`` samples were in that window;
    - ``funnel_margin``: ``min_t min(eps_up - zeta, zeta + eps_lo)`` over every point;
    - ``peak_u``: largest ``|u|``.

    Every accepted point is checked (non-finite, divergence beyond ``bound``, funnel); the
    first failing one stops the run with ``status``, ``step`` (its index), ``where`` (axis
    0/1 for the funnel, state index for the others) and ``value`` set, with the metrics
    covering the run up to that point (as ``simulate(..., on_violation="stop")`` would).
    """
    if ctrl == 0 and est == 0 and quant == 1:  # the paper's structure, compiled for itself
        _run_metrics_ppc_mlp_log(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, t_from, bound, out)
    else:
        _run_metrics_any(p, centers, x0, ctrl, est, quant, mode, t0, dt, n_steps, t_from, bound, out)


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def run_batch_metrics(P, C, X0, ctrl, est, quant, mode, t0, dt, n_steps, t_from, bound, out):
    """:func:`run_metrics` over a leading batch axis, scenarios spread over threads
    (``P``: B x NPAR, ``C``: B x n x 2, ``X0``: B x nx, ``out``: B x NMET)."""
    for b in numba.prange(P.shape[0]):
        run_metrics(P[b], C[b], X0[b], ctrl, est, quant, mode, t0, dt, n_steps, t_from, bound, out[b])
