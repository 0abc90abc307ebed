"""The lane-wise form of a compiled diagram: L scenarios at once, the scenarios innermost.

The same diagram, wiring and block order as the scalar step (``_Plan.source(key, lanes=True)``
generates it from the same code), with every array one axis wider: the state ``x`` is ``(NX, L)``,
the signals ``Y`` ``(NY, L)``, the parameters ``P`` ``(NP, L)``, the table of the functions of time
``TB`` ``(rows, NT, L)``. Each block's part of an evaluation (its inputs gathered, its ``out`` or
``rhs``) runs in a loop over the L lanes of its own, so that LLVM compiles every block that allows
it to SIMD code, four scenarios per AVX2 instruction, whatever the other blocks do (a quantizer's
table search, a loop of varying length, stays a scalar loop over the lanes and costs only its own
time). The blocks' kernels are compiled lane-wise (:func:`memsgyro_ctrl.kernels.vmath.lanewise`:
``exp`` and ``log`` without a call, lane forms substituted), from their own code.

The time loop (:data:`LANE_LOOPS`) is the scalar ``run_metrics`` of ``_loops.py`` lane by lane:
the same RK4 arithmetic in the same order, the same figures of merit; a lane whose run fails (the
funnel, a non-finite value, divergence) is reported at its step with the scalar module's
``check`` and computed on from its initial state, its figures frozen, while the others run to
the end. The results differ from the scalar engine's only where the lane-wise ``exp`` and ``log``
differ from the C library's (within 1 ulp).
"""

from __future__ import annotations

import re

__all__ = ["LANES", "LANE_LOOPS", "LaneCode", "lane_header", "lane_index", "lane_ok"]

#: The arrays of the generated evaluations that gain a lane axis (``uext``, the diagram's external
#: inputs, is shared by the lanes).
_LANE_ARRAYS = re.compile(r"\b(x|U|Y|P|dx|hbuf|xm|TB|mon_lo|mon_hi)\[([^\[\]]*)\]")


def lane_index(line: str) -> str:
    """A line of the scalar evaluation, indexed at lane ``l``: ``Y[3]`` -> ``Y[3, l]``,
    ``x[0:4]`` -> ``x[0:4, l]``, ``TB[ti, 2]`` -> ``TB[ti, 2, l]``."""
    return _LANE_ARRAYS.sub(lambda m: f"{m.group(1)}[{m.group(2)}, l]", line)


