"""The block protocol: a python-control system that also carries its compiled kernels.

Every block of the toolbox, and every block a user writes with :func:`kernel_block`, is a
:class:`KernelBlock`: an ordinary ``control.NonlinearIOSystem`` (its ``updfcn``/``outfcn`` call
the kernels, so ``control.interconnect``, ``control.linearize`` and
``control.input_output_response`` work on it as on any other system) that also keeps

- its kernels, numba-compiled functions of float64 1-D arrays::

      out(t, x, u, p, y)          # writes the outputs into y
      rhs(t, x, u, p, dx)         # writes the state derivative into dx
      rhs(t, x, u, p, y, dx)      # or: also reads y, the outputs of the same evaluation
      init(t, u, p, x)            # optional: sets the initial state from the inputs at t0
      update(t, x, u, p, y, xn)   # or, instead of rhs: sampled memory (see below)
      grid(t0, h, n, p, Y)        # optional, a block of time alone: Y[i] = out at t0 + i h, i < n

- which of its inputs its output reads (``feedthrough``), which the compiler uses to order the
  blocks of a diagram and to find algebraic loops;
- its parameter record (:class:`ParamRecord`): the one place where the block's parameter values
  become the vector ``p`` its kernels read. python-control's ``params=`` overrides go through the
  same record, and so through the same validation;
- optionally, limits on some of its outputs (the prescribed funnel), which the engines check at
  every accepted sample.

A block with neither inputs nor states is a function of time alone (the reference, the funnel, a
disturbance). The compiled engine evaluates such a block on the grid of RK4 stage times
``t_k + i dt/2`` only, once per distinct time and a chunk of steps at a time; its optional ``grid``
kernel gives the outputs on such a grid at once, by a recurrence (a rotation for a sinusoid, a
product for an exponential) that starts again from the direct formula at every chunk.

A block with ``update`` instead of ``rhs`` has *sampled memory* (a hysteresis quantizer's level,
an event-triggered sender's last value, a one-sample delay). Its states change only at the sample
instants ``t_k = t0 + k dt``: after the diagram's outputs at ``t_k`` are computed (the block's
``out`` sees the memory from before the sample), ``update`` writes the memory after the sample into
``xn``. Its outputs are held over ``[t_k, t_k+1)`` in both of the compiled engine's modes, as the
outputs of a digital device are. python-control sees the same block as a continuous system whose
memory states have zero derivative: consistent, with the memory frozen (what ``linearize`` and
``input_output_response`` of the block alone work with); ``simulate(engine="control")`` refuses a
diagram with such a block, since python-control's continuous solver has no sample instants.

:func:`memsgyro_ctrl.compile` turns a diagram of such blocks into one compiled step.
"""

from __future__ import annotations

import hashlib
import inspect
import numbers
import operator
from collections.abc import Callable, Mapping, Sequence

import control as ct
import numpy as np

from .errors import ValidationError
from .kernels._jit import callees, code_digest, reachable, stamp_callees

__all__ = ["ConfigRecord", "KernelBlock", "ParamLayout", "ParamRecord", "UserRecord", "kernel_block"]


# ----------------------------------------------------------------------------- parameter records
class ParamLayout:
    """Offsets of named fields in a block's parameter vector ``p``.

    ``ParamLayout(("K", 4), ("Omega_z", 1))`` puts ``K`` at ``p[0:4]`` and ``Omega_z`` at ``p[4]``;
    ``layout.K`` is the offset 0, ``layout.size`` the length 5.
    """

    def __init__(self, *fields: tuple[str, int]):
        self.fields = tuple((str(n), int(k)) for n, k in fields)
        off = 0
        self._off = {}
        for n, k in self.fields:
            self._off[n] = off
            off += k
        self.size = off

    def __getattr__(self, name):
        try:
            return self.__dict__["_off"][name]
        except KeyError:
            raise AttributeError(name) from None

    def pack(self, values: Mapping) -> np.ndarray:
        """The vector ``p`` of ``values`` (name -> scalar or array of the field's length)."""
        p = np.empty(self.size)
        for n, k in self.fields:
            v = np.asarray(values[n], dtype=float).reshape(-1)
            if v.size != k:
                raise ValidationError(n, values[n], f"{k} number(s)")
            p[self._off[n]:self._off[n] + k] = v
        return p


