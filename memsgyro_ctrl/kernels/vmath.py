"""``exp`` and ``log`` that a loop over scenarios can vectorise, and kernels recompiled to use them.

The C library's ``exp`` and ``log`` are calls: LLVM does not vectorise a loop that makes one (the
vector math library it would use instead, SVML, is not in the PyPI build of llvmlite). The lane-wise
engine (:mod:`memsgyro_ctrl.compiler._lanes`) runs every block's kernel in a loop over L scenarios,
so it compiles the kernels again with these two in place of ``math.exp`` and ``math.log``
(:func:`lanewise`): straight-line arithmetic on the float's bits, fdlibm's algorithms, within 1 ulp
of numpy's (``tests/test_vmath.py`` holds them to numpy over their whole range and at the edges).
The scalar engine keeps the library's functions: as one chain of dependent operations, these two
take about twice the library's time (32 against 14 ns for ``exp``, measured).

A kernel can also name a *lane form* of itself (:func:`lane_form`): the same equation in a form
without loops of varying length, which the lane-wise compilation substitutes wherever the kernel is
called (the grid sum of the basis (11), whose walk from the peak has a length that depends on x).
A block of time alone can name a lane-wise form of its ``grid`` kernel (:func:`grid_lane_form`):
the table of all the scenarios at once, the scenarios innermost (the disturbance's rotations).
A block's kernel can be split into *lane passes* (:func:`lane_passes`): the lane-wise engine then
runs each pass for every scenario of a group before the next, in loops short enough for the
processor to overlap their iterations (the estimator's ``exp`` in a loop of their own).
"""

from __future__ import annotations

import ast
import copy
import inspect
import math
import textwrap
import types

import numba
from llvmlite import ir
from numba import types as nt
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic

from ._jit import global_names

__all__ = ["grid_lane_form", "grid_lanes", "lane_form", "lane_interleave", "lane_passes", "lane_passes_of", "lanewise",
           "scalar_in_lanes", "vexp", "vlog"]

_JIT = {"inline": "always", "error_model": "numpy", "cache": True, "nogil": True}


@intrinsic
def _bits(typingctx, x):
    """The IEEE 754 bits of a float64, as an int64."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return nt.int64(nt.float64), codegen


@intrinsic
def _float(typingctx, i):
    """The float64 of these IEEE 754 bits."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return nt.float64(nt.int64), codegen


_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00
_ROUND = 6755399441055744.0  # 1.5 * 2^52: x + _ROUND rounds x to an integer, in the low bits
_E1, _E2, _E3, _E4, _E5 = (1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05,
                           -1.65339022054652515390e-06, 4.13813679705723846039e-08)


@numba.njit(**_JIT)
def vexp(x):
    """``exp(x)`` in straight-line arithmetic (fdlibm's ``e_exp.c``: x = k ln2 + r, a rational
    approximation of ``exp(r)``, ``2^k`` put into the exponent bits in two halves so that the
    subnormal range comes out right). Within 1 ulp of numpy's; NaN stays NaN, overflow gives inf,
    underflow 0."""
    # selects, not min/max: numba's min and max are branches with NaN tests, which LLVM does not vectorise.
    # Each keeps x where its test is false, so a NaN goes through (to y, whatever k's bits then give):
    # no test of NaN at the end
    xc = -746.0 if x < -746.0 else x  # noqa: FURB136
    xc = 710.0 if xc > 710.0 else xc  # noqa: FURB136
    kr = xc * _INV_LN2 + _ROUND
    k = kr - _ROUND
    ki = _bits(kr) - _bits(_ROUND)
    hi = xc - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_E1 + t * (_E2 + t * (_E3 + t * (_E4 + t * _E5))))
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    k1 = ki >> 1
    y = y * _float((k1 + 1023) << 52) * _float((ki - k1 + 1023) << 52)
    return 0.0 if x < -745.2 else y


_L1, _L2, _L3, _L4, _L5, _L6, _L7 = (6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01,
                                     2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01,
                                     1.479819860511658591e-01)
_MANT = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000
_TWO52_BITS = 0x4330000000000000  # 2^52: its low bits + an integer < 2^52 give that integer, + 2^52