class LaneCode:
    """The lane-wise module's functions of one lane loop each, made from the scalar evaluation's lines.

    Every run of statements between two comments (a block's part: the generator opens each with a
    comment) or around a test of the mode (``if sampled:``, the same for every lane) becomes a call
    of a function of its own, compiled on its own (numba's type inference of one function holding
    every block's kernels twice took minutes), which loops over the lanes. The arrays it works on
    are rows of one workspace ``W`` of the constant width LANES, at offsets fixed in the code, the
    state ``x`` and its derivative ``dx`` included (every evaluation reads the stage state ``XS``
    and writes ``K2``: the time loop copies the state at a sample instant into ``XS`` first), so
    that LLVM knows how far apart the rows are and that no row a loop writes overlaps one it reads:
    it then vectorises a block with states without a test of overlap at run time. (With the offsets
    of ``x`` and ``dx`` as run-time arguments, LLVM gave up on every block that reads a state and
    writes a signal: "too many memory checks needed".) Two loops of the same text are one function.
    """

    def __init__(self, rows_p=frozenset(), interleave=None, passes=None):
        self.defs: list[str] = []
        #: ``{(block, role): (n, scratch)}``: the kernels that run as n lane passes
        #: (:func:`~memsgyro_ctrl.kernels.vmath.lane_passes`): their call becomes n loops over the
        #: lanes, pass j's ``k{block}_{role}_{j}`` called with the kernel's arguments and the rows
        #: ``SC[0:scratch]`` of the workspace (the statements before the call in the first loop, those
        #: after it in the last)
        self.passes = dict(passes or {})
        #: ``{(block, role): n}``: the kernels whose lane loops ask LLVM to interleave n vectors of
        #: scenarios (:func:`~memsgyro_ctrl.kernels.vmath.lane_interleave`); :attr:`interleaved`
        #: names the lane functions that call them, with their count
        self.interleave = dict(interleave or {})
        self.interleaved: dict[str, int] = {}
        self._by_body: dict[str, str] = {}
        #: the blocks whose kernels stay scalar code in the lanes (:func:`~memsgyro_ctrl.kernels.vmath.scalar_in_lanes`):
        #: their lane loops read each scenario's parameters as a contiguous row of ``PT`` (``P``
        #: transposed, behind it in the same buffer), not as a column of ``P`` strided by LANES. A
        #: table searched one scenario at a time costs about half as much so (a quantizer's: 10
        #: against 23 ns a call, measured).
        self.rows_p = frozenset(rows_p)

    def lines(self, lines: list[str], bind: dict[str, str]) -> list[str]:
        """The lane-wise body of a scalar evaluation's ``lines``; ``bind`` names the workspace's
        arrays that ``x`` and ``dx`` are (``{"x": "XS", "dx": "K2"}`` in the evaluations, ``X`` in
        the memory's update at a sample instant): constants of the code."""
        out: list[str] = []
        seg: list[tuple[int, str]] = []

        def flush():
            if seg:
                ind = seg[0][0]
                out.append(" " * ind + self._function([t for _, t in seg], bind))
                seg.clear()

        for line in lines:
            t = line.lstrip()
            ind = len(line) - len(t)
            if t.startswith(("#", "if ", "elif ")) or t == "else:":
                flush()
                out.append(line)
                continue
            if seg and seg[0][0] != ind:
                flush()
            seg.append((ind, t))
        flush()
        return out

    def _function(self, stmts: list[str], bind: dict[str, str]) -> str:
        body = [lane_index(t) for t in stmts]
        if {int(b) for t in stmts for b in re.findall(r"\bk(\d+)_", t)} & self.rows_p:
            body = [re.sub(r"\bP\[([^\[\]]*), l\]", r"PT[l, \1]", t) for t in body]
        used = sorted({m.group(1) for t in body for m in _LANE_ARRAYS.finditer(t)} |
                      ({"PT"} if any("PT[" in t for t in body) else set()) |
                      ({"TS"} if any(re.search(r"\bTS\[", t) for t in body) else set()))
        loops = [[]]
        for t in body:
            m = re.fullmatch(r"k(\d+)_(\w+)\((.*)\)", t)
            lp = self.passes.get((int(m.group(1)), m.group(2))) if m else None
            if lp is None:
                loops[-1].append(t)
                continue
            n, scratch = lp
            for j in range(n):
                if j:
                    loops.append([])
                loops[-1].append(f"k{m.group(1)}_{m.group(2)}_{j}({m.group(3)}, SC[0:{scratch}, l])")
            loops.append([])
        loops = [lp for lp in loops if lp]
        if any("SC[" in t for lp in loops for t in lp):
            used.append("SC")
        head = []
        for name in used:
            if name == "P":
                head.append("    P = numba.carray(Pp, (NP1, LANES))")
            elif name == "PT":
                head.append("    PT = numba.carray(at(Pp, NP1 * LANES), (LANES, NP1))")
            elif name == "TB":
                head.append("    TB = numba.carray(TBp, (2 * CH + 1, NT1, LANES))")
            elif name == "TS":  # lane 0's table, which every lane reads where fill_time flagged it shared
                head.append("    TS = numba.carray(at(TBp, TB_SIZE), (2 * CH + 1, NT1))")
            elif name == "x":  # the stage state, or the state at a sample instant
                head.append(f"    x = numba.carray(at(Wp, OFF_{bind['x']}), (ROWS_X, LANES))")
            elif name == "dx":
                head.append(f"    dx = numba.carray(at(Wp, OFF_{bind['dx']}), (ROWS_X, LANES))")
            else:
                arr = name.upper() if name not in ("U", "Y") else name
                head.append(f"    {name} = numba.carray(at(Wp, OFF_{arr}), (ROWS_{arr}, LANES))")
        text = "\n".join(head + [line for lp in loops for line in ["    for l in range(LANES):"]
                                  + ["        " + t for t in lp]])
        name = self._by_body.get(text)
        if name is None:
            name = f"lanes_{len(self._by_body)}"
            self._by_body[text] = name
            n = max((self.interleave.get((int(b), role), 1)
                     for t in stmts for b, role in re.findall(r"\bk(\d+)_(\w+)\(", t)), default=1)
            self.defs += ["", "", "@numba.njit(fastmath=set(LANE_FASTMATH), **_JIT)",
                          f"def {name}(t, Wp, Pp, TBp, ti, uext):", text]
            if n > 1:
                self.interleaved[name] = n
        return f"{name}(t, Wp, Pp, TBp, ti, uext)"


