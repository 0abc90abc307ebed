"""The time loops of a compiled diagram, as source text appended to each generated module.

They call the module's generated evaluations (every block's ``out`` in feedthrough order, then
every ``rhs``: ``evaluate_first`` at a sample instant, ``evaluate_inner`` at the inner stages,
``evaluate_direct`` for one point), ``capture`` (copy the held signals) and the sizes ``NX, NY, NU, NH``:

- ``advance``: stages 2-4 of classical RK4 from ``(t, x)`` whose first stage is evaluated, and the
  update of ``x`` in place. The held signals keep the values captured at ``t`` (the sampled-memory
  blocks' outputs always, the ``hold`` signals when ``sampled``).
- at each sample instant, after the first stage: ``capture`` the held signals, then ``update`` the
  sampled memory (blocks with an ``update`` kernel) from the outputs and inputs at the instant.
- the outputs of the blocks of time alone come from a table ``TB`` of their values on the grid of
  stage times, ``t_k + i dt/2``, filled (``fill_time``) every ``CH`` steps: row ``ti`` at the first
  stage, ``ti + 1`` at the two middle ones, ``ti + 2`` at the last.
- ``ok`` (generated): the fast test of an accepted point, by constant indices (every state within
  the bound, every signal finite, every enforced limit kept); only when it fails, ``check`` says
  what failed (non-finite state or signal, divergence, a limit) on ``Yr``, a copy of the signals
  (``mirror``, generated) that the loops index by variables. ``record_y`` (generated) writes the
  signals of a recorded point. The signal vector ``Y`` is thus indexed by constants only.
- ``run_one`` / ``run_metrics``: one scenario, recording every ``stride``-th point, or only the
  figures of merit; ``run_batch`` / ``run_batch_metrics``: over a leading batch axis on threads.

Status codes: 0 ok, 1 limit (funnel), 2 non-finite, 3 diverged. ``where`` is a state index
(``0 <= where < NX``), ``NX + j`` for signal j, or the limit's index for status 1.
"""