@numba.njit(**_JIT)
def vlog(x):
    """``log(x)`` in straight-line arithmetic (fdlibm's ``e_log.c``: x = 2^k (1 + f) with
    sqrt(2)/2 <= 1 + f < sqrt(2), a polynomial in s = f / (2 + f)). Within 1 ulp of numpy's;
    log(0) = -inf, log of a negative number or NaN is NaN, log(inf) = inf."""
    sub = x < 2.2250738585072014e-308
    xs = x * 18014398509481984.0 if sub else x  # 2^54: subnormals made normal
    b = _bits(xs)
    e = _float(_TWO52_BITS | (b >> 52)) - 4503599627371519.0  # the biased exponent - 1023, as a float
    m = _float((b & _MANT) | _ONE_BITS)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    k = (e + 1.0 if big else e) - (54.0 if sub else 0.0)
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_L2 + w * (_L4 + w * _L6))
    t2 = z * (_L1 + w * (_L3 + w * (_L5 + w * _L7)))
    hfsq = 0.5 * f * f
    y = k * _LN2_HI - ((hfsq - (s * (hfsq + t2 + t1) + k * _LN2_LO)) - f)
    y = y if x < math.inf else x
    # NaN fails both tests: NaN; no test of NaN at the end
    return y if x > 0.0 else (-math.inf if x == 0.0 else math.nan)


# ----------------------------------------------------------------------------- lane-wise kernels
_VMATH = types.ModuleType("memsgyro_ctrl.kernels.vmath.math")
_VMATH.__dict__.update({k: v for k, v in math.__dict__.items() if not k.startswith("__")})
_VMATH.exp = vexp
_VMATH.log = vlog
_LANE_FORMS: dict = {}
_INTERLEAVE: dict = {}
_LANEWISE: dict = {}
_GRID_LANE_FORMS: dict = {}
_LANE_PASSES: dict = {}


def lane_form(of, interleave: int = 1):
    """Decorator: the kernel it decorates is the lane form of the kernel ``of``.

    The same equation as ``of`` (same arguments, same result to rounding) without a loop of varying
    length or a branch around one, so that a loop over scenarios calling it vectorises. A lane form
    may hold only for some parameters (the grid sum's for grids of a bounded size): the block whose
    kernels reach it then says so with its ``lanes_ok(p)`` (see :class:`~memsgyro_ctrl.KernelBlock`),
    and the scenarios it refuses run in the scalar engine.

    ``interleave``: how many vectors of scenarios the lane loop that calls it works on side by side
    (LLVM's loop vectoriser's interleave count, :func:`lane_interleave`). For a lane form that is
    one long chain of dependent operations (the grid sum's walk after its two ``exp``), one vector's
    chain is longer than the processor can look ahead, and a second vector's, interleaved with it
    instruction by instruction, fills the wait. The count changes no number: the lanes are
    independent, and the loop does not reduce across them.
    """
    if not (isinstance(interleave, int) and not isinstance(interleave, bool) and 1 <= interleave <= 4):
        from ..errors import ValidationError

        raise ValidationError("interleave", interleave, "an integer from 1 to 4")

    def register(fn):
        _LANE_FORMS[getattr(of, "py_func", of)] = fn
        _INTERLEAVE[getattr(fn, "py_func", fn)] = interleave
        return fn
    return register


def grid_lane_form(of):
    """Decorator: the kernel it decorates is the lane-wise form of the ``grid`` kernel ``of``.

    ``of(t0, h, n, p, Y)`` writes one scenario's outputs at ``t0 + i h`` into ``Y[i, k]``; its
    lane-wise form ``form(t0, h, n, P, Y)`` writes those of every scenario of a group at once:
    ``P[j, l]`` is parameter ``j`` of scenario ``l`` (the block's ``p``, one column a scenario) and
    ``Y[i, k, l]`` output ``k`` at ``t0 + i h`` of scenario ``l``, both C-contiguous. Without one,
    the lane-wise engine calls ``of`` once for each scenario whose parameters differ from the
    first's (a Monte Carlo run that varies the disturbance: every one). With one, it calls the form
    once a group, for every scenario.

    The form must give ``of``'s numbers bit for bit, scenario by scenario (the same operations in
    the same order; the scalar engine tabulates with ``of``), and for LLVM to vectorise it, its
    loop over the scenarios must be the innermost, over rows of ``Y`` and ``P`` (``Y[i, k]``,
    ``P[j]``: contiguous), in a kernel of its own (``kernel(inline=True)``: a variable assigned in
    the body of a loop, even one used only there, keeps LLVM from vectorising it). The
    disturbance's form, ``blocks/gyroscope.py: disturbance_grid_lanes_out``, is an example.
    """
    from ..errors import ValidationError

    def five_args(f) -> bool:
        try:
            return len(inspect.signature(f.py_func).parameters) == 5
        except (TypeError, ValueError):
            return False

    if not (isinstance(of, CPUDispatcher) and five_args(of)):
        raise ValidationError("grid_lane_form(of)", getattr(of, "py_func", of),
                              "a block's grid kernel: a numba-compiled function grid(t0, h, n, p, Y)")

    def register(fn):
        if not (isinstance(fn, CPUDispatcher) and five_args(fn)):
            raise ValidationError("grid_lane_form", getattr(fn, "py_func", fn),
                                  "a numba-compiled function form(t0, h, n, P, Y) (decorate it with @numba.njit "
                                  "under @grid_lane_form)")
        _GRID_LANE_FORMS[of.py_func] = fn
        return fn
    return register


