"""The result of a simulation: every state and every signal of the diagram, by name."""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field

import control as ct
import numpy as np

from .errors import ValidationError
from .params import Config

__all__ = ["FORMAT", "SimulationResult"]

#: The ``format`` field of the files :meth:`SimulationResult.save` writes.
FORMAT = "memsgyro_ctrl.SimulationResult/2"

_INDEXED = re.compile(r"^(?P<base>.+)\[(?P<i>\d+)\]$")


@dataclass
class SimulationResult:
    """Every state and signal of a run, by name, on the sample times ``t``.

    The arrays are those of the diagram that ran: ``states`` (n, nx) in the order of
    ``state_labels`` (python-control's labels, ``block_state``), ``outputs`` (n, ny), every block
    output in the order of ``output_labels`` (the bare signal name, ``block.signal`` where two blocks
    output the same name). A signal family is an attribute: ``res.e_p`` is the (n, 2) array of
    ``e_p[0]`` (drive) and ``e_p[1]`` (sense); the paper's loop has ``x_p, x_v, F, xi, x_pd,
    x_pd_dot, x_pd_ddot, e_p, rho, zeta, z, alpha, abar, abar_dot, F_hat, h_sq, u, e_v, v, u_q``
    (the backstepping baseline has ``alpha_dot`` instead of the filter's and the funnel's signals,
    and ``rho, zeta`` from the funnel monitor). :meth:`signal` returns any signal or state.

    ``violation`` is ``None`` or a dict ``{t, axis, zeta, kind, where}`` when the run was stopped
    early with ``on_violation="stop"``.
    """

    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    state_labels: list
    state_names: list
    output_labels: list
    config: Config | None = None
    controller: str | None = "ppc"
    estimator: str | None = "mlp"
    quantizer: str | None = "log"
    engine: str = "fast"
    mode: str = "continuous"
    dt: float = 1e-4
    violation: dict | None = None
    info: dict = field(default_factory=dict)
    system_name: str = ""

    def __post_init__(self):
        self._out_index = {n: k for k, n in enumerate(self.output_labels)}
        self._state_index = {n: k for k, n in enumerate(self.state_labels)}
        names = list(self.state_names)
        self._state_name_index = {n: k for k, n in enumerate(names) if names.count(n) == 1}

    @classmethod
    def from_signals(cls, t, signals: dict, states: dict | None = None, config: Config | None = None,
                     dt: float | None = None, **kw) -> SimulationResult:
        """A result from arrays by name: a measured run, or a synthetic one for the metrics.

        ``signals`` and ``states`` map a family name to an (n,) or (n, k) array (``{"e_p": ...}``
        gives ``e_p[0]``, ``e_p[1]``). Keywords (``controller``, ``mode`` ...) are the result's fields.

        Examples
        --------
        >>> import numpy as np
        >>> r = SimulationResult.from_signals(np.arange(3) * 0.1, {"u_q": np.array([[1.0, 0], [1, 0], [2, 0]])})
        >>> r.u_q.shape
        (3, 2)
        """
        t = np.asarray(t, dtype=float).reshape(-1)

        def columns(d):
            labels, cols = [], []
            for name, arr in (d or {}).items():
                a = np.asarray(arr, dtype=float)
                if a.shape[0] != t.size:
                    raise ValidationError(f"signals['{name}']", f"array of shape {a.shape}",
                                          f"an array of {t.size} rows, one per sample of t")
                if a.ndim == 1:
                    labels.append(name)
                    cols.append(a)
                else:
                    a = a.reshape(t.size, -1)
                    labels += [f"{name}[{i}]" for i in range(a.shape[1])]
                    cols += [a[:, i] for i in range(a.shape[1])]
            arr = np.stack(cols, axis=1) if cols else np.zeros((t.size, 0))
            return labels, arr

        out_labels, Y = columns(signals)
        st_labels, X = columns(states)
        if dt is None:
            dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        kw.setdefault("controller", None)
        kw.setdefault("estimator", None)
        kw.setdefault("quantizer", None)
        return cls(t, X, Y, st_labels, st_labels, out_labels, config=config, dt=dt, **kw)

    # -- signals by name ---------------------------------------------------------------
    def signal(self, name: str) -> np.ndarray:
        """A signal or state by name: ``"e_p[0]"`` -> (n,); a family ``"e_p"`` -> (n, k).

        Outputs are looked up first, then states (python-control's label ``gyro_x_p[0]`` or the
        block's own name ``W[0]``).
        """
        if name in self._out_index:
            return self.outputs[:, self._out_index[name]]
        if name in self._state_index:
            return self.states[:, self._state_index[name]]
        if name in self._state_name_index:
            return self.states[:, self._state_name_index[name]]
        fam = self._family(name)
        if fam:
            return np.stack([self.signal(n) for n in fam], axis=1)
        raise ValidationError("signal", name, f"a signal of this run {self.signal_families()}",
                              hint="res.output_labels and res.state_labels list every name.")

    def _family(self, base: str) -> list:
        out = []
        i = 0
        while True:
            n = f"{base}[{i}]"
            if n in self._out_index or n in self._state_name_index or n in self._state_index:
                out.append(n)
                i += 1
            else:
                return out

    def signal_families(self) -> list:
        """The names of the signal families (``e_p``, ``u_q`` ...) and scalar signals of the run."""
        fams = []
        for n in self.output_labels:
            m = _INDEXED.match(n)
            b = m.group("base") if m else n
            if b not in fams:
                fams.append(b)
        return fams

    def has(self, name: str) -> bool:
        """True when the run has the signal, state or family ``name``."""
        try:
            self.signal(name)
            return True
        except ValidationError:
            return False

    def __getattr__(self, name):
        if name.startswith("_") or name in {f for f in type(self).__dataclass_fields__}:
            raise AttributeError(name)
        prop = getattr(type(self), name, None)
        if isinstance(prop, property):  # a property that failed: say why, not "no signal"
            prop.fget(self)
        try:
            return self.signal(name)
        except ValidationError:
            raise AttributeError(
                f"this run has no signal '{name}'; its signals are {self.signal_families()}") from None

    # -- convenience -----------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.t.shape[0]

    @property
    def completed(self) -> bool:
        """True when the run reached its final time."""
        return self.violation is None

    @property
    def est_state(self) -> np.ndarray:
        """The estimator's adapted parameters as (n, 2, ne): W per axis (MLP, ne = 1) or the
        RBFNN's weight vectors (found by the estimator's state names ``W[i]`` or ``w1[j], w2[j]``)."""
        if "W[0]" in self._state_name_index:
            return np.stack([self.signal("W[0]"), self.signal("W[1]")], axis=1)[:, :, None]
        if "w1[0]" in self._state_name_index:
            w1, w2 = self.signal("w1"), self.signal("w2")
            return np.stack([w1, w2], axis=1)
        raise AttributeError("this run has no estimator states (W[i] or w1[j], w2[j])")

    @property
    def eps_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Funnel bounds ``(-eps_lo rho, eps_up rho)`` as two (n, 2) arrays.

        From the run's configuration, or else from the limits of its ``zeta`` signals (the PPC
        block's funnel, recorded in ``info["limits"]``).
        """
        if self.config is not None:
            f = self.config.funnel
            return -np.asarray(f.eps_lo) * self.rho, np.asarray(f.eps_up) * self.rho
        lim = self.info.get("limits", {})
        if not all(f"zeta[{i}]" in lim for i in range(2)) or not self.has("rho"):
            raise AttributeError("eps_bounds needs the run's Config or limits on zeta[0], zeta[1] and the signal rho "
                                 "(this run has neither)")
        lo = np.array([lim[f"zeta[{i}]"][0] for i in range(2)])
        hi = np.array([lim[f"zeta[{i}]"][1] for i in range(2)])
        return lo * self.rho, hi * self.rho

    def window(self, t_from: float = 0.0, t_to: float = math.inf) -> np.ndarray:
        """Boolean mask of the samples with ``t_from <= t <= t_to``."""
        return (self.t >= t_from - 1e-12) & (self.t <= t_to + 1e-12)

    def plot(self, signals=None, ax=None):
        """The usual view: ``plotting.result_view`` (errors in their funnels, u and Q(u)); returns the Axes."""
        from .plotting import result_view

        return result_view(self, signals=signals, ax=ax)

    def _repr_html_(self) -> str:
        from ._repr import result_html

        return result_html(self)

    def __repr__(self) -> str:
        state = "complete" if self.completed else f"stopped at t={self.violation['t']:.4g} ({self.violation['kind']})"
        struct = f"{self.controller}/{self.estimator}/{self.quantizer or 'none'}" if self.controller else self.system_name
        return (f"SimulationResult({struct}, engine={self.engine}, mode={self.mode}, n={self.n}, "
                f"t=[{self.t[0]:.4g}, {self.t[-1]:.4g}], {state})")

    # -- conversions -----------------------------------------------------------------
    def to_timeresponse(self, signals=None) -> ct.TimeResponseData:
        """The run as python-control ``TimeResponseData``: the signals as outputs, every state a state.

        Parameters
        ----------
        signals : list of str, optional
            The outputs to keep, by name or family (``["e_p", "u_q[1]"]``); default every signal.
            ``res.to_timeresponse(["e_p", "u_q"]).plot()`` draws those four outputs with
            python-control's own plot.

        Examples
        --------
        >>> import memsgyro_ctrl as mg
        >>> tr = mg.simulate(mg.presets.paper(), T=0.01).to_timeresponse(["e_p", "u_q"])
        >>> tr.output_labels, tr.nstates
        (['e_p[0]', 'e_p[1]', 'u_q[0]', 'u_q[1]'], 8)
        """
        if signals is None:
            names = list(self.output_labels)
        else:
            if isinstance(signals, str):
                signals = [signals]
            names = []
            for s_ in signals:
                fam = [s_] if s_ in self._out_index else self._family(s_)
                fam = [n for n in fam if n in self._out_index]
                if not fam:
                    raise ValidationError("signals", s_, f"a signal of this run {self.signal_families()}")
                names += [n for n in fam if n not in names]
        Y = self.outputs[:, [self._out_index[n] for n in names]]
        struct = f"{self.controller}/{self.estimator}/{self.quantizer or 'none'}" if self.controller else self.system_name
        return ct.TimeResponseData(self.t, Y.T, self.states.T, None, output_labels=names,
                                   state_labels=list(self.state_labels), title=f"{struct} ({self.engine}, {self.mode})",
                                   sysname=self.system_name or None, issiso=False)

    def to_pandas(self):
        """The run as a ``pandas.DataFrame`` indexed by ``t``: one column per signal, then the states
        that are not also signals (by python-control's state label)."""
        import pandas as pd

        data = {n: self.outputs[:, k] for k, n in enumerate(self.output_labels)}
        for k, (lab, nm) in enumerate(zip(self.state_labels, self.state_names)):
            if nm not in self._out_index:
                data[lab] = self.states[:, k]
        return pd.DataFrame(data, index=pd.Index(self.t, name="t"))

    def truncated(self, k: int) -> SimulationResult:
        """The run up to and including sample ``k``."""
        sl = slice(0, k + 1)
        out = SimulationResult(self.t[sl], self.states[sl], self.outputs[sl], self.state_labels, self.state_names,
                               self.output_labels, self.config, self.controller, self.estimator, self.quantizer,
                               self.engine, self.mode, self.dt, None, dict(self.info), self.system_name)
        return out

    # -- files ---------------------------------------------------------------------------
    def _meta(self) -> dict:
        return {
            "format": FORMAT, "config": None if self.config is None else self.config.to_dict(),
            "controller": self.controller, "estimator": self.estimator, "quantizer": self.quantizer,
            "engine": self.engine, "mode": self.mode, "dt": self.dt, "violation": self.violation, "info": self.info,
            "system_name": self.system_name, "state_labels": list(self.state_labels),
            "state_names": list(self.state_names), "output_labels": list(self.output_labels),
        }

    def save(self, path, overwrite: bool = False) -> str:
        """Write the run as a compressed ``.npz`` (arrays plus JSON metadata; no pickle).

        The file is written atomically: into a temporary file beside ``path``, flushed to disk
        and renamed over ``path``, so that an interrupted save leaves the old file (or no file)
        and never a partial one.

        Raises
        ------
        FileExistsError
            ``path`` exists and ``overwrite`` is False.
        FileNotFoundError
            The directory of ``path`` does not exist.
        """
        from ._io import atomic_file

        path = os.fspath(path)
        if not path.endswith(".npz"):
            path += ".npz"
        if os.path.exists(path) and not overwrite:
            raise FileExistsError(f"{path} exists; pass overwrite=True to replace it.")
        with atomic_file(path, "wb") as fh:
            np.savez_compressed(fh, meta=np.array(json.dumps(self._meta(), default=_json_default)), t=self.t,
                                states=self.states, outputs=self.outputs)
        return path

    @classmethod
    def load(cls, path) -> SimulationResult:
        """Read a run written by :meth:`save` (``allow_pickle=False``), checking all of it.

        Raises
        ------
        FileNotFoundError
            ``path`` does not exist.
        FileFormatError
            For every other way the file can be wrong, naming the file and what is wrong:
            not a zip archive (empty, truncated, a text file), a corrupted member, a missing
            array, an array of the wrong shape or type, missing or invalid metadata.
        """
        from ._io import read_npz, saved_run_fields

        path = os.fspath(path)
        f = saved_run_fields(path, read_npz(path), FORMAT)
        return cls(f["t"], f["states"], f["outputs"], f["state_labels"], f["state_names"], f["output_labels"],
                   f["config"], f["controller"], f["estimator"], f["quantizer"], f["engine"], f["mode"], f["dt"],
                   f["violation"], f["info"], f["system_name"])


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