class ParamRecord:
    """What a block's parameters are and how they become its kernels' vector ``p``.

    Subclasses: :class:`ConfigRecord` (the toolbox's blocks: parameters are flat names of a
    :class:`~memsgyro_ctrl.Config`, validated by it, with derived quantities computed from it) and
    :class:`UserRecord` (a user's block: a mapping of numbers and arrays).
    """

    #: parameter names, in the order of python-control's ``params`` dict of the block
    names: tuple = ()

    def defaults(self) -> dict:
        """The block's ``params`` dict as python-control sees it."""
        raise NotImplementedError

    def pack(self, params: Mapping | None = None) -> np.ndarray:
        """``p`` for the block's values updated by ``params`` (names the block lacks are ignored)."""
        raise NotImplementedError

    def key(self) -> tuple:
        """What the compiled code depends on (the length of ``p``), never the values."""
        return (len(self.pack()),)


class ConfigRecord(ParamRecord):
    """The record of a toolbox block: ``Config`` -> block parameters -> ``p``, in one place.

    ``names`` are flat names of :meth:`Config.replace`; ``packer(cfg)`` returns ``p`` (and
    computes derived quantities, such as the law's divisor g from the level ratio, from ``cfg``).
    An override goes through ``cfg.replace`` and so through the configuration's validation.
    """

    def __init__(self, cfg, names: Sequence[str], packer: Callable):
        self.cfg = cfg
        self.names = tuple(names)
        self.packer = packer
        self._defaults = {n: cfg.get(n) for n in self.names}
        self._p = packer(cfg)
        self._last = (None, None)
        from .params import FLAT_NAMES

        #: the configuration's groups (frozen records) the names live in; None when a name is not a
        #: flat name of Config (no memo of pack_config then: every configuration is packed)
        self._groups = (tuple(sorted({FLAT_NAMES[n][0] for n in self.names}))
                        if all(n in FLAT_NAMES for n in self.names) else None)
        self._last_cfg = (None, None, None)

    def defaults(self) -> dict:
        return dict(self._defaults)

    def config_with(self, params: Mapping | None):
        """The block's configuration with the overrides of ``params`` applied (validated)."""
        if not params:
            return self.cfg
        changes = {n: params[n] for n in self.names if n in params and params[n] is not self._defaults[n]}
        changes = {n: v for n, v in changes.items() if not _same(v, self._defaults[n])}
        return self.cfg.replace(**changes) if changes else self.cfg

    def pack(self, params: Mapping | None = None) -> np.ndarray:
        if not params:
            return self._p
        if params is self._last[0]:
            return self._last[1]
        cfg = self.config_with(params)
        p = self._p if cfg is self.cfg else self.packer(cfg)
        self._last = (params, p)
        return p

    def pack_config(self, cfg) -> np.ndarray:
        """``p`` of another configuration (the same structure): what a batch of scenarios packs.

        A packer reads only the block's ``names`` of ``cfg`` (``tests/test_blocks.py`` holds
        every toolbox block to it), so a configuration whose values of them equal the last one's
        gets the last ``p`` again without packing: a Monte Carlo run that varies the plant packs the
        quantizer's table and the estimator's grid once, not once a scenario.
        """
        if self._groups is None:
            return self.packer(cfg)
        groups = [getattr(cfg, g, None) for g in self._groups]
        last_groups, last_key, last_p = self._last_cfg
        if last_groups is not None and all(map(operator.is_, groups, last_groups)):
            return last_p  # the same (frozen) records: the same values
        key = tuple(cfg.get(n) for n in self.names)
        try:
            same = last_key is not None and bool(key == last_key)
        except (TypeError, ValueError):  # values that do not compare as one bool: pack again
            same = False
        if same:
            self._last_cfg = (groups, last_key, last_p)
            return last_p
        p = self.packer(cfg)
        p.setflags(write=False)
        self._last_cfg = (groups, key, p)
        return p


def _same(a, b) -> bool:
    try:
        return bool(np.array_equal(np.asarray(a, dtype=object), np.asarray(b, dtype=object)))
    except Exception:  # noqa: BLE001 - anything not comparable is a change
        return False