#: A kernel's lane passes have at most this many scratch numbers a scenario.
SCRATCH_MAX = 32


def lane_passes(of, passes, scratch: int, interleave: int = 1):
    """Registers ``passes`` as the lane-wise engine's form of the block kernel ``of``, and returns them.

    ``of`` is a block's ``out``, ``rhs``, ``partial`` or ``update`` kernel. Each pass is a kernel
    with ``of``'s arguments and one more at the end, ``s``: ``scratch`` numbers of the scenario,
    which a pass writes and the passes after it read (the engine's workspace; nothing of them
    outlives the evaluation). The lane-wise engine runs pass 0 for every scenario of a group, then
    pass 1 for every scenario, and so on, each in a loop over the lanes of its own, where it would
    run ``of`` in one loop. For one scenario the passes in their order must do what ``of`` does:
    write the same outputs (or derivatives) from the same equations. Write both from the same
    kernels, so that each equation stays written once (the estimator's passes, in
    ``blocks/estimators.py``, and ``of`` call the same parts of the grid sum); the scalar engine
    and python-control keep ``of``. The passes are compiled as every lane-wise kernel is
    (:func:`lanewise`: ``math.exp`` and ``math.log`` straight-line, lane forms substituted), and the
    scenarios that the block's ``lanes_ok`` refuses run in the scalar engine.

    Why passes: the lane loop of a kernel with several ``exp`` (the estimator's: four, and two walks
    of nine steps) is an iteration of some 600 instructions for two vectors of scenarios, longer than
    the window in which the processor executes out of order (256 on Zen 3), so one iteration's chains
    cannot overlap the next's. A loop of the ``exp`` alone, between a loop that computes their
    arguments and one that uses their results, has short iterations that do overlap: the estimator's
    lane loop 9.9 against 13.5 ns a scenario (``docs/performance.md``, section 3).

    ``interleave``: the vectors of scenarios each pass's loop works on side by side
    (:func:`lane_form`); the largest of this and the passes' own lane forms' counts.
    """
    from ..errors import ValidationError

    def nargs(f):
        try:
            return len(inspect.signature(f.py_func).parameters)
        except (TypeError, ValueError):
            return None

    if not (isinstance(of, CPUDispatcher) and nargs(of) is not None):
        raise ValidationError("lane_passes(of)", getattr(of, "py_func", of), "a block's numba-compiled kernel")
    passes = tuple(passes) if isinstance(passes, (tuple, list)) else passes
    if not (isinstance(passes, tuple) and len(passes) >= 2):
        raise ValidationError("lane_passes(passes)", passes, "a tuple of at least two kernels")
    for k, f in enumerate(passes):
        if not (isinstance(f, CPUDispatcher) and nargs(f) == nargs(of) + 1):
            raise ValidationError(f"lane_passes(passes)[{k}]", getattr(f, "py_func", f),
                                  f"a numba-compiled kernel of {nargs(of) + 1} arguments: those of "
                                  f"{of.py_func.__name__} and the scratch vector s")
    if not (isinstance(scratch, int) and not isinstance(scratch, bool) and 1 <= scratch <= SCRATCH_MAX):
        raise ValidationError("lane_passes(scratch)", scratch, f"an integer from 1 to {SCRATCH_MAX}")
    if not (isinstance(interleave, int) and not isinstance(interleave, bool) and 1 <= interleave <= 4):
        raise ValidationError("lane_passes(interleave)", interleave, "an integer from 1 to 4")
    _LANE_PASSES[of.py_func] = (passes, scratch, interleave)
    return passes


