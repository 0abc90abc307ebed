"""The diagram compiler: one fused, numba-compiled step generated from a block diagram.

:func:`compile` reads a ``control.InterconnectedSystem`` whose blocks are
:class:`~memsgyro_ctrl.KernelBlock` s (the toolbox's or a user's own): its blocks, their
kernels and the connection map python-control built. It orders the blocks by their direct
feedthrough, reports an algebraic loop naming the blocks in it, and writes the source of one
module: evaluations of the diagram that call every block's ``out`` in that order, gathering each
block's inputs from the outputs they are wired to, and then every ``rhs`` (``evaluate_direct`` at
one point, ``evaluate_first`` at a sample instant, ``evaluate_inner`` at the inner RK4 stages with
only the blocks the state derivatives need); the RK4 time loops (``compiler/_loops.py``) around
them. The module is cached on disk by the diagram's structure
(the blocks' kernels and sizes, the wiring, the held signals), never by parameter values: a new
parameter value never recompiles.

Two modes share that one step (see :func:`memsgyro_ctrl.simulate`):

- ``"continuous"``: classical RK4 with a fixed step over the whole diagram;
- ``"sampled"``: the held signals (by default every output named ``u_q[...]``, the quantizer's)
  are computed at ``t_k = k dt`` and held over ``[t_k, t_k+1)`` while RK4 integrates the rest.

In both, the outputs of blocks with sampled memory are held over each step, the blocks of time
alone are read from a table of their values on the grid of stage times, and at the inner stages
only the blocks that some state derivative depends on are evaluated.

The same plan also writes the diagram's lane-wise module (``compiler/_lanes.py``,
:func:`lane_module`): 32 scenarios at once, each block in a loop over them that LLVM vectorises,
the kernels recompiled lane-wise from their own source (:mod:`memsgyro_ctrl.kernels.vmath`). It is
generated and compiled the first time a batch asks for it (``simulate_batch(..., lanes=True)``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
import tempfile
import threading

import control as ct
import numpy as np

from ..errors import ValidationError
from ..kernel_block import KernelBlock
from . import _registry
from ._lanes import LANE_LOOPS, LaneCode, lane_header, lane_ok
from ._loops import LOOPS

__all__ = ["AlgebraicLoopError", "CompiledDiagram", "UncompilableBlockError", "cache_dir", "compile"]

#: Bumped when the generated code changes shape (part of every structure key).
CODEGEN_VERSION = 11
#: Steps per chunk of the table of the blocks of time alone (a grid kernel restarts from its
#: direct formula at every chunk: its recurrence runs over at most 2 * TIME_CHUNK + 1 points).
TIME_CHUNK = 128


class UncompilableBlockError(ValidationError):
    """A block of the diagram carries no kernels (a plain python-control system)."""


class AlgebraicLoopError(ValidationError):
    """The diagram's direct feedthrough forms a cycle."""