def _real_array(parameter: str, value) -> np.ndarray:
    """``value`` as a finite float64 array; bools, strings and non-numbers are refused."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValidationError(parameter, value, "a finite real number or an array of them")
    if isinstance(value, numbers.Real):
        arr = np.array([float(value)])
    else:
        try:
            arr = np.asarray(value)
        except Exception:  # noqa: BLE001
            raise ValidationError(parameter, value, "a finite real number or an array of them") from None
        if arr.dtype.kind not in "iuf" or arr.dtype == np.bool_:
            raise ValidationError(parameter, value, "a finite real number or an array of them")
        arr = arr.astype(float).reshape(-1)
    if not np.all(np.isfinite(arr)):
        raise ValidationError(parameter, value, "finite (no NaN or inf)")
    return arr


class UserRecord(ParamRecord):
    """The record of a user's block: ``params`` (name -> number or array) flattened in order.

    ``p`` holds the values in the mapping's order; an array (a per-axis pair, a matrix) is
    flattened in C order, so ``{"k": (1.0, 2.0), "g": 3.0}`` gives ``p = [1, 2, 3]`` with ``k`` at
    ``p[0:2]`` and ``g`` at ``p[2]``. An override must keep each value's size.
    """

    def __init__(self, block_name: str, params: Mapping | None):
        params = {} if params is None else params
        if not isinstance(params, Mapping):
            raise ValidationError(f"{block_name}.params", params, "a mapping of parameter names to numbers or arrays")
        self.block_name = block_name
        self.names = tuple(str(k) for k in params)
        self._values = {n: _real_array(f"{block_name}.params['{n}']", params[n]) for n in self.names}
        self._defaults = dict(params)
        self.sizes = {n: v.size for n, v in self._values.items()}
        self._p = np.concatenate([self._values[n] for n in self.names]) if self.names else np.zeros(0)
        self._last = (None, None)

    def defaults(self) -> dict:
        return dict(self._defaults)

    def offsets(self) -> dict:
        """Where each parameter starts in ``p``."""
        out, k = {}, 0
        for n in self.names:
            out[n] = k
            k += self.sizes[n]
        return out

    def pack(self, params: Mapping | None = None) -> np.ndarray:
        if not params:
            return self._p
        if params is self._last[0]:
            return self._last[1]
        parts = []
        for n in self.names:
            v = params.get(n, self._defaults[n])
            if v is self._defaults[n]:
                parts.append(self._values[n])
                continue
            arr = _real_array(f"{self.block_name}.params['{n}']", v)
            if arr.size != self.sizes[n]:
                raise ValidationError(f"{self.block_name}.params['{n}']", v,
                                      f"{self.sizes[n]} number(s), as the block was made with")
            parts.append(arr)
        p = np.concatenate(parts) if parts else np.zeros(0)
        self._last = (params, p)
        return p


# ----------------------------------------------------------------------------- the block
def _arity(fn) -> int:
    py = getattr(fn, "py_func", fn)
    try:
        return len(inspect.signature(py).parameters)
    except (TypeError, ValueError):
        return -1


def _is_kernel(fn) -> bool:
    """A numba dispatcher (``numba.njit`` / ``memsgyro_ctrl.kernels._jit.kernel``)."""
    return hasattr(fn, "py_func") and hasattr(fn, "signatures")


def kernel_identity(fn) -> str:
    """A digest of a kernel's code (its :func:`~memsgyro_ctrl.kernels._jit.code_digest`: its source
    and those of the compiled functions it calls), and of the lane form of each of them,
    :func:`~memsgyro_ctrl.kernels.vmath.lane_form` and
    :func:`~memsgyro_ctrl.kernels.vmath.grid_lane_form`, and of their lane passes,
    :func:`~memsgyro_ctrl.kernels.vmath.lane_passes`.

    Part of the compiled diagram's cache key: editing a kernel or its lane form recompiles,
    changing a parameter never does.
    """
    from .kernels.vmath import _GRID_LANE_FORMS, _LANE_FORMS, _LANE_PASSES

    seen = set()
    h = hashlib.sha256()

    def visit(f):
        py = getattr(f, "py_func", f)
        if id(py) in seen:
            return
        seen.add(id(py))
        h.update(code_digest(f).encode())
        for forms in (_LANE_FORMS, _GRID_LANE_FORMS):
            form = forms.get(py)
            if form is not None:
                visit(form)
        lp = _LANE_PASSES.get(py)
        if lp is not None:
            h.update(f"passes scratch={lp[1]} interleave={lp[2]}".encode())
            for pass_ in lp[0]:
                visit(pass_)
        for c in callees(py):  # their lane forms and passes (their code is in code_digest)
            visit(c)

    visit(fn)
    return h.hexdigest()[:20]


class KernelBlock(ct.NonlinearIOSystem):
    """A ``control.NonlinearIOSystem`` that carries numba kernels and its parameter record.

    Made by :func:`kernel_block` (a user's block) or by the toolbox's factories
    (:mod:`memsgyro_ctrl.blocks`). The python-control functions ``updfcn``/``outfcn`` call the
    same kernels that the compiler fuses, so both worlds run the same equations.

    Attributes
    ----------
    out_kernel, rhs_kernel, init_kernel, update_kernel, grid_kernel
        The kernels (each but ``out_kernel`` may be None; a block has ``rhs`` or ``update``, not both;
        ``grid`` only a block of time alone).
    rhs_reads_outputs : bool
        ``rhs`` has the form ``rhs(t, x, u, p, y, dx)``.
    feedthrough : tuple of int
        Indices of the inputs that ``out`` reads.
    partial_kernel, partial_outputs, partial_feedthrough
        An optional second kernel ``out`` that writes only the outputs ``partial_outputs`` (indices)
        and reads only the inputs ``partial_feedthrough``; None, (), () without one.
    record : ParamRecord
    x0_default : ndarray
        The initial state before ``init`` runs.
    limits : callable or None
        ``limits(p) -> {output name: (lo, hi)}``: the open interval each named output must stay in.
    enforce_limits : bool
        True: leaving a limit stops the run (:class:`~memsgyro_ctrl.FunnelViolation`); False: the
        limits are only measured (the funnel margin of a loop that does not use the funnel).
    kind : str
        A short name of what the block is (``"gyroscope"``, ``"log_quantizer"``, ``"user"`` ...).
    lanes_ok : callable or None
        ``lanes_ok(p) -> bool``: whether the block's kernels in their lane-wise form (a batch's
        lane-wise engine, :func:`memsgyro_ctrl.kernels.vmath.lane_form`) hold for the parameters
        ``p``; None: for every ``p``. Scenarios it refuses run in the scalar engine.
    """

    def __init__(self, out, rhs=None, *, inputs, outputs, states=(), record: ParamRecord, name=None, x0=None,
                 feedthrough=None, init=None, limits=None, enforce_limits=True, kind="user", update=None, grid=None,
                 partial=None):
        label = name or "block"
        partial_fn = None
        if partial is not None:
            if not isinstance(partial, (tuple, list)) or len(partial) not in (2, 3):
                raise ValidationError(f"{label}.partial", partial,
                                      "a pair (outputs, kernel) or a triple (outputs, kernel, feedthrough)")
            partial_fn = partial[1]
        for role, fn in (("out", out), ("rhs", rhs), ("init", init), ("update", update), ("grid", grid),
                         ("partial", partial_fn)):
            if fn is None:
                continue
            if not _is_kernel(fn):
                raise ValidationError(
                    f"{label}.{role}", fn, "a numba-compiled function (decorate it with @numba.njit)",
                    hint="The compiler fuses numba kernels; a plain Python block runs only with engine='control' "
                         "(make it with control.nlsys).")
            for f in reachable(fn):  # numba's cache of each, fresh after an edit of any function it calls
                stamp_callees(f)
        if out is None:
            raise ValidationError(f"{label}.out", out, "a kernel out(t, x, u, p, y)")
        if _arity(out) != 5:
            raise ValidationError(f"{label}.out", getattr(out, "py_func", out),
                                  "a function of five arguments out(t, x, u, p, y)")
        inputs = list(inputs) if not isinstance(inputs, int) else [f"u[{i}]" for i in range(inputs)]
        outputs = list(outputs) if not isinstance(outputs, int) else [f"y[{i}]" for i in range(outputs)]
        states = list(states) if not isinstance(states, int) else [f"x[{i}]" for i in range(states)]
        if rhs is not None and update is not None:
            raise ValidationError(f"{label}.update", getattr(update, "py_func", update),
                                  "None for a block with rhs (a block's states are continuous or sampled memory)")
        if states and rhs is None and update is None:
            raise ValidationError(f"{label}.rhs", None, "a kernel rhs(t, x, u, p, dx) (or update(t, x, u, p, y, xn) "
                                  "for sampled memory) for a block with states")
        if (rhs is not None or update is not None) and not states:
            raise ValidationError(f"{label}.states", states, "a non-empty list of state names for a block with "
                                  + ("rhs" if rhs is not None else "update"))
        if update is not None and _arity(update) != 6:
            raise ValidationError(f"{label}.update", getattr(update, "py_func", update),
                                  "a function update(t, x, u, p, y, xn)")
        reads_y = False
        if rhs is not None:
            a = _arity(rhs)
            if a not in (5, 6):
                raise ValidationError(f"{label}.rhs", getattr(rhs, "py_func", rhs),
                                      "a function rhs(t, x, u, p, dx) or rhs(t, x, u, p, y, dx)")
            reads_y = a == 6
        if init is not None and _arity(init) != 4:
            raise ValidationError(f"{label}.init", getattr(init, "py_func", init), "a function init(t, u, p, x)")
        if grid is not None:
            if inputs or states:
                raise ValidationError(f"{label}.grid", getattr(grid, "py_func", grid),
                                      "None for a block with inputs or states (grid is for a function of time alone)")
            if _arity(grid) != 5:
                raise ValidationError(f"{label}.grid", getattr(grid, "py_func", grid),
                                      "a function grid(t0, h, n, p, Y)")
        self.out_kernel, self.rhs_kernel, self.init_kernel = out, rhs, init
        self.lanes_ok = None
        self.update_kernel = update
        self.grid_kernel = grid
        self.rhs_reads_outputs = reads_y
        self.record = record
        self.kind = kind
        self.limits = limits
        self.enforce_limits = bool(enforce_limits)
        if feedthrough is None or feedthrough is True:
            ft = tuple(range(len(inputs)))
        elif feedthrough is False:
            ft = ()
        else:
            ft = []
            for s in feedthrough:
                if s not in inputs:
                    raise ValidationError(f"{label}.feedthrough", s, f"one of the block's inputs {inputs}")
                ft.append(inputs.index(s))
            ft = tuple(sorted(ft))
        self.feedthrough = ft
        self.partial_kernel, self.partial_outputs, self.partial_feedthrough = None, (), ()
        if partial is not None:
            self._set_partial(label, partial, inputs, outputs)
        nx, ny = len(states), len(outputs)
        x0v = np.zeros(nx) if x0 is None else _real_array(f"{label}.x0", x0)
        if x0v.size != nx:
            raise ValidationError(f"{label}.x0", x0, f"{nx} number(s), one per state")
        self.x0_default = x0v
        blk = self

        def updfcn(t, x, u, params):
            p = blk.record.pack(params)
            xx = np.ascontiguousarray(x, dtype=float).reshape(-1)
            uu = np.ascontiguousarray(u, dtype=float).reshape(-1)
            dx = np.zeros(nx)
            if blk.update_kernel is not None:  # sampled memory: constant between sample instants
                return dx
            if blk.rhs_reads_outputs:
                y = np.zeros(ny)
                blk.out_kernel(float(t), xx, uu, p, y)
                blk.rhs_kernel(float(t), xx, uu, p, y, dx)
            else:
                blk.rhs_kernel(float(t), xx, uu, p, dx)
            return dx

        def outfcn(t, x, u, params):
            p = blk.record.pack(params)
            y = np.zeros(ny)
            blk.out_kernel(float(t), np.ascontiguousarray(x, dtype=float).reshape(-1),
                           np.ascontiguousarray(u, dtype=float).reshape(-1), p, y)
            return y

        super().__init__(updfcn if nx else None, outfcn, inputs=inputs, outputs=outputs,
                         states=states if nx else None, params=record.defaults(), name=name)

    def _set_partial(self, label, partial, inputs, outputs):
        names, fn = partial[0], partial[1]
        names = [names] if isinstance(names, str) else list(names)
        if _arity(fn) != 5:
            raise ValidationError(f"{label}.partial", getattr(fn, "py_func", fn),
                                  "a function of five arguments out(t, x, u, p, y), as out")
        if not names:
            raise ValidationError(f"{label}.partial", partial[0], "a non-empty list of the block's outputs")
        idx = []
        for s in names:
            if s not in outputs:
                raise ValidationError(f"{label}.partial", s, f"one of the block's outputs {outputs}")
            idx.append(outputs.index(s))
        if len(partial) == 3:
            ft = []
            for s in partial[2]:
                if s not in inputs:
                    raise ValidationError(f"{label}.partial", s, f"one of the block's inputs {inputs}")
                if inputs.index(s) not in self.feedthrough:
                    raise ValidationError(f"{label}.partial", s,
                                          f"one of the inputs that out reads (feedthrough "
                                          f"{[inputs[j] for j in self.feedthrough]})")
                ft.append(inputs.index(s))
            ft = tuple(sorted(set(ft)))
        else:
            ft = self.feedthrough
        self.partial_kernel = fn
        self.partial_outputs = tuple(sorted(set(idx)))
        self.partial_feedthrough = ft

    # -- what the compiler reads --------------------------------------------------------
    def structure_key(self) -> tuple:
        """What the compiled code of this block depends on: kernels and sizes, never values."""
        ident = tuple(kernel_identity(k) if k is not None else "-" for k in
                      (self.out_kernel, self.rhs_kernel, self.init_kernel, self.update_kernel, self.grid_kernel,
                       self.partial_kernel))
        return (self.kind, ident, self.rhs_reads_outputs, self.ninputs, self.noutputs, self.nstates,
                self.feedthrough, self.partial_outputs, self.partial_feedthrough, self.record.key())

    @property
    def time_only(self) -> bool:
        """The block's outputs depend on time (and its parameters) alone: no inputs, no states."""
        return self.ninputs == 0 and self.nstates == 0

    @property
    def has_memory(self) -> bool:
        """The block's states are sampled memory (it has an ``update`` kernel)."""
        return self.update_kernel is not None

    def limit_arrays(self, p: np.ndarray):
        """``(output indices, lo, hi)`` of the limited outputs for the parameter vector ``p``."""
        if self.limits is None:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
        key = np.asarray(p, dtype=float).tobytes()
        last = getattr(self, "_limits_last", None)
        if last is not None and last[0] is self.limits and last[1] == key:  # scenarios that share the block's p
            return last[2]
        lim = self.limits(p)
        idx, lo, hi = [], [], []
        for name, (a, b) in lim.items():
            idx.append(self.output_index[name])
            lo.append(float(a))
            hi.append(float(b))
        out = (np.array(idx, np.int64), np.array(lo), np.array(hi))
        for a in out:
            a.setflags(write=False)
        self._limits_last = (self.limits, key, out)
        return out

    def __repr__(self):
        return (f"<KernelBlock {self.name!r} ({self.kind}): {self.ninputs} inputs, {self.noutputs} outputs, "
                f"{self.nstates} states>")