def lane_passes_of(kernel):
    """``(passes, scratch, interleave)`` of ``kernel`` (:func:`lane_passes`), or None."""
    return _LANE_PASSES.get(getattr(kernel, "py_func", kernel))


def grid_lanes(kernel):
    """The lane-wise form of the ``grid`` kernel ``kernel`` (:func:`grid_lane_form`), or None."""
    return _GRID_LANE_FORMS.get(getattr(kernel, "py_func", kernel))


def lane_interleave(kernel) -> int:
    """The interleave count the lane loop calling ``kernel`` asks for: the largest of the lane forms
    ``kernel`` reaches (itself, or a kernel it calls, at any depth; :func:`lane_form`), 1 if none; for
    a kernel with lane passes (:func:`lane_passes`), the passes' count and their lane forms'."""
    lp = lane_passes_of(kernel)
    if lp is not None:
        return max([lp[2]] + [lane_interleave(f) for f in lp[0]])
    seen: set = set()

    def walk(f) -> int:
        f = getattr(f, "py_func", f)
        if f in seen:
            return 1
        seen.add(f)
        lf = _LANE_FORMS.get(f)
        n = 1
        if lf is not None:
            n = _INTERLEAVE.get(getattr(lf, "py_func", lf), 1)
            f = getattr(lf, "py_func", lf)
            seen.add(f)
        for name in global_names(f.__code__):
            v = f.__globals__.get(name)
            if isinstance(v, CPUDispatcher):
                n = max(n, walk(v))
        return n

    return walk(kernel)


def lanewise(kernel):
    """The kernel recompiled from its own code for a loop over scenarios, inlined into its caller.

    ``math.exp`` and ``math.log`` become :func:`vexp` and :func:`vlog` (through the module ``math``
    or imported by name), a kernel with a :func:`lane_form` becomes that form, its loops over a
    short constant range are written out (:class:`_Unroll`), and every kernel it calls is treated
    alike. The same equations as ``kernel``, in code that LLVM can vectorise across the scenarios.

    A kernel with a loop of varying length (``while``, or ``for`` over a range not fixed in its
    code: a quantizer's search of its table) would not vectorise whatever its ``exp``: it is kept
    as it is, so that it gives the scalar engine's numbers bit for bit (and compiles as fast).
    """
    f = getattr(kernel, "py_func", kernel)
    if f in _LANEWISE:
        return _LANEWISE[f]
    if f in _LANE_FORMS:
        out = lanewise(_LANE_FORMS[f])
        _LANEWISE[f] = out
        return out
    if _varying_loop(f):  # it would not vectorise: the kernel as it is, the C library's exp and log
        out = numba.njit(inline="always", error_model="numpy", nogil=True)(f)
        _LANEWISE[f] = out
        return out
    g = dict(f.__globals__)
    code = f.__code__
    for name in global_names(code):
        if name not in f.__globals__:
            continue
        v = f.__globals__[name]
        if v is math:
            g[name] = _VMATH
        elif v is math.exp:
            g[name] = vexp
        elif v is math.log:
            g[name] = vlog
        elif isinstance(v, CPUDispatcher):
            g[name] = lanewise(v)
    fn = _unrolled(f, g) or types.FunctionType(code, g, f.__name__, f.__defaults__, f.__closure__)
    fn.__qualname__ = f.__qualname__
    fn.__module__ = f.__module__
    out = numba.njit(inline="always", error_model="numpy", nogil=True)(fn)
    _LANEWISE[f] = out
    return out


def scalar_in_lanes(kernel) -> bool:
    """Whether :func:`lanewise` keeps ``kernel``, or a kernel it calls, as scalar code (a loop of
    varying length, short of a lane form): the lane loop that calls it then runs one scenario at a
    time, and the lane-wise module hands it each scenario's parameters contiguous
    (``compiler/_lanes.py``). For a kernel with lane passes (:func:`lane_passes`): whether any pass is."""
    lp = lane_passes_of(kernel)
    if lp is not None:
        return any(scalar_in_lanes(f) for f in lp[0])
    f = getattr(kernel, "py_func", kernel)
    f = _LANE_FORMS.get(f, f)
    return _varying_loop(f)


#: Loops over a constant range of at most this many steps are unrolled in the lane-wise form.
UNROLL_MAX = 8