#: The arrays of the workspace W, in their order: the state and its initial value, the RK4 stages
#: (K2, the derivative every evaluation writes, and advance's two sums K3, K4), the stage state,
#: the signals and inputs, the held signals, the sampled memory, the lane passes' scratch.
_ROWS = ("X", "X0", "K2", "K3", "K4", "XS", "Y", "U", "HBUF", "XM", "SC")


def lane_header(plan, scratch: int = 0) -> list[str]:
    """The lane-wise module's constants: LANES and the workspace's layout (row offsets, sizes);
    ``scratch``, the rows of the lane passes' scratch ``SC`` (the most any kernel's passes use)."""
    rows = {"X": "NX1", "X0": "NX1", "K2": "NX1", "K3": "NX1", "K4": "NX1", "XS": "NX1",
            "Y": "NY1", "U": "NU1", "HBUF": "NH1", "XM": "NM1", "SC": "NSC1"}
    L = ["from memsgyro_ctrl.compiler._stack import at, copy_row, data_pointer", "",
         "#: Scenarios per group: the second axis of every lane array, a constant of the code (every row of",
         "#: the workspace is then at a known distance from the next: LLVM needs no test of overlap at run time)",
         f"LANES = {LANES}",
         "#: the blocks' lane loops let LLVM fuse a product and a sum into one multiply-add (one rounding",
         "#: instead of two: the lanes' numbers differ from the scalar engine's at the level of rounding);",
         "#: the time table, RK4's sums, the check and the figures of merit keep the scalar engine's arithmetic",
         f"LANE_FASTMATH = {sorted(LANE_FASTMATH)!r}",
         "#: the rows of the lane passes' scratch SC (kernels.vmath.lane_passes; never zero)",
         f"NSC1 = {max(int(scratch), 1)}",
         "# the workspace W (rows of LANES): each array's first row R_*, its rows ROWS_*, its offset OFF_*"]
    r = []
    for name in _ROWS:
        L.append(f"ROWS_{name} = {rows[name]}")
        L.append(f"R_{name} = " + (" + ".join(r) if r else "0"))
        L.append(f"OFF_{name} = R_{name} * LANES")
        r.append(f"ROWS_{name}")
    L += ["NWROWS = " + " + ".join(r), "",
          "# the time table's buffer: the lanes' own tables TB (rows, NT1, LANES), lane 0's TS (rows, NT1), and",
          "# per column SH, 1.0 where every lane has lane 0's table (then the lanes read TS, and TB is not written)",
          "TB_SIZE = (2 * CH + 1) * NT1 * LANES", "TS_SIZE = (2 * CH + 1) * NT1", "",
          "",
          '@numba.njit(inline="always", **_JIT)',
          "def shared(TBp, c):",
          '    """Whether column c of the time table is lane 0\'s for every lane (fill_time\'s flag SH)."""',
          "    return numba.carray(at(TBp, TB_SIZE + TS_SIZE), NT1)[c] != 0.0", ""]
    return L


def _tree_sum(terms: list[str]) -> str:
    """``terms`` summed as a balanced tree of parenthesised pairs: a chain of dependent additions
    ``log2(n)`` deep, not ``n`` (the sum of ``Y * 0.0`` is zero or NaN whatever its order)."""
    while len(terms) > 1:
        terms = [f"({terms[i]} + {terms[i + 1]})" if i + 1 < len(terms) else terms[i]
                 for i in range(0, len(terms), 2)]
    return terms[0]