def kernel_block(out, rhs=None, *, inputs, outputs, states=(), params=None, name=None, x0=None,
                 feedthrough=None, init=None, update=None, grid=None, partial=None, lanes_ok=None) -> KernelBlock:
    """A block of one's own from numba kernels: runs in python-control and in the compiled engine.

    Parameters
    ----------
    out : numba-compiled function ``out(t, x, u, p, y)``
        Writes the block's outputs into ``y``. ``t`` is a float; ``x`` (states), ``u`` (inputs),
        ``p`` (parameters) and ``y`` are float64 1-D arrays.
    rhs : numba-compiled function, optional
        ``rhs(t, x, u, p, dx)`` writes the state derivative into ``dx``; the form
        ``rhs(t, x, u, p, y, dx)`` also receives the outputs ``y`` that ``out`` computed for the same
        ``(t, x, u)``, so a quantity needed by both is computed once. Required when the block has states.
    inputs, outputs : list of str
        Signal names; :func:`memsgyro_ctrl.build_closed_loop` and ``control.interconnect`` wire
        signals of the same name (``memsgyro_ctrl.signals`` lists the toolbox's).
    states : list of str
        State names (their labels in the diagram are ``<block name>_<state>``).
    params : mapping, optional
        Parameter name -> number or array. ``p`` holds the values in this order, each array
        flattened in C order (a per-axis pair ``(a0, a1)`` takes two places). They are the block's
        python-control ``params``: an override ``params={...}`` of ``input_output_response`` or of
        :func:`memsgyro_ctrl.simulate` reaches the kernels through the same flattening.
    name : str, optional
    x0 : array_like, optional
        Initial state (default zeros).
    feedthrough : bool or list of str, optional
        The inputs that ``out`` reads (default: all of them; ``False``: none, the output depends on
        the state only). The compiler orders the blocks by it and reports an algebraic loop.
    init : numba-compiled function, optional
        ``init(t, u, p, x)``: sets the initial state from the inputs at the initial time (as the DSC
        filter sets ``abar(0) = alpha(0)``).
    update : numba-compiled function, optional
        ``update(t, x, u, p, y, xn)``, instead of ``rhs``: the states are *sampled memory*. At each
        sample instant, after ``out`` has computed ``y`` from the memory ``x`` held so far and the
        inputs ``u``, it writes the memory after the sample into ``xn``. The block's outputs are
        held between samples (in both modes of the compiled engine); python-control sees the memory
        as states of zero derivative. A hysteresis, an event-triggered sender, a one-sample delay.
    grid : numba-compiled function, optional
        ``grid(t0, h, n, p, Y)`` for a block with neither inputs nor states: writes into the rows of
        the 2-D array ``Y`` the outputs at ``t0 + i h``, ``i < n``, as ``out`` would (a recurrence
        is welcome: the engine calls it for chunks of a few hundred points, starting each from
        ``t0`` again). Without it the engine calls ``out`` at each of those times.
    partial : tuple ``(outputs, kernel)`` or ``(outputs, kernel, feedthrough)``, optional
        A cheaper ``out`` for some of the outputs: ``kernel(t, x, u, p, y)`` writes only the named
        outputs (at their places in ``y``, with the values ``out`` gives them) and reads only the
        inputs ``feedthrough`` (default: those of ``out``). The compiled engine calls it instead of
        ``out`` at the inner RK4 stages when no other output of the block is needed there (the
        law's ``e_v`` in the sampled mode, whose control is held over the step). python-control
        and every sample instant use ``out``.
    lanes_ok : callable, optional
        ``lanes_ok(p) -> bool``, for the lane-wise engine (``simulate_batch(..., lanes=True)``):
        whether the lane forms the block's kernels reach
        (:func:`~memsgyro_ctrl.kernels.vmath.lane_form`) hold for the parameters ``p`` (the
        block's own, as its kernels see them). The scenarios it refuses run in the scalar engine.
        Default: every ``p``. See ``docs/writing_a_block.md``, "In the lane-wise engine".

    Returns
    -------
    KernelBlock
        An ordinary ``control.NonlinearIOSystem``.

    Examples
    --------
    A dead-band quantizer on both axes:

    >>> import numba, memsgyro_ctrl as mg
    >>> @numba.njit
    ... def deadband(t, x, u, p, y):
    ...     for i in range(2):
    ...         y[i] = 0.0 if abs(u[i]) < p[i] else u[i]
    >>> q = mg.kernel_block(deadband, inputs=["u[0]", "u[1]"], outputs=["u_q[0]", "u_q[1]"],
    ...                     params={"width": (0.5, 0.5)}, name="quant")
    >>> q.output(0.0, [], [0.2, -3.0])
    array([ 0., -3.])
    """
    label = name or "block"
    if lanes_ok is not None and not callable(lanes_ok):
        raise ValidationError("lanes_ok", lanes_ok, "a function lanes_ok(p) -> bool, or None",
                              hint=f"the block {label!r}")
    blk = KernelBlock(out, rhs, inputs=inputs, outputs=outputs, states=states,
                      record=UserRecord(label, params), name=name, x0=x0, feedthrough=feedthrough, init=init,
                      kind="user", update=update, grid=grid, partial=partial)
    blk.lanes_ok = lanes_ok
    return blk