def cache_dir() -> str:
    """Where generated modules (and numba's cache of them) live.

    ``$MEMSGYRO_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/memsgyro_ctrl`` (``~/.cache/memsgyro_ctrl``);
    a temporary directory if neither can be written.
    """
    base = os.environ.get("MEMSGYRO_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        base = os.path.join(xdg, "memsgyro_ctrl")
    path = os.path.join(base, f"compiled-v{CODEGEN_VERSION}")
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe-", delete=True):
            pass
        return path
    except OSError:
        path = os.path.join(tempfile.gettempdir(), f"memsgyro_ctrl-compiled-v{CODEGEN_VERSION}-{os.getuid()}")
        os.makedirs(path, exist_ok=True)
        return path


# ----------------------------------------------------------------------------- structure
def _blocks(system) -> list:
    if isinstance(system, KernelBlock):
        raise ValidationError("system", system, "a diagram (control.interconnect of blocks), not a single block",
                              hint="Wrap it: control.interconnect([blk], inplist=..., outlist=...).")
    if not isinstance(system, ct.InterconnectedSystem):
        raise ValidationError("system", type(system).__name__,
                              "a control.InterconnectedSystem of KernelBlocks (e.g. mg.build_closed_loop(cfg))")
    for b in system.syslist:
        if not isinstance(b, KernelBlock):
            kind = type(b).__name__
            raise UncompilableBlockError(
                f"block '{b.name}'", kind, "a KernelBlock (a block with numba kernels) to be compiled",
                hint=f"Block '{b.name}' is a plain {kind} without kernels: run the diagram with engine='control' "
                     "(python-control's solver), or make the block with mg.kernel_block(out, rhs, ...).")
    if system.dt not in (0, None):
        raise ValidationError("system.dt", system.dt, "0 (a continuous-time diagram)",
                              hint="A sampled controller is simulated with mode='sampled' on a continuous diagram.")
    return list(system.syslist)


def check_shared_params(system, blocks) -> None:
    """Refuse a diagram in which two blocks have a parameter of the same name with other values.

    python-control gives every block of an interconnected system the union of the blocks'
    ``params`` (the last block's value of a name wins): a user's block with a parameter named like
    one of the toolbox's (``width``, ``tau`` ...) would silently change the other block's value.
    """
    seen = {}
    for b in blocks:
        for name, value in b.params.items():
            if name in seen and not _same_value(seen[name][1], value):
                other = seen[name][0]
                raise ValidationError(
                    f"block '{b.name}'.params['{name}']", value,
                    f"the same value as block '{other}' has for '{name}' ({seen[name][1]!r}), or another name",
                    hint="python-control passes a diagram's parameters to every block, so two blocks cannot "
                         "have different values under one name: rename the parameter of your block.")
            seen.setdefault(name, (b.name, value))


def _same_value(a, b) -> bool:
    if a is b:
        return True
    try:
        return bool(np.array_equal(np.asarray(a, dtype=object), np.asarray(b, dtype=object)))
    except Exception:  # noqa: BLE001 - values that cannot be compared are different
        return False


def _order(system, blocks) -> list[int]:
    """Blocks in an order in which every feedthrough input is computed before it is read."""
    nb = len(blocks)
    out_owner = []
    for bi, b in enumerate(blocks):
        out_owner += [bi] * b.noutputs
    deps = {bi: set() for bi in range(nb)}
    via = {}
    for bi, b in enumerate(blocks):
        off = system.input_offset[bi]
        for j in b.feedthrough:
            for k in np.flatnonzero(system.connect_map[off + j]):
                src = out_owner[k]
                deps[bi].add(src)
                via.setdefault((src, bi), b.input_labels[j])
    order, done = [], set()
    while len(order) < nb:
        ready = [bi for bi in range(nb) if bi not in done and deps[bi] <= done]
        if not ready:
            cycle = _find_cycle({bi: deps[bi] - done for bi in range(nb) if bi not in done})
            names = [blocks[bi].name for bi in cycle]
            path = " -> ".join(f"{blocks[a].name} ({via[(a, b)]})" for a, b in zip(cycle, cycle[1:] + cycle[:1]))
            raise AlgebraicLoopError(
                "diagram", system.name, "free of algebraic loops",
                hint=f"The blocks {names} form an algebraic loop through their direct feedthrough: {path}. "
                     "Break it with a block whose output depends on its state only, or declare a block's "
                     "feedthrough= inputs precisely.")
        order.append(ready[0])
        done.add(ready[0])
    return order


def _find_cycle(deps: dict) -> list[int]:
    """One cycle of the dependency graph ``deps`` (node -> the nodes it needs), in flow order."""
    for start in sorted(deps):
        path, seen = [start], {start: 0}
        node = start
        while True:
            nxt = sorted(d for d in deps[node] if d in deps)
            if not nxt:
                break
            node = nxt[0]
            if node in seen:
                cyc = path[seen[node]:]
                return cyc[::-1]  # deps point backwards along the flow
            seen[node] = len(path)
            path.append(node)
    return sorted(deps)


def _default_hold(system, blocks) -> tuple:
    names = []
    for b in blocks:
        names += [f"{b.name}.{s}" for s in b.output_labels if s.startswith("u_q[")]
    return tuple(names)


def _resolve_signals(system, blocks, names, what: str) -> list[int]:
    """Global output indices of signal names (bare ``u_q[0]`` when unique, or ``block.u_q[0]``)."""
    qualified, bare = {}, {}
    k = 0
    for b in blocks:
        for s in b.output_labels:
            qualified[f"{b.name}.{s}"] = k
            bare.setdefault(s, []).append(k)
            k += 1
    out = []
    for n in names:
        if n in qualified:
            out.append(qualified[n])
        elif n in bare and len(bare[n]) == 1:
            out.append(bare[n][0])
        elif n in bare:
            raise ValidationError(what, n, "a signal name that one block outputs",
                                  hint=f"Several blocks output '{n}': say which, as 'block.{n}'.")
        else:
            raise ValidationError(what, n, f"an output signal of the diagram {sorted(bare)[:30]}")
    return out


def _fmt(c: float) -> str:
    return repr(float(c))


def _gather(system, gi: int, nsub_out: int) -> str:
    """The expression of subsystem input ``gi`` from the outputs ``Y`` and external inputs ``uext``."""
    terms = []
    for k in np.flatnonzero(system.connect_map[gi]):
        terms.append((system.connect_map[gi, k], f"Y[{k}]"))
    for m in np.flatnonzero(system.input_map[gi]):
        terms.append((system.input_map[gi, m], f"uext[{m}]"))
    if not terms:
        return "0.0"
    parts = []
    for c, ref in terms:
        if c == 1.0:
            parts.append(ref)
        elif c == -1.0:
            parts.append(f"-{ref}")
        else:
            parts.append(f"{_fmt(c)} * {ref}")
    expr = " + ".join(parts).replace("+ -", "- ")
    return expr


class _Plan:
    """Everything the generated code depends on, computed once from the diagram."""

    def __init__(self, system, hold):
        blocks = _blocks(system)
        check_shared_params(system, blocks)
        self.blocks = blocks
        self.order = _order(system, blocks)
        self.nx = system.nstates
        self.ny = sum(b.noutputs for b in blocks)
        self.nu = sum(b.ninputs for b in blocks)
        self.next = system.ninputs
        self.p_off, off = [], 0
        for b in blocks:
            self.p_off.append(off)
            off += len(b.record.pack())
        self.np = off
        hold = _default_hold(system, blocks) if hold is None else tuple(hold)
        self.hold_names = hold
        self.hold_idx = _resolve_signals(system, blocks, hold, "hold")
        # outputs of blocks with sampled memory: held over every step, in both modes
        self.mem_blocks = [bi for bi, b in enumerate(blocks) if b.has_memory]
        self.mem_hold_idx = [k for bi in self.mem_blocks
                             for k in range(system.output_offset[bi], system.output_offset[bi] + blocks[bi].noutputs)]
        self.slots = list(dict.fromkeys(list(self.hold_idx) + self.mem_hold_idx))
        # blocks of time alone: evaluated on the grid of stage times into a table (their columns)
        self.time_blocks = [bi for bi, b in enumerate(blocks) if b.time_only]
        self.t_col, c = {}, 0
        for bi in self.time_blocks:
            self.t_col[bi] = c
            c += blocks[bi].noutputs
        self.nt = c
        # the limited outputs (their indices are structure: the names a block's limits give)
        self.mon = []
        for bi, b in enumerate(blocks):
            i, _, _ = b.limit_arrays(b.record.pack())
            self.mon += [(int(k) + system.output_offset[bi], b.enforce_limits) for k in i]
        self.y_off = list(system.output_offset)
        self.u_off = list(system.input_offset)
        self.x_off = list(system.state_offset)
        self.system = system

    def inner_live(self, held: set) -> list:
        """Per block: what of its ``out`` the inner RK4 stages need when the signals ``held`` are held.

        ``"full"`` (its ``out``), ``"partial"`` (its ``partial`` kernel: every output needed is one
        of those it writes) or None (nothing). Needed are the outputs that the state derivatives
        depend on, through the wiring, short of a held signal (its value comes from the sample
        instant): every input of a block with continuous states (its ``rhs`` reads them all, and
        all its own outputs in the six-argument form), and every input that a needed ``out`` (or
        ``partial``) reads.
        """
        s, blocks = self.system, self.blocks
        owner, local = [], []
        for bi, b in enumerate(blocks):
            owner += [bi] * b.noutputs
            local += list(range(b.noutputs))
        needed = [set() for _ in blocks]
        mode = [None] * len(blocks)
        todo = []

        def need(bi, outs):
            new = set(outs) - needed[bi]
            if new:
                needed[bi] |= new
                todo.append(bi)

        def reads(bi, inputs):
            for j in inputs:
                for k in np.flatnonzero(s.connect_map[self.u_off[bi] + j]):
                    if k not in held:
                        need(owner[k], [local[k]])

        for bi, b in enumerate(blocks):
            if b.nstates and not b.has_memory:
                if b.rhs_reads_outputs:
                    need(bi, range(b.noutputs))
                reads(bi, range(b.ninputs))
        while todo:
            bi = todo.pop()
            b = blocks[bi]
            m = "partial" if b.partial_kernel is not None and needed[bi] <= set(b.partial_outputs) else "full"
            if m != mode[bi]:
                mode[bi] = m
                reads(bi, b.partial_feedthrough if m == "partial" else b.feedthrough)
        return mode

    def _lane_fill_time(self) -> list[str]:
        """The body of the lane-wise ``fill_time``: each block of time alone for lane 0 into the
        table ``TS``; if every lane has lane 0's parameters of the block, its columns of ``SH`` say so
        (1.0) and the lanes read ``TS`` (``shared``), else (0.0) every lane's table is written into
        ``TB``: by the grid kernel's lane-wise form for all the lanes at once if it has one
        (:func:`~memsgyro_ctrl.kernels.vmath.grid_lane_form`; the disturbance's of a Monte Carlo run:
        the whole refill, timed alone, 24 ns a lane-step by calls lane by lane, 5 with the form and the
        shared columns), else lane by lane, ``TS`` for
        a lane with lane 0's parameters and its own table (into ``TU``) for the others. (Copying
        lane 0's table into every lane of ``TB``, the time table's 790 kB a chunk of a group, cost
        9 ns a lane-step.)"""
        F = []
        for bi in self.time_blocks:
            b = self.blocks[bi]
            c0, c1 = self.t_col[bi], self.t_col[bi] + b.noutputs
            p0, p1 = self.p_off[bi], self.p_off[bi] + len(b.record.pack())

            def comp(lane, dst, bi=bi, b=b, c0=c0, c1=c1, p0=p0, p1=p1):
                if b.grid_kernel is not None:
                    return [f"k{bi}_grid(t0, h, n, P[{p0}:{p1}, {lane}], {dst}[0:n, {c0}:{c1}])"]
                return ["for i in range(n):",
                        f"    k{bi}_out(t0 + i * h, P[0:0, 0], P[0:0, 0], P[{p0}:{p1}, {lane}], {dst}[i, {c0}:{c1}])"]

            F.append(f"    # {b.name}: lane 0's table; the others' where a lane has other parameters of the block")
            F += ["    " + line for line in comp("0", "TS")]
            F += ["    same = True", "    for l in range(1, L):", f"        for j in range({p0}, {p1}):",
                  "            same &= P[j, l] == P[j, 0]", f"    for c in range({c0}, {c1}):",
                  "        SH[c] = 1.0 if same else 0.0", "    if not same:"]
            if _grid_lanes(b) is not None:
                F += [f"        YL = np.empty((n, {b.noutputs}, L))",
                      f"        k{bi}_grid_lanes(t0, h, n, P[{p0}:{p1}], YL)  # every lane at once",
                      "        for i in range(n):", f"            for c in range({b.noutputs}):",
                      f"                copy_row(YL[i, c], TB[i, {c0} + c])"]
                continue
            F += ["        for l in range(L):", "            own = False", f"            for j in range({p0}, {p1}):",
                  "                own |= P[j, l] != P[j, 0]", "            if own:"]
            F += ["                " + line for line in comp("l", "TU")]
            F += ["                for i in range(n):", f"                    for c in range({c0}, {c1}):",
                  "                        TB[i, c, l] = TU[i, c]", "            else:",
                  "                for i in range(n):", f"                    for c in range({c0}, {c1}):",
                  "                        TB[i, c, l] = TS[i, c]"]
        return F

    def key(self) -> str:
        s = self.system
        parts = [CODEGEN_VERSION, self.order, self.hold_idx, self.mem_hold_idx, s.connect_map.tobytes(),
                 s.input_map.tobytes(),
                 s.connect_map.shape, s.input_map.shape]
        parts += [b.structure_key() for b in self.blocks]
        return hashlib.sha256(repr(parts).encode()).hexdigest()[:24]

    # -- code --------------------------------------------------------------------------
    def source(self, key: str, lanes: bool = False, rows_p=frozenset(), interleave=None, passes=None) -> str:
        """The generated module's text; with ``lanes``, the lane-wise module (``compiler/_lanes.py``):
        the same evaluations of the diagram over L scenarios at once, each block in a loop of its own
        (``rows_p``: the blocks whose kernels stay scalar there; ``interleave``, ``{(block, role):
        n}``: the kernels whose lane loops interleave n vectors; ``passes``, ``{(block, role):
        (n, scratch)}``: the kernels run as n lane passes; :class:`~._lanes.LaneCode`, and
        :func:`lane_source`, which finds them)."""
        passes = dict(passes or {})
        s, blocks = self.system, self.blocks
        sampled_held = set(self.hold_idx)
        mem_held = set(self.mem_hold_idx)
        hslot = {k: m for m, k in enumerate(self.slots)}
        what = "lane-wise step" if lanes else "step"
        L = [f"# The compiled {what} of a memsgyro_ctrl diagram (structure {key}), generated by",
             "# memsgyro_ctrl.compiler from the diagram's blocks and wiring. Regenerated, never edited.",
             "import math", "", "import numba", "import numpy as np", "",
             "from memsgyro_ctrl.compiler._registry import get as _get",
             "from memsgyro_ctrl.compiler._stack import stack_copy, stack_empty, stack_zeros", "",
             '_JIT = dict(cache=True, nogil=True, error_model="numpy")',
             f"NX, NY, NU, NH = {self.nx}, {self.ny}, {self.nu}, {len(self.slots)}",
             f"NM, NP = {max([blocks[bi].nstates for bi in self.mem_blocks] or [0])}, {self.np}",
             "# the sizes of the loops' scratch arrays (never zero)",
             "NX1, NY1, NU1, NH1, NM1, NP1 = (max(n, 1) for n in (NX, NY, NU, NH, NM, NP))",
             "# outputs of the blocks of time alone, tabulated over chunks of CH steps",
             f"NT, CH = {self.nt}, {TIME_CHUNK}", "NT1 = max(NT, 1)", ""]
        suffix = ":lanes" if lanes else ""
        if lanes:
            L += [f"from memsgyro_ctrl_compiled_{key} import check  # the scalar module's detailed check", ""]
        for bi, b in enumerate(blocks):
            L.append(f"k{bi}_out = _get({key!r}, {bi}, 'out{suffix}')  # block '{b.name}' ({b.kind})")
            for role in ("rhs", "init", "update", "grid", "partial"):
                if getattr(b, f"{role}_kernel") is not None and not (lanes and role == "init"):
                    L.append(f"k{bi}_{role} = _get({key!r}, {bi}, '{role}{suffix}')")
            for role in ("out", "rhs", "update", "partial"):
                if lanes and (bi, role) in passes:
                    L += [f"k{bi}_{role}_{j} = _get({key!r}, {bi}, '{role}:lanes:{j}')  # lane pass {j}"
                          for j in range(passes[(bi, role)][0])]
            if lanes and _grid_lanes(b) is not None:
                L.append(f"k{bi}_grid_lanes = _get({key!r}, {bi}, 'grid_lanes')  # every lane at once")

        def sl(a, n):
            return f"{a}:{a + n}"

        def args(bi, b):
            return (f"x[{sl(self.x_off[bi], b.nstates)}], U[{sl(self.u_off[bi], b.ninputs)}], "
                    f"P[{sl(self.p_off[bi], len(b.record.pack()))}]")

        def gather(bi, b, locals_):
            out = []
            for j in locals_:
                gi = self.u_off[bi] + j
                out.append(f"U[{gi}] = {_gather(s, gi, self.ny)}")
            return out

        live_c = self.inner_live(mem_held)
        live_s = self.inner_live(mem_held | sampled_held)

        def inner_body(bi, b, m, body, ysl):
            """A block's lines at the inner stages for its liveness ``m``, and the inputs they gather."""
            if m == "partial" and bi not in self.t_col:
                return (gather(bi, b, b.partial_feedthrough)
                        + [f"k{bi}_partial(t, {args(bi, b)}, {ysl})"]), set(b.partial_feedthrough)
            if m is not None:
                return body, set(b.feedthrough)
            return [], set()

        def gen_evaluate(variant):
            """One of the three evaluations of the diagram, as source lines.

            ``"direct"``: every block's ``out`` at ``t`` (python-control's view; the initial
            state and ``rhs``). ``"first"``: the first RK4 stage at a sample instant, every block,
            the functions of time alone from row ``ti`` of the table. ``"inner"``: the inner
            stages, only the blocks the state derivatives need, the held signals from ``hbuf``.
            """
            sig = {"direct": "evaluate_direct(t, x, P, uext, dx, Y, U)",
                   "first": "evaluate_first(t, x, P, uext, dx, Y, U, TB, ti)",
                   "inner": "evaluate_inner(t, x, P, uext, dx, Y, U, sampled, hbuf, TB, ti)"}[variant]
            if lanes:
                sig = f"evaluate_{variant}(t, Wp, Pp, TBp, ti, uext" + (", sampled)" if variant == "inner" else ")")
            E = ["", "", '@numba.njit(inline="always", **_JIT)', f"def {sig}:"]
            gathered = {bi: set() for bi in range(len(blocks))}
            for bi in self.order:
                b = blocks[bi]
                outs = range(self.y_off[bi], self.y_off[bi] + b.noutputs)
                ysl = f"Y[{sl(self.y_off[bi], b.noutputs)}]"
                body = gather(bi, b, b.feedthrough) + [f"k{bi}_out(t, {args(bi, b)}, {ysl})"]
                if bi in self.t_col and variant != "direct":  # a block of time alone: its row of the table
                    c0, y0 = self.t_col[bi], self.y_off[bi]
                    body = [f"Y[{y0 + j}] = TB[ti, {c0 + j}]" for j in range(b.noutputs)]
                    if lanes:  # lane 0's row for every lane where fill_time found no lane of other parameters
                        body = ([f"if shared(TBp, {c0}):"] + [f"    Y[{y0 + j}] = TS[ti, {c0 + j}]"
                                                             for j in range(b.noutputs)]
                                + ["else:"] + ["    " + line for line in body])
                gathered[bi] |= set(b.feedthrough)
                if variant != "inner":
                    E.append(f"    # {b.name} ({b.kind})")
                    E += ["    " + line for line in body]
                    continue
                mem = [k for k in outs if k in mem_held]
                smp = [k for k in outs if k in sampled_held and k not in mem_held]
                subst = [f"Y[{k}] = hbuf[{hslot[k]}]" for k in mem]
                if smp:
                    subst += ["if sampled:"] + [f"    Y[{k}] = hbuf[{hslot[k]}]" for k in smp]

                mc, ms = live_c[bi], live_s[bi]
                bc, gc = inner_body(bi, b, mc, body, ysl)
                bs, gs = inner_body(bi, b, ms, body, ysl)
                what = {"full": "out", "partial": "partial out", None: "nothing"}
                if mc == ms:
                    gathered[bi] = gc  # (replaces the union above: the inner stages gather only these)
                    E.append(f"    # {b.name} ({b.kind})" + ("" if mc == "full" else f": {what[mc]} at the inner stages"))
                    E += ["    " + line for line in bc + subst]
                else:
                    gathered[bi] = gc & gs
                    E.append(f"    # {b.name} ({b.kind}): {what[mc]} at the inner stages of the continuous mode, "
                             f"{what[ms]} in the sampled mode")
                    if not bs:
                        E.append("    if not sampled:")
                        E += ["        " + line for line in bc]
                    else:
                        E.append("    if sampled:")
                        E += ["        " + line for line in bs]
                        if bc:
                            E.append("    else:")
                            E += ["        " + line for line in bc]
                    E += ["    " + line for line in subst]
            for bi, b in enumerate(blocks):
                if b.nstates == 0:
                    continue
                dsl = f"dx[{sl(self.x_off[bi], b.nstates)}]"
                if b.has_memory:
                    E.append(f"    # {b.name}: sampled memory, constant between samples")
                    E.append(f"    {dsl} = 0.0")
                    continue
                rest = [j for j in range(b.ninputs) if j not in gathered[bi]]
                E.append(f"    # {b.name}: state derivative")
                E += ["    " + line for line in gather(bi, b, rest)]
                if b.rhs_reads_outputs:
                    E.append(f"    k{bi}_rhs(t, {args(bi, b)}, Y[{sl(self.y_off[bi], b.noutputs)}], {dsl})")
                else:
                    E.append(f"    k{bi}_rhs(t, {args(bi, b)}, {dsl})")
            if len(E) == 4:
                E.append("    pass")
            if lanes:
                bind = {"x": "XS", "dx": "K2"}  # both evaluations: the stage state, its derivative
                return ["", "", "@numba.njit(**_JIT)", f"def {sig}:"] + lc.lines(E[4:], bind)
            return E

        lc = LaneCode(rows_p, interleave, passes)
        if lanes:
            L += lane_header(self, max((sc for _, sc in passes.values()), default=0))
        for variant in ("first", "inner") if lanes else ("direct", "first", "inner"):
            L += gen_evaluate(variant)
        if lanes:
            L += lane_ok(self)
        else:
            # ok: the accepted point's fast check, index by constant index (check() says what failed)
            L += ["", "", '@numba.njit(inline="always", **_JIT)', "def ok(x, Y, bound, mon_lo, mon_hi):",
                  "    bad = False"]
            L += [f"    bad |= not abs(x[{j}]) <= bound" for j in range(self.nx)]
            L += [f"    bad |= not abs(Y[{k}]) < math.inf" for k in range(self.ny)]
            L += [f"    bad |= not (Y[{k}] > mon_lo[{m}] and Y[{k}] < mon_hi[{m}])"
                  for m, (k, enforced) in enumerate(self.mon) if enforced]
            L += ["    return not bad"]
            # record_y: the signals into row rec of out_y
            L += ["", "", '@numba.njit(inline="always", **_JIT)', "def record_y(Y, out_y, rec):"]
            L += [f"    out_y[rec, {k}] = Y[{k}]" for k in range(self.ny)] or ["    pass"]
            # mirror: the signals copied, index by constant index, for the loops' checks and records,
            # which index by variables; Y itself is then indexed only by constants (LLVM keeps its
            # elements in registers, drops the stores nothing reads, and keeps them across calls of exp)
            L += ["", "", '@numba.njit(inline="always", **_JIT)', "def mirror(Y, Yr):"]
            L += [f"    Yr[{k}] = Y[{k}]" for k in range(self.ny)] or ["    pass"]
        lane_arg = ", L" if lanes else ""
        # capture: the held signals at a sample instant (the memory blocks' outputs always)
        L += (["", "", "@numba.njit(**_JIT)", "def capture(t, Wp, Pp, TBp, ti, uext, sampled):"] if lanes else
              ["", "", '@numba.njit(inline="always", **_JIT)', "def capture(Y, hbuf, sampled):"])
        C = [f"    hbuf[{hslot[k]}] = Y[{k}]" for k in self.mem_hold_idx]
        only_sampled = [k for k in self.hold_idx if k not in mem_held]
        if only_sampled:
            C.append("    if sampled:")
            C += [f"        hbuf[{hslot[k]}] = Y[{k}]" for k in only_sampled]
        L += (lc.lines(C, {"x": "X", "dx": "K2"}) if lanes else C) or ["    pass"]
        # update: the sampled memory after the sample instant, from the outputs and inputs at it
        L += (["", "", "@numba.njit(**_JIT)", "def update(t, Wp, Pp, TBp, ti, uext):"] if lanes else
              ["", "", '@numba.njit(inline="always", **_JIT)', "def update(t, x, P, uext, Y, U, xm):"])
        M = []
        for bi in self.mem_blocks:
            b = blocks[bi]
            M.append(f"    # {b.name} ({b.kind}): memory after the sample")
            M += ["    " + line for line in gather(bi, b, [j for j in range(b.ninputs) if j not in b.feedthrough])]
            M.append(f"    k{bi}_update(t, {args(bi, b)}, Y[{sl(self.y_off[bi], b.noutputs)}], xm[0:{b.nstates}])")
            M.append(f"    x[{sl(self.x_off[bi], b.nstates)}] = xm[0:{b.nstates}]")
        L += (lc.lines(M, {"x": "X", "dx": "K2"}) if lanes else M) or ["    pass"]
        L.append(f"\n\nHAS_MEMORY = {bool(self.mem_blocks)}")
        # fill_time: the outputs of the blocks of time alone at t0 + i h, i < n, into the rows of TB
        L += ["", "", '@numba.njit(inline="always", **_JIT)', f"def fill_time(t0, h, n, P, TB{lane_arg}):"]
        F = []
        for bi in self.time_blocks:
            b = blocks[bi]
            c0 = self.t_col[bi]
            psl = f"P[{sl(self.p_off[bi], len(b.record.pack()))}]"
            tsl = f"{c0}:{c0 + b.noutputs}"
            if b.grid_kernel is not None:
                F.append(f"    k{bi}_grid(t0, h, n, {psl}, TB[0:n, {tsl}])  # {b.name}: its own recurrence")
            else:
                F += [f"    for i in range(n):  # {b.name}: out at each time",
                      f"        k{bi}_out(t0 + i * h, P[0:0], P[0:0], {psl}, TB[i, {tsl}])"]
        if lanes:
            L[-1] = L[-1].replace("(t0, h, n, P, TB, L):", "(t0, h, n, P, TB, L, TS, TU, SH):")
            F = self._lane_fill_time()
        L += F or ["    pass"]
        if lanes:
            L += lc.defs
            L += ["", "", "#: the lane functions compiled with LLVM's loop vectoriser interleaving this many vectors of",
                  "#: scenarios (compile_interleaved, before any call: the loops that call them then link this code)",
                  f"INTERLEAVE = {dict(sorted(lc.interleaved.items(), key=lambda kv: int(kv[0][6:])))!r}"]
            L.append(LANE_LOOPS)
            return "\n".join(L) + "\n"
        # initialize: every output, then every input, then the init kernels
        L += ["", "", "@numba.njit(**_JIT)", "def initialize(t, x, P, uext):",
              "    Y = np.zeros(NY)", "    U = np.zeros(NU)", "    dx = np.zeros(NX)",
              "    evaluate_direct(t, x, P, uext, dx, Y, U)"]
        for bi, b in enumerate(blocks):
            if b.init_kernel is None:
                continue
            L += ["    " + line for line in gather(bi, b, range(b.ninputs))]
            L.append(f"    k{bi}_init(t, U[{sl(self.u_off[bi], b.ninputs)}], "
                     f"P[{sl(self.p_off[bi], len(b.record.pack()))}], x[{sl(self.x_off[bi], b.nstates)}])")
        L.append("    return Y")
        L.append(LOOPS)
        return "\n".join(L) + "\n"


# ----------------------------------------------------------------------------- the compiled diagram
class CompiledDiagram:
    """A diagram compiled into one step: what :func:`memsgyro_ctrl.simulate` runs.

    Attributes
    ----------
    system : control.InterconnectedSystem
        The diagram it was compiled from.
    key : str
        Its structure key (the name of the generated module and of its cache).
    state_labels : list of str
        python-control's state labels of the diagram, in the state vector's order.
    state_names : list of str
        The blocks' own state names (``x_p[0]``, ``W[1]`` ...), the same order.
    signal_labels : list of str
        ``block.signal`` for every block output, in the order of the engine's signal vector.
    signal_names : list of str
        The bare signal name where one block outputs it, else ``block.signal``.
    hold : tuple of str
        The signals held over each sample in ``mode="sampled"``.
    """

    def __init__(self, plan: _Plan, key: str, module):
        self.plan = plan
        self.key = key
        self.module = module
        self.system = plan.system
        blocks = plan.blocks
        self.blocks = blocks
        self.state_labels = list(self.system.state_labels)
        self.state_names = [s for b in blocks for s in b.state_labels]
        self.signal_labels = [f"{b.name}.{s}" for b in blocks for s in b.output_labels]
        bare = [s for b in blocks for s in b.output_labels]
        counts = {s: bare.count(s) for s in bare}
        self.signal_names = [s if counts[s] == 1 else q for s, q in zip(bare, self.signal_labels)]
        self.hold = tuple(self.signal_names[k] for k in plan.hold_idx)
        self.nx, self.ny, self.np = plan.nx, plan.ny, plan.np
        self.ninputs = plan.next
        self.block_order = [blocks[i].name for i in plan.order]

    def __repr__(self):
        return (f"<CompiledDiagram {self.system.name!r}: {len(self.blocks)} blocks in order {self.block_order}, "
                f"{self.nx} states, {self.ny} signals, hold={list(self.hold)}, key={self.key}>")

    # -- parameters ----------------------------------------------------------------------
    def pack(self, params: dict | None = None) -> np.ndarray:
        """The parameter vector ``P`` as python-control would see the diagram's parameters.

        Each block gets its own ``params`` updated by the diagram's ``params`` and then by
        ``params`` (python-control's order of precedence), through the block's record.
        """
        if params is not None and not isinstance(params, dict):
            raise ValidationError("params", params, "a dict of parameter names to values, or None")
        parts = []
        glob = self.system.params
        for b in self.blocks:
            eff = dict(b.params)
            eff.update(glob)
            if params:
                eff.update(params)
            parts.append(b.record.pack(eff))
        if params:
            known = {n for b in self.blocks for n in b.record.names}
            unknown = sorted(set(params) - known)
            if unknown:
                raise ValidationError("params", unknown[0], f"a parameter of one of the blocks {sorted(known)}")
        return np.concatenate(parts) if parts else np.zeros(0)

    def pack_config(self, cfg) -> np.ndarray:
        """``P`` of another configuration: the toolbox's blocks read ``cfg``, a user's blocks keep theirs."""
        parts = []
        for b in self.blocks:
            rec = b.record
            parts.append(rec.pack_config(cfg) if hasattr(rec, "pack_config") else rec.pack())
        P = np.concatenate(parts) if parts else np.zeros(0)
        if P.size != self.np:
            raise ValidationError("cfg", getattr(cfg, "name", cfg), f"a configuration of this diagram's structure "
                                  f"({self.np} parameters, got {P.size})",
                                  hint="A batch runs one structure: every configuration must have the same n_nodes.")
        return P

    def limits(self, P: np.ndarray):
        """``(signal index, lo, hi, enforced)`` arrays of every limited output for ``P``."""
        idx, lo, hi, on = [], [], [], []
        ends = list(self.plan.p_off[1:]) + [self.np]
        for bi, b in enumerate(self.blocks):
            if b.limits is None:  # no limited output (a batch calls this once a scenario)
                continue
            i, a, c = b.limit_arrays(P[self.plan.p_off[bi]:ends[bi]])
            idx += list(i + self.plan.y_off[bi])
            lo += list(a)
            hi += list(c)
            on += [b.enforce_limits] * len(i)
        if [int(k) for k in idx] != [k for k, _ in self.plan.mon]:
            names = [self.plan.blocks[bi].name for bi in range(len(self.blocks)) if self.blocks[bi].limits]
            raise ValidationError("limits", [self.signal_labels[int(k)] for k in idx],
                                  f"the outputs {[self.signal_labels[k] for k, _ in self.plan.mon]} "
                                  "(the outputs a block's limits(p) names are structure: the same for every p)",
                                  hint=f"blocks with limits: {names}")
        return (np.array(idx, np.int64), np.array(lo, float), np.array(hi, float), np.array(on, np.bool_))

    def x0(self, P: np.ndarray | None = None, t0: float = 0.0, cfg=None, x0=None) -> np.ndarray:
        """The initial state: each block's ``x0`` (of ``cfg`` for the toolbox's blocks when given),
        then the blocks' ``init`` kernels (``abar(0) = alpha(0)``) at ``t0``.

        ``x0`` a dict (by state label or state name) sets those states first, the init kernels see
        them and they are kept as given; ``x0`` an array is the whole state, used as given.
        """
        P = self.pack() if P is None else P
        parts = []
        for b in self.blocks:
            if cfg is not None and getattr(b, "x0_of", None) is not None:
                parts.append(b.x0_of(cfg))
            else:
                parts.append(b.x0_default)
        base = np.concatenate(parts) if parts else np.zeros(0)
        if x0 is not None and not isinstance(x0, dict):  # a whole state, used as given
            return np.ascontiguousarray(state_vector_of(x0, base, self.state_labels, self.state_names)).copy()
        x = np.ascontiguousarray(state_vector_of(x0 or {}, base, self.state_labels, self.state_names)).copy()
        given = x.copy()
        self.module.initialize(float(t0), x, P, np.zeros(max(self.ninputs, 0)))
        for n in x0 or {}:  # a state named in x0 is kept as given; the init kernels saw it
            k = self.state_labels.index(n) if n in self.state_labels else self.state_names.index(n)
            x[k] = given[k]
        return x

    # -- evaluation ------------------------------------------------------------------------
    def rhs(self, t: float, x, P: np.ndarray | None = None, u=None) -> np.ndarray:
        """The diagram's state derivative at ``(t, x)`` (python-control's ``sys._rhs``)."""
        return self._eval(t, x, P, u)[0]

    def signals(self, t: float, x, P: np.ndarray | None = None, u=None) -> np.ndarray:
        """Every block output at ``(t, x)``, in the order of :attr:`signal_labels`."""
        return self._eval(t, x, P, u)[1]

    def _eval(self, t, x, P, u):
        P = self.pack() if P is None else P
        x = np.ascontiguousarray(x, dtype=float).reshape(-1)
        if x.size != self.nx:
            raise ValidationError("x", f"array of {x.size}", f"{self.nx} states")
        uext = np.zeros(self.ninputs) if u is None else np.ascontiguousarray(u, dtype=float).reshape(-1)
        return self.module.rhs(float(t), x, P, uext)

    def lanes_accept(self, P: np.ndarray) -> np.ndarray:
        """Per row of ``P`` (B x np): whether every block's kernels hold in their lane-wise form for
        it (each block's ``lanes_ok``), so that the lane-wise engine may run that scenario."""
        P = np.atleast_2d(P)
        ok = np.ones(P.shape[0], dtype=bool)
        for bi, b in enumerate(self.blocks):
            if getattr(b, "lanes_ok", None) is None:
                continue
            n = len(b.record.pack())
            off = self.plan.p_off[bi]
            ok &= np.array([bool(b.lanes_ok(P[r, off:off + n])) for r in range(P.shape[0])], dtype=bool)
        return ok

    def signal_index(self, names) -> list[int]:
        """Indices of signals in the engine's signal vector."""
        return _resolve_signals(self.system, self.blocks, names, "signal")


def state_vector_of(x0, base, state_labels, state_names) -> np.ndarray:
    """An initial state from ``x0``: an array in the order of ``state_labels``, or a dict by state
    label or by a block's own state name (unique in the diagram) updating ``base``."""
    if isinstance(x0, dict):
        x = np.array(base, dtype=float)
        for name, v in x0.items():
            if name in state_labels:
                x[list(state_labels).index(name)] = float(v)
            elif list(state_names).count(name) == 1:
                x[list(state_names).index(name)] = float(v)
            else:
                raise ValidationError("x0", name, f"a state name of the diagram {list(state_names)}")
        return x
    x = np.asarray(x0, dtype=float).reshape(-1)
    if x.size != len(state_labels):
        raise ValidationError("x0", f"array of {x.size}", f"{len(state_labels)} numbers in the order of state_labels")
    return x


# ----------------------------------------------------------------------------- compile
_COMPILED: dict[str, CompiledDiagram] = {}
_LOCK = threading.Lock()


def compile(system, *, hold=None) -> CompiledDiagram:
    """Compile a diagram of kernel blocks into one fused step.

    Parameters
    ----------
    system : control.InterconnectedSystem
        A diagram whose blocks are :class:`~memsgyro_ctrl.KernelBlock` s, e.g.
        :func:`memsgyro_ctrl.build_closed_loop` or ``control.interconnect`` of blocks made with
        :func:`memsgyro_ctrl.kernel_block`.
    hold : sequence of str, optional
        Signals held over each sample in ``mode="sampled"`` (bare names, or ``block.signal``);
        default every output named ``u_q[...]`` (the quantizer's).

    Returns
    -------
    CompiledDiagram

    Raises
    ------
    UncompilableBlockError
        A block carries no kernels (its name is in the message; ``engine="control"`` runs it).
    AlgebraicLoopError
        The blocks' direct feedthrough forms a cycle (the blocks are named).

    Notes
    -----
    The generated module lives in :func:`cache_dir` under its structure key, with numba's cache
    beside it: compiling the same structure again, in this process or another, loads it. The
    module's text is regenerated and compared before it is imported, so nothing but the code this
    function writes is ever run.

    Examples
    --------
    >>> import memsgyro_ctrl as mg
    >>> cd = mg.compile(mg.build_closed_loop(mg.presets.paper()))
    >>> cd.block_order
    ['dist', 'gyro', 'ref', 'funnel', 'ppc', 'dsc', 'est', 'law', 'quant']
    """
    plan = _Plan(system, hold)
    key = plan.key()
    with _LOCK:
        cd = _COMPILED.get(key)
        if cd is not None:
            if cd.system is system:
                return cd
            out = CompiledDiagram(plan, key, cd.module)
            return out
        kernels = {}
        for bi, b in enumerate(plan.blocks):
            kernels[(bi, "out")] = _inlined(b.out_kernel)
            for role in ("rhs", "init", "update", "grid", "partial"):
                k = getattr(b, f"{role}_kernel")
                if k is not None:
                    kernels[(bi, role)] = _inlined(k)
        _registry.register(key, kernels)
        module = _load(key, plan.source(key))
        cd = CompiledDiagram(plan, key, module)
        _COMPILED[key] = cd
        return cd


_INLINED: dict[int, object] = {}


def _inlined(kernel):
    """The kernel compiled again to be inlined into the generated step (at numba's IR level).

    Inlining lets numba drop the reference counting of the array views each call passes
    (the state, input, parameter and output slices of the block), which otherwise costs more
    than the arithmetic of a small block.
    """
    import numba

    k = id(kernel.py_func)
    if k not in _INLINED:
        _INLINED[k] = numba.njit(inline="always", nogil=True, error_model="numpy")(kernel.py_func)
    return _INLINED[k]


_LANE_MODULES: dict[str, object] = {}


def scalar_lane_blocks(cd: CompiledDiagram) -> frozenset:
    """The blocks of ``cd`` with a kernel that stays scalar code in the lane-wise module
    (:func:`~memsgyro_ctrl.kernels.vmath.scalar_in_lanes`; the functions of time alone do not count,
    the lanes fill their table outside the lane loops): their lane loops read each scenario's
    parameters as a contiguous row (``compiler/_lanes.py``, ``LaneCode``)."""
    from ..kernels.vmath import scalar_in_lanes

    return frozenset(bi for bi, b in enumerate(cd.plan.blocks) for role in ("out", "rhs", "update", "partial")
                     if getattr(b, f"{role}_kernel") is not None and scalar_in_lanes(getattr(b, f"{role}_kernel")))


def lane_interleaved(cd: CompiledDiagram) -> dict:
    """``{(block, role): n}`` for the kernels of ``cd`` whose lane loops ask for an interleave count
    ``n > 1`` (:func:`~memsgyro_ctrl.kernels.vmath.lane_interleave`)."""
    from ..kernels.vmath import lane_interleave

    out = {}
    for bi, b in enumerate(cd.plan.blocks):
        for role in ("out", "rhs", "update", "partial"):
            k = getattr(b, f"{role}_kernel")
            if k is not None and (n := lane_interleave(k)) > 1:
                out[(bi, role)] = n
    return out


def lane_passed(cd: CompiledDiagram) -> dict:
    """``{(block, role): (n, scratch)}`` for the kernels of ``cd`` that run as ``n`` lane passes with
    ``scratch`` numbers a scenario (:func:`~memsgyro_ctrl.kernels.vmath.lane_passes`)."""
    from ..kernels.vmath import lane_passes_of

    out = {}
    for bi, b in enumerate(cd.plan.blocks):
        for role in ("out", "rhs", "update", "partial"):
            k = getattr(b, f"{role}_kernel")
            if k is not None and (lp := lane_passes_of(k)) is not None:
                out[(bi, role)] = (len(lp[0]), lp[1])
    return out


def lane_source(cd: CompiledDiagram) -> str:
    """The text of ``cd``'s lane-wise module (:func:`lane_module` compiles it)."""
    return cd.plan.source(cd.key, lanes=True, rows_p=scalar_lane_blocks(cd), interleave=lane_interleaved(cd),
                          passes=lane_passed(cd))


def _lane_signature():
    """The argument types of every lane function (``compiler/_lanes.py``): the time, the workspace's,
    the parameters' and the time table's data pointers, the time table's row, the external inputs."""
    from numba import types as nt

    p = nt.CPointer(nt.float64)
    return (nt.float64, p, p, p, nt.int64, nt.Array(nt.float64, 1, "C"))


def compile_interleaved(mod) -> None:
    """Compiles the lane functions of the lane-wise module ``mod`` that its ``INTERLEAVE`` names,
    each with LLVM's loop vectoriser told to interleave that many vectors of scenarios
    (``-force-vector-interleave``, an option of the LLVM in the process, set for these compilations
    alone and reset after each, under numba's compiler lock so that no other compilation sees it).
    Called before the module's loops are first called, which then link this code; a function already
    in numba's cache is loaded from it. The count changes the machine code, not the numbers: the
    loops do not reduce across the lanes. (The option is reset to LLVM's default, 0: a value set
    by other code in the process before is not restored, as LLVM gives no way to read it.)"""
    if not getattr(mod, "INTERLEAVE", None):
        return
    import llvmlite.binding as llb
    from numba.core.compiler_lock import global_compiler_lock

    sig = _lane_signature()
    with global_compiler_lock:
        for name, n in mod.INTERLEAVE.items():
            fn = getattr(mod, name)
            if sig in fn.overloads:
                continue
            llb.set_option("memsgyro_ctrl", f"-force-vector-interleave={int(n)}")
            try:
                fn.compile(sig)
            finally:
                llb.set_option("memsgyro_ctrl", "-force-vector-interleave=0")


def _grid_lanes(b):
    """The lane-wise form of block ``b``'s grid kernel (:func:`~memsgyro_ctrl.kernels.vmath.grid_lane_form`), or None."""
    from ..kernels.vmath import grid_lanes

    return None if b.grid_kernel is None else grid_lanes(b.grid_kernel)


def lane_module(cd: CompiledDiagram):
    """The lane-wise module of a compiled diagram (``compiler/_lanes.py``), generated, compiled and
    cached on first use: every block's kernels compiled lane-wise, then the lane-wise step."""
    from ..kernels.vmath import lane_passes_of, lanewise

    with _LOCK:
        mod = _LANE_MODULES.get(cd.key)
        if mod is None:
            kernels = {}
            for bi, b in enumerate(cd.plan.blocks):
                for role in ("out", "rhs", "update", "grid", "partial"):
                    k = getattr(b, f"{role}_kernel")
                    if k is not None:
                        kernels[(bi, f"{role}:lanes")] = lanewise(k)
                        lp = lane_passes_of(k) if role != "grid" else None
                        for j, f in enumerate(lp[0] if lp is not None else ()):
                            kernels[(bi, f"{role}:lanes:{j}")] = lanewise(f)
                if _grid_lanes(b) is not None:
                    kernels[(bi, "grid_lanes")] = _grid_lanes(b)
            _registry.add(cd.key, kernels)
            # the file's name also carries vmath's digest: its exp, log and transform of the kernels
            # are compiled into the module without appearing in its text (numba's cache would keep
            # the machine code of an older vmath)
            mod = _load(f"{cd.key}_{_vmath_digest()}", lane_source(cd), prefix="lanes")
            compile_interleaved(mod)
            _LANE_MODULES[cd.key] = mod
        return mod


@functools.cache
def _vmath_digest() -> str:
    """A digest of :mod:`memsgyro_ctrl.kernels.vmath`'s source."""
    from ..kernels import vmath

    with open(vmath.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()[:8]


def _load(key: str, src: str, prefix: str = "step"):
    d = cache_dir()
    path = os.path.join(d, f"{prefix}_{key}.py")
    current = None
    try:
        with open(path, encoding="utf-8") as fh:
            current = fh.read()
    except OSError:
        pass
    if current != src:
        fd, tmp = tempfile.mkstemp(dir=d, prefix=f".{prefix}_{key}-", suffix=".py")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(src)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    modname = f"memsgyro_ctrl_compiled_{key}" if prefix == "step" else f"memsgyro_ctrl_{prefix}_{key}"
    spec = importlib.util.spec_from_file_location(modname, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    spec.loader.exec_module(module)
    return module