def lane_ok(plan) -> list[str]:
    """``ok``, lane-wise: ``OK[l]`` is 1 when lane l's point passes the fast test of the scalar
    ``ok`` (every state within the bound, every signal finite, every enforced limit kept): one
    expression a lane, no branch and no store but the last, so that the loop vectorises. A signal's
    finiteness is read from ``Y * 0.0``, zero for a finite number and NaN otherwise, summed over the
    signals as a balanced tree (a product and a sum a signal, where a test of ``abs(Y) < inf`` with
    a select and the flag's store took three operations and a masked load and store).
    A lane that fails it is looked at by the scalar module's ``check``, which says what failed."""
    terms = [f"(abs(x[{j}, l]) <= bound)" for j in range(plan.nx)]
    if plan.ny:
        terms.append(f"({_tree_sum([f'Y[{k}, l] * 0.0' for k in range(plan.ny)])} == 0.0)")
    for m, (k, enforced) in enumerate(plan.mon):
        if enforced:
            terms += [f"(Y[{k}, l] > mon_lo[{m}, l])", f"(Y[{k}, l] < mon_hi[{m}, l])"]
    cond = "\n                & ".join(terms) if terms else "True"
    return ["", "", "@numba.njit(**_JIT)", "def ok(Wp, bound, mon_lo, mon_hi, OK):",
            "    x = numba.carray(at(Wp, OFF_X), (ROWS_X, LANES))",
            "    Y = numba.carray(at(Wp, OFF_Y), (ROWS_Y, LANES))",
            "    for l in range(LANES):",
            f"        OK[l] = 1.0 if ({cond}) else 0.0"]


#: Scenarios per group (the lane arrays' second axis).
LANES = 32
#: LLVM's fast-math flags of the blocks' lane loops: "contract" alone, the fusion of a product and a
#: sum into a multiply-add (about 8 % of a lane-step in both modes). No flag that assumes
#: away NaN or inf (the engine reports them), nor any that reassociates.
LANE_FASTMATH = frozenset({"contract"})

