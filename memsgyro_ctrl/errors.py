"""The toolbox's exceptions.

Every error says what was wrong and, where it can, how to put it right.
"""

from __future__ import annotations

__all__ = [
    "DivergenceError",
    "FileFormatError",
    "FunnelViolation",
    "NonFiniteStateError",
    "OutputLockedError",
    "SimulationError",
    "ValidationError",
]


class ValidationError(ValueError):
    """A parameter or argument has a value outside what is allowed.

    Attributes
    ----------
    parameter : str
        Name of the offending parameter, e.g. ``"FunnelParams.rho_0"``.
    value : object
        The value that was given.
    allowed : str
        What would have been accepted.
    """

    def __init__(self, parameter: str, value, allowed: str, hint: str | None = None):
        self.parameter = parameter
        self.value = value
        self.allowed = allowed
        shown = repr(value)
        if len(shown) > 120:  # e.g. an int of 400 digits: its start, its end, its length
            shown = f"{shown[:40]}...{shown[-20:]} ({len(shown)} characters)"
        msg = f"{parameter}: must be {allowed} (got {shown})."
        if hint:
            msg += " " + hint
        super().__init__(msg)


class FileFormatError(ValidationError):
    """A file the toolbox reads is not what it should be (truncated, corrupted, incomplete).

    Raised by :meth:`memsgyro_ctrl.SimulationResult.load` for every way a ``.npz`` file can be
    wrong: not a zip archive, truncated, a member that fails its check sum, a missing or
    extra array, an array of the wrong shape or type, metadata that is not the toolbox's.

    Attributes
    ----------
    path : str
        The file.
    problem : str
        What is wrong with it.
    """

    def __init__(self, path, problem: str, expected: str = "a file written by SimulationResult.save", hint=None):
        self.path = str(path)
        self.problem = problem
        ValueError.__init__(self, f"{self.path}: {problem}; expected {expected}."
                            + (" " + hint if hint else ""))
        self.parameter = "path"
        self.value = self.path
        self.allowed = expected


class OutputLockedError(RuntimeError):
    """Another process is writing into the same output (its lock is held).

    Attributes
    ----------
    path : str
        The lock's output (a directory or a file).
    holder : str
        Who holds it: process id, host, command and start time, as the holder recorded them.
    """

    def __init__(self, path, holder: str):
        self.path = str(path)
        self.holder = holder
        super().__init__(
            f"{self.path} is being written by another run ({holder}); wait for it to finish, or choose "
            "another output. (The lock is released when that process ends, even if it is killed.)")


class SimulationError(RuntimeError):
    """A simulation could not be carried to its end.

    Attributes
    ----------
    t : float
        Time at which the run stopped.
    partial : SimulationResult or None
        The accepted trajectory up to and including ``t``, where one exists.
    """

    def __init__(self, message: str, t: float, partial=None):
        self.t = float(t)
        self.partial = partial
        super().__init__(message)


class FunnelViolation(SimulationError):
    """The tracking error left the prescribed funnel (13).

    Attributes
    ----------
    t : float
        First sample time at which ``zeta = e_p / rho`` is outside ``(-eps_lo, eps_up)``.
    axis : int
        0 (drive) or 1 (sense): the column of the per-axis signals (``zeta[0]``, ``zeta[1]``).
    zeta : float
        The normalised error at that time.
    bounds : tuple of float
        ``(-eps_lo, eps_up)`` of that axis.
    """

    def __init__(self, t: float, axis: int, zeta: float, bounds, partial=None, context: str = ""):
        self.axis = int(axis)
        self.zeta = float(zeta)
        self.bounds = (float(bounds[0]), float(bounds[1]))
        side = "lower" if zeta <= self.bounds[0] else "upper"
        msg = (
            f"the tracking error left the prescribed funnel at t = {t:.6g} s on axis {self.axis} "
            f"({'drive' if self.axis == 0 else 'sense'}): zeta[{self.axis}] = e_p/rho = {zeta:.6g} crossed the {side} "
            f"bound {self.bounds[0] if side == 'lower' else self.bounds[1]:.6g} of "
            f"({self.bounds[0]:.6g}, {self.bounds[1]:.6g})."
        )
        if context:
            msg += " " + context
        msg += (
            " The error transform (18) is undefined outside the funnel. Pass "
            "on_violation='stop' to keep the trajectory up to this point."
        )
        super().__init__(msg, t, partial)


class NonFiniteStateError(SimulationError):
    """A state or signal became NaN or infinite.

    Attributes
    ----------
    t : float
        Time of the first non-finite value.
    where : str
        Name of the state or signal, e.g. ``"x_v[1]"``.
    """

    def __init__(self, t: float, where: str, partial=None, context: str = ""):
        self.where = where
        msg = f"the simulation produced a non-finite value in {where} at t = {t:.6g} s."
        if context:
            msg += " " + context
        super().__init__(msg, t, partial)


class DivergenceError(SimulationError):
    """A state grew beyond the divergence bound."""

    def __init__(self, t: float, where: str, value: float, bound: float, partial=None, context: str = ""):
        self.where = where
        self.value = float(value)
        self.bound = float(bound)
        msg = (
            f"the simulation diverged at t = {t:.6g} s: |{where}| = {abs(value):.3g} exceeds "
            f"the divergence bound {bound:.3g}."
        )
        if context:
            msg += " " + context
        super().__init__(msg, t, partial)