class _Unroll(ast.NodeTransformer):
    """``for i in range(n)`` (n a constant, at most UNROLL_MAX, a body without break or continue)
    written out n times, each copy after ``i = k``. A kernel's loop over the two axes is then
    straight-line code: a loop inside the loop over the lanes keeps LLVM from vectorising it."""

    def __init__(self, constants):
        self.constants = constants
        self.changed = False

    def _count(self, node, limit=None):
        """The range of ``range(...)`` of numbers fixed in the code, at most ``limit`` (UNROLL_MAX)
        long; None otherwise."""
        limit = UNROLL_MAX if limit is None else limit
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "range"
                and not node.keywords and len(node.args) in (1, 2)):
            return None
        vals = []
        for a in node.args:
            if isinstance(a, ast.Constant) and type(a.value) is int:
                vals.append(a.value)
            elif isinstance(a, ast.Name) and type(self.constants.get(a.id)) is int:
                vals.append(self.constants[a.id])
            else:
                return None
        lo, hi = (0, vals[0]) if len(vals) == 1 else vals
        return range(lo, hi) if 0 <= hi - lo <= limit else None

    def visit_For(self, node):
        self.generic_visit(node)
        steps = self._count(node.iter)
        if (steps is None or node.orelse or not isinstance(node.target, ast.Name)
                or any(isinstance(n, (ast.Break, ast.Continue)) for b in node.body for n in ast.walk(b))):
            return node
        out = []
        for k in steps:
            out.append(ast.Assign(targets=[ast.Name(id=node.target.id, ctx=ast.Store())], value=ast.Constant(k)))
            out += copy.deepcopy(node.body)
        self.changed = True
        return out or [ast.Pass()]


def _unrolled(f, g):
    """``f`` with its short constant loops unrolled (:class:`_Unroll`), compiled from its source
    against the globals ``g``; None when there is nothing to unroll or no source to read."""
    if f.__closure__:
        return None
    try:
        src = textwrap.dedent(inspect.getsource(f))
    except (OSError, TypeError):
        return None
    tree = ast.parse(src)
    fdef = tree.body[0]
    if not isinstance(fdef, ast.FunctionDef):
        return None
    fdef.decorator_list = []
    if not _same_code(_code_of(tree, f.__name__), f.__code__):  # the file changed since it was imported
        return None
    tr = _Unroll(g)
    tree = ast.fix_missing_locations(tr.visit(tree))
    if not tr.changed:
        return None
    ns: dict = {}
    exec(compile(tree, inspect.getsourcefile(f) or "<kernel>", "exec"), g, ns)  # noqa: S102 (the kernel's own source)
    fn = ns[f.__name__]
    fn.__defaults__ = f.__defaults__
    return fn


def _code_of(tree, name):
    mod = compile(tree, "<kernel>", "exec")
    for c in mod.co_consts:
        if isinstance(c, types.CodeType) and c.co_name == name:
            return c
    return None


def _same_code(a, b) -> bool:
    """The same bytecode, names and constants (line numbers aside)."""
    if a is None or b is None:
        return False
    consts = [c for c in a.co_consts if not isinstance(c, types.CodeType)]
    others = [c for c in b.co_consts if not isinstance(c, types.CodeType)]
    return a.co_code == b.co_code and a.co_names == b.co_names and consts == others


_VARYING: dict = {}


def _varying_loop(f) -> bool:
    """Whether ``f`` (or a kernel it calls, short of a lane form) holds a loop of varying length:
    a ``while``, or a ``for`` over anything but ``range`` of numbers fixed in the code."""
    if f in _VARYING:
        return _VARYING[f]
    _VARYING[f] = False  # (recursion)
    found = False
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(f)))
    except (OSError, TypeError, SyntaxError):
        tree = None
    if tree is not None:
        fixed = _Unroll(f.__globals__)
        for node in ast.walk(tree):
            if isinstance(node, ast.While) or isinstance(node, ast.For) and _fixed_range(fixed, node.iter) is None:
                found = True
    if not found:
        for name in global_names(f.__code__):
            v = f.__globals__.get(name)
            if isinstance(v, CPUDispatcher) and v.py_func not in _LANE_FORMS and _varying_loop(v.py_func):
                found = True
                break
    _VARYING[f] = found
    return found


def _fixed_range(unroll, node):
    """The range of a ``for`` over numbers fixed in the code, of any length (None otherwise)."""
    return unroll._count(node, limit=1 << 40)