LANE_LOOPS = r'''

@numba.njit(**_JIT)
def advance(t, dt, Wp, Pp, TBp, ti, uext, sampled):
    # the scalar advance (_loops.py) lane by lane: the same arithmetic in the same order, on the
    # NX * LANES contiguous numbers of each array of the workspace; the derivative at the sample
    # instant (the scalar k1) is in K2, where every evaluation writes it
    n = NX * LANES
    x = numba.carray(at(Wp, OFF_X), n)
    k2 = numba.carray(at(Wp, OFF_K2), n)
    k3 = numba.carray(at(Wp, OFF_K3), n)
    k4 = numba.carray(at(Wp, OFF_K4), n)
    xs = numba.carray(at(Wp, OFF_XS), n)
    for i in range(n):
        k3[i] = k2[i]
        k4[i] = k2[i]
    for s in range(3):
        c = 0.5 if s < 2 else 1.0
        w = 2.0 if s < 2 else 1.0
        for i in range(n):
            xs[i] = x[i] + c * dt * k3[i]
        evaluate_inner(t + c * dt, Wp, Pp, TBp, ti + 1 if s < 2 else ti + 2, uext, sampled)
        for i in range(n):
            k4[i] += w * k2[i]
            k3[i] = k2[i]
    for i in range(n):
        x[i] += dt / 6.0 * k4[i]


@numba.njit(**_JIT)
def run_lanes_metrics(X0, P_in, uext, t0, dt, n_steps, t_from, bound, sampled, mon_idx, lo_in, hi_in, mon_on,
                      trans_idx, acc_idx, peak_idx, out):
    """run_metrics of the scalar module for up to LANES scenarios at once: X0 (n, NX), P_in (n, NP),
    lo_in/hi_in (n, nm), lane l's figures into out[l] (the scalar layout). Lanes n..LANES-1 run
    copies of scenario 0, not reported."""
    nl = X0.shape[0]
    if nl > LANES:
        raise ValueError("run_lanes_metrics runs at most LANES scenarios")
    L = LANES
    nm = mon_idx.shape[0]
    W = np.zeros((NWROWS, LANES))
    P = np.empty((2 * NP1, LANES))  # the parameters (NP1, LANES), then the same transposed, PT (LANES, NP1)
    TBUF = np.zeros(TB_SIZE + TS_SIZE + NT1)  # the time table: TB, TS and the flags SH (lane_header)
    # views of the buffer, not arrays made from its pointer: a view holds the buffer, which the loop
    # then keeps to its end (with only the pointer used, numba would free it after data_pointer)
    TB = TBUF[:TB_SIZE].reshape((2 * CH + 1, NT1, LANES))
    TS = TBUF[TB_SIZE:TB_SIZE + TS_SIZE].reshape((2 * CH + 1, NT1))
    SH = TBUF[TB_SIZE + TS_SIZE:]
    TU = np.zeros((2 * CH + 1, NT1))
    Wp = data_pointer(W)
    Pp = data_pointer(P)
    TBp = data_pointer(TB)
    nx = NX * LANES
    xa = numba.carray(at(Wp, OFF_X), nx)
    xs = numba.carray(at(Wp, OFF_XS), nx)
    mon_lo = np.empty((max(nm, 1), LANES))
    mon_hi = np.empty((max(nm, 1), LANES))
    for l in range(L):
        s = l if l < nl else 0
        for j in range(NX):
            W[R_X0 + j, l] = X0[s, j]
            W[R_X + j, l] = X0[s, j]
        for j in range(NP):
            P[j, l] = P_in[s, j]
        for m in range(nm):
            mon_lo[m, l] = lo_in[s, m]
            mon_hi[m, l] = hi_in[s, m]
    PT = numba.carray(at(Pp, NP1 * LANES), (LANES, NP1))
    for l in range(L):
        for j in range(NP1):
            PT[l, j] = P[j, l]
    OK = np.ones(LANES)
    xc = np.empty(NX1)
    yc = np.empty(NY1)
    loc = np.empty(max(nm, 1))
    hic = np.empty(max(nm, 1))
    na = acc_idx.shape[0]
    nt = trans_idx.shape[0]
    npk = peak_idx.shape[0]
    alive = np.ones(L, np.bool_)
    live = np.ones(L)
    n_alive = L
    cnt = np.zeros(L)  # a count, exact as a float
    mean = np.zeros((na, L))
    m2 = np.zeros((na, L))
    emax = np.zeros((na, L))
    margin = np.full((nm, L), np.inf)
    peak = np.zeros((npk, L))
    prev = np.zeros((nt, L))
    trans = np.zeros((nt, L))
    status = np.zeros(L, np.int64)
    where = np.zeros(L, np.int64)
    val = np.zeros(L)
    k_last = np.full(L, n_steps, np.int64)
    for k in range(n_steps + 1):
        t = t0 + k * dt
        ti = 2 * (k % CH)
        if NT > 0 and k % CH == 0:
            fill_time(t, 0.5 * dt, min(2 * CH, 2 * (n_steps - k)) + 1, P, TB, LANES, TS, TU, SH)
        for i in range(nx):  # every evaluation reads the stage state XS
            xs[i] = xa[i]
        evaluate_first(t, Wp, Pp, TBp, ti, uext)
        steady = t >= t_from - 1e-12
        # the figures of merit of the lanes still running (live[l] = 1), as run_metrics keeps them, in
        # selects rather than branches so that the loops vectorise
        if steady:
            for l in range(L):
                cnt[l] += live[l]
        for m in range(nm):
            r = R_Y + mon_idx[m]
            for l in range(L):
                v = W[r, l]
                a = mon_hi[m, l] - v
                b = v - mon_lo[m, l]
                mg = b if b < a else a  # min(a, b), as Python's (NaN when a is NaN)
                margin[m, l] = mg if (live[l] == 1.0) & (not mg >= margin[m, l]) else margin[m, l]  # NaN propagates
        for m in range(npk):
            r = R_Y + peak_idx[m]
            for l in range(L):
                au = abs(W[r, l])
                peak[m, l] = au if (live[l] == 1.0) & (not au <= peak[m, l]) else peak[m, l]
        if steady:
            for m in range(na):
                r = R_Y + acc_idx[m]
                for l in range(L):
                    on = live[l] == 1.0
                    e = W[r, l]
                    d = e - mean[m, l]
                    mu = mean[m, l] + d / cnt[l]
                    m2[m, l] = m2[m, l] + d * (e - mu) if on else m2[m, l]
                    mean[m, l] = mu if on else mean[m, l]
                    emax[m, l] = abs(e) if on & (not abs(e) <= emax[m, l]) else emax[m, l]
        ok(Wp, bound, mon_lo, mon_hi, OK)
        for l in range(L):
            if alive[l] and OK[l] == 0.0:
                for j in range(NX):
                    xc[j] = W[R_X + j, l]
                for j in range(NY):
                    yc[j] = W[R_Y + j, l]
                for m in range(nm):
                    loc[m] = mon_lo[m, l]
                    hic[m] = mon_hi[m, l]
                st, wh, vl = check(xc, yc, bound, mon_idx, loc, hic, mon_on)
                if st != 0:
                    status[l] = st
                    where[l] = wh
                    val[l] = vl
                    k_last[l] = k
                    alive[l] = False
                    live[l] = 0.0
                    n_alive -= 1
        if n_alive == 0 or k == n_steps:
            break
        for m in range(nt):
            r = R_Y + trans_idx[m]
            for l in range(L):
                q = W[r, l]
                on = live[l] == 1.0
                trans[m, l] += 1.0 if on & ((k == 0) | (q != prev[m, l])) else 0.0
                prev[m, l] = q if on else prev[m, l]
        for l in range(L):
            if not alive[l]:  # a failed lane goes on from its initial state: finite numbers, unused
                for j in range(NX):
                    W[R_X + j, l] = W[R_X0 + j, l]
        capture(t, Wp, Pp, TBp, ti, uext, sampled)
        if HAS_MEMORY:
            update(t, Wp, Pp, TBp, ti, uext)
        advance(t, dt, Wp, Pp, TBp, ti, uext, sampled)
    for l in range(nl):
        kl = k_last[l]
        c = cnt[l]
        out[l, 0] = status[l]
        out[l, 1] = kl if status[l] != 0 else -1
        out[l, 2] = where[l]
        out[l, 3] = val[l]
        out[l, 4] = kl + 1
        out[l, 5] = c
        o = 6
        for m in range(nt):
            out[l, o + m] = trans[m, l] if kl > 0 else 1.0
        o += nt
        for m in range(na):
            out[l, o + m] = math.sqrt(m2[m, l] / c) if c > 0 else np.nan
            out[l, o + na + m] = emax[m, l] if c > 0 else np.nan
        o += 2 * na
        for m in range(nm):
            out[l, o + m] = margin[m, l]
        o += nm
        for m in range(npk):
            out[l, o + m] = peak[m, l]


@numba.njit(parallel=True, **_JIT)
def run_batch_lanes_metrics(X0, P, uext, t0, dt, n_steps, t_from, bound, sampled, mon_idx, mon_lo, mon_hi, mon_on,
                            trans_idx, acc_idx, peak_idx, out):
    """The B scenarios of X0 (B, NX), P (B, NP) in groups of LANES, the groups on numba's threads."""
    B = P.shape[0]
    groups = (B + LANES - 1) // LANES
    for g in numba.prange(groups):
        lo = g * LANES
        hi = min(B, lo + LANES)
        run_lanes_metrics(X0[lo:hi], P[lo:hi], uext, t0, dt, n_steps, t_from, bound, sampled, mon_idx,
                          mon_lo[lo:hi], mon_hi[lo:hi], mon_on, trans_idx, acc_idx, peak_idx, out[lo:hi])
'''