LOOPS = r'''
@numba.njit(inline="always", **_JIT)
def advance(t, dt, x, P, uext, sampled, hbuf, k1, k2, k3, k4, xs, Y, U, TB, ti):
    # the three inner stages in one loop, so that the diagram's evaluation is inlined once (not
    # three times: the compile time of a structure); the same arithmetic, in the same order, as
    # x += dt/6 (k1 + 2 k2 + 2 k3 + k4). k2 is the stage just evaluated, k3 the one before it,
    # k4 the weighted sum.
    for j in range(NX):
        k3[j] = k1[j]
        k4[j] = k1[j]
    for s in range(3):
        c = 0.5 if s < 2 else 1.0
        w = 2.0 if s < 2 else 1.0
        for j in range(NX):
            xs[j] = x[j] + c * dt * k3[j]
        evaluate_inner(t + c * dt, xs, P, uext, k2, Y, U, sampled, hbuf, TB, ti + 1 if s < 2 else ti + 2)
        for j in range(NX):
            k4[j] += w * k2[j]
            k3[j] = k2[j]
    for j in range(NX):
        x[j] += dt / 6.0 * k4[j]


@numba.njit(inline="always", **_JIT)
def check(x, Y, bound, mon_idx, mon_lo, mon_hi, mon_on):
    # a branch-free pass first, the detailed one only on need: a comparison with NaN is false, so
    # "not |v| <= bound" is a state that is NaN, infinite or beyond the bound, "not |v| < inf" a
    # signal that is NaN or infinite (an OR of flags: no chain of floating-point additions)
    bad = False
    for j in range(NX):
        bad |= not abs(x[j]) <= bound
    for j in range(NY):
        bad |= not abs(Y[j]) < math.inf
    if not bad:
        for m in range(mon_idx.shape[0]):
            if mon_on[m]:
                v = Y[mon_idx[m]]
                if not (v > mon_lo[m] and v < mon_hi[m]):
                    return 1, m, v
        return 0, 0, 0.0
    for j in range(NX):
        if not math.isfinite(x[j]):
            return 2, j, x[j]
        if abs(x[j]) > bound:
            return 3, j, x[j]
    for j in range(NY):
        if not math.isfinite(Y[j]):
            return 2, NX + j, Y[j]
    for m in range(mon_idx.shape[0]):
        if mon_on[m]:
            v = Y[mon_idx[m]]
            if not (v > mon_lo[m] and v < mon_hi[m]):
                return 1, m, v
    return 0, 0, 0.0


@numba.njit(inline="always", **_JIT)
def scratch(x0, P_in):
    """A loop's scratch: the state, a copy of the parameters, the RK4 stages, the signal and input
    vectors, the held signals and the memory on the loop's own stack (this is inlined, so the
    arrays live in the loop's frame: see _stack.py), and the table of the functions of time."""
    return (stack_copy(x0, NX1), stack_copy(P_in, NP1), stack_empty(NX1), stack_empty(NX1), stack_empty(NX1),
            stack_empty(NX1), stack_empty(NX1), stack_zeros(NY1), stack_zeros(NU1), stack_zeros(NH1),
            stack_zeros(NM1), np.empty((2 * CH + 1, NT1)), stack_zeros(NY1))


@numba.njit(**_JIT)
def run_one(x0, P_in, uext, t0, dt, n_steps, stride, bound, sampled, mon_idx, mon_lo, mon_hi, mon_on,
            out_x, out_y, info):
    x, P, xs, k1, k2, k3, k4, Y, U, hbuf, xm, TB, Yr = scratch(x0, P_in)
    rec = 0
    for k in range(n_steps + 1):
        t = t0 + k * dt
        ti = 2 * (k % CH)
        if NT > 0 and k % CH == 0:
            fill_time(t, 0.5 * dt, min(2 * CH, 2 * (n_steps - k)) + 1, P, TB)
        evaluate_first(t, x, P, uext, k1, Y, U, TB, ti)
        status, where, val = 0, 0, 0.0
        if not ok(x, Y, bound, mon_lo, mon_hi):
            mirror(Y, Yr)
            status, where, val = check(x, Yr, bound, mon_idx, mon_lo, mon_hi, mon_on)
        if status != 0 or k % stride == 0 or k == n_steps:
            for j in range(NX):
                out_x[rec, j] = x[j]
            record_y(Y, out_y, rec)
            rec += 1
        if status != 0:
            info[0] = status
            info[1] = k
            info[2] = where
            info[3] = val
            info[5] = rec
            return
        if k == n_steps:
            break
        capture(Y, hbuf, sampled)
        if HAS_MEMORY:
            update(t, x, P, uext, Y, U, xm)
        advance(t, dt, x, P, uext, sampled, hbuf, k1, k2, k3, k4, xs, Y, U, TB, ti)
    info[0] = 0
    info[1] = -1
    info[5] = rec


@numba.njit(**_JIT)
def run_metrics(x0, P_in, uext, t0, dt, n_steps, t_from, bound, sampled, mon_idx, mon_lo, mon_hi, mon_on,
                trans_idx, acc_idx, peak_idx, out):
    x, P, xs, k1, k2, k3, k4, Y, U, hbuf, xm, TB, Yr = scratch(x0, P_in)
    na = acc_idx.shape[0]
    nt = trans_idx.shape[0]
    nm = mon_idx.shape[0]
    npk = peak_idx.shape[0]
    cnt = 0
    mean = np.zeros(na)
    m2 = np.zeros(na)
    emax = np.zeros(na)
    margin = np.full(nm, np.inf)
    peak = np.zeros(npk)
    prev = np.zeros(nt)
    trans = np.zeros(nt)
    status = 0
    where = 0
    val = 0.0
    k_last = n_steps
    for k in range(n_steps + 1):
        t = t0 + k * dt
        ti = 2 * (k % CH)
        if NT > 0 and k % CH == 0:
            fill_time(t, 0.5 * dt, min(2 * CH, 2 * (n_steps - k)) + 1, P, TB)
        evaluate_first(t, x, P, uext, k1, Y, U, TB, ti)
        mirror(Y, Yr)
        steady = t >= t_from - 1e-12
        if steady:
            cnt += 1
        for m in range(nm):
            v = Yr[mon_idx[m]]
            mg = min(mon_hi[m] - v, v - mon_lo[m])
            if not mg >= margin[m]:  # NaN propagates
                margin[m] = mg
        for m in range(npk):
            au = abs(Yr[peak_idx[m]])
            if not au <= peak[m]:
                peak[m] = au
        if steady:
            for m in range(na):
                e = Yr[acc_idx[m]]
                d = e - mean[m]
                mean[m] += d / cnt
                m2[m] += d * (e - mean[m])
                if not abs(e) <= emax[m]:
                    emax[m] = abs(e)
        if not ok(x, Y, bound, mon_lo, mon_hi):
            status, where, val = check(x, Yr, bound, mon_idx, mon_lo, mon_hi, mon_on)
        if status != 0:
            k_last = k
            break
        if k == n_steps:
            break
        for m in range(nt):
            q = Yr[trans_idx[m]]
            if k == 0 or q != prev[m]:
                trans[m] += 1.0
            prev[m] = q
        capture(Y, hbuf, sampled)
        if HAS_MEMORY:
            update(t, x, P, uext, Y, U, xm)
        advance(t, dt, x, P, uext, sampled, hbuf, k1, k2, k3, k4, xs, Y, U, TB, ti)
    out[0] = status
    out[1] = k_last if status != 0 else -1
    out[2] = where
    out[3] = val
    out[4] = k_last + 1
    out[5] = cnt
    o = 6
    for m in range(nt):
        # a run stopped at its first sample: that sample, as metrics.transmissions counts it
        out[o + m] = trans[m] if k_last > 0 else 1.0
    o += nt
    for m in range(na):
        out[o + m] = math.sqrt(m2[m] / cnt) if cnt > 0 else np.nan
        out[o + na + m] = emax[m] if cnt > 0 else np.nan
    o += 2 * na
    for m in range(nm):
        out[o + m] = margin[m]
    o += nm
    for m in range(npk):
        out[o + m] = peak[m]


@numba.njit(parallel=True, **_JIT)
def run_batch(X0, P, uext, t0, dt, n_steps, stride, bound, sampled, mon_idx, mon_lo, mon_hi, mon_on,
              out_x, out_y, info):
    for b in numba.prange(P.shape[0]):
        run_one(X0[b], P[b], uext, t0, dt, n_steps, stride, bound, sampled, mon_idx, mon_lo[b], mon_hi[b], mon_on,
                out_x[b], out_y[b], info[b])


@numba.njit(parallel=True, **_JIT)
def run_batch_metrics(X0, P, uext, t0, dt, n_steps, t_from, bound, sampled, mon_idx, mon_lo, mon_hi, mon_on,
                      trans_idx, acc_idx, peak_idx, out):
    for b in numba.prange(P.shape[0]):
        run_metrics(X0[b], P[b], uext, t0, dt, n_steps, t_from, bound, sampled, mon_idx, mon_lo[b], mon_hi[b],
                    mon_on, trans_idx, acc_idx, peak_idx, out[b])


@numba.njit(**_JIT)
def rhs(t, x, P, uext):
    dx = np.zeros(NX)
    Y = np.zeros(NY)
    U = np.zeros(NU)
    evaluate_direct(t, x, P, uext, dx, Y, U)
    return dx, Y
'''
