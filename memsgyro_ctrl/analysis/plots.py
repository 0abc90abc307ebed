"""Figures of the linear analysis (matplotlib; every function returns its ``Figure``)."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .describing import LogQuantizerNonlinearity, describing_function_numeric
from .plant import coriolis_coupling, plant_ss, resonances

__all__ = [
    "plant_frequency_grid",
    "plot_circle_check",
    "plot_describing_function",
    "plot_floquet",
    "plot_loop_bode",
    "plot_margins",
    "plot_plant_bode",
]


def _plt():
    import matplotlib.pyplot as plt

    return plt


def plant_frequency_grid(res, n_log: int = 1500, n_peak: int = 801) -> np.ndarray:
    """A log grid from 1 to 300 rad/s, refined linearly over +-20 half-power bandwidths of each resonance."""
    w = [np.logspace(0, math.log10(300.0), n_log)]
    for wd, z in zip(res.damped, res.damping_ratio):
        bw = max(2 * z * wd, 1e-6)
        w.append(np.linspace(wd - 20 * bw, wd + 20 * bw, n_peak))
    return np.unique(np.concatenate(w))


def plot_plant_bode(cfg, omega=None):
    """Bode plot of the gyroscope's transfer matrix ``P(s)`` (u_q -> x_p), resonances marked.

    Top: magnitudes of the four entries; with ``Omega_z = 0`` dashed for the coupling terms.
    Middle: phases. Bottom: ``|P21 - P12|``, the signature of the rotation (zero without it).
    """
    plt = _plt()
    res = resonances(cfg)
    w = plant_frequency_grid(res) if omega is None else np.asarray(omega, float)
    R = plant_ss(cfg)(1j * w)
    cc = coriolis_coupling(cfg, w)
    fig, axs = plt.subplots(3, 1, figsize=(8.5, 9.5), sharex=True, constrained_layout=True)
    names = {(0, 0): "P11: u1 -> x_p1 (drive)", (1, 1): "P22: u2 -> x_p2 (sense)",
             (0, 1): "P12: u2 -> x_p1 (coupling)", (1, 0): "P21: u1 -> x_p2 (coupling)"}
    colors = {(0, 0): "C0", (1, 1): "C1", (0, 1): "C2", (1, 0): "C3"}
    for (i, j), lab in names.items():
        axs[0].semilogx(w, 20 * np.log10(np.abs(R[i, j])), color=colors[(i, j)], lw=1.2, label=lab)
        axs[1].semilogx(w, np.degrees(np.angle(R[i, j])), color=colors[(i, j)], lw=1.2, label=lab)
    smax = ct.singular_values_response(plant_ss(cfg), w).magnitude[0, 0]
    axs[0].semilogx(w, 20 * np.log10(smax), color="k", lw=0.6, alpha=0.5, label="sigma_max P")
    axs[0].semilogx(w, 20 * np.log10(np.abs(cc["P12_norot"])), "k--", lw=0.9, label="P12 = P21 with Omega_z = 0")
    axs[2].semilogx(w, 20 * np.log10(np.maximum(cc["asym"], 1e-300)), "C4", lw=1.2,
                    label=f"|P21 - P12|, Omega_z = {cfg.plant.Omega_z:g}")
    axs[2].semilogx(w, 20 * np.log10(np.abs(cc["P21"])), color="C3", lw=0.8, alpha=0.6, label="|P21| for scale")
    for k, (wd, wu, pk, g) in enumerate(zip(res.damped, res.undamped, res.peaks, res.peak_gain_db)):
        tag = "drive" if k == 0 else "sense"
        for ax in axs:
            ax.axvline(wd, color="0.5", ls=":", lw=0.9)
        axs[0].plot(pk, g, "v", color="k", ms=7, label=f"{tag} resonance: peak of sigma_max at {pk:.4f} rad/s (sqrt eig K: {wu:.4f})")
    axs[0].set_ylabel("magnitude [dB]")
    axs[1].set_ylabel("phase [deg] (wrapped)")
    axs[1].set_yticks([-180, -90, 0, 90, 180])
    axs[2].set_ylabel("|P21 - P12| [dB]")
    axs[2].set_xlabel("frequency [rad/s] (nondimensional time)")
    axs[0].set_title("Gyroscope P(s) from u_q to x_p: resonances and the Coriolis coupling")
    for ax in axs:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5, loc="lower left")
    return fig


def _time_colors(times):
    plt = _plt()
    t = np.asarray(times)
    span = (t.max() - t.min()) or 1.0
    return [plt.cm.viridis((tk - t.min()) / span) for tk in t]


def plot_loop_bode(fl):
    """Overlay, along the orbit, of the loop-at-a-time loops ``L_1``, ``L_2`` and ``sigma_max(S)``."""
    plt = _plt()
    w = fl.omega
    cols = _time_colors(fl.times)
    fig, axs = plt.subplots(3, 2, figsize=(11, 9), sharex=True, constrained_layout=True)
    for k, t in enumerate(fl.times):
        m = fl.margins[k]
        for i in range(2):
            L = m["axes"][i]["response"]
            axs[0, i].semilogx(w, 20 * np.log10(np.abs(L)), color=cols[k], lw=1, label=f"t = {t:.3f} s")
            axs[1, i].semilogx(w, np.degrees(np.unwrap(np.angle(L))), color=cols[k], lw=1)
            wgc = m["axes"][i]["wgc"]
            if np.isfinite(wgc):
                axs[0, i].plot(wgc, 0.0, "o", color=cols[k], ms=4)
        axs[2, 0].semilogx(w, 20 * np.log10(m["sigma_S"]), color=cols[k], lw=1, label=f"t = {t:.3f} s")
        axs[2, 1].semilogx(w, 20 * np.log10(m["sigma_T"]), color=cols[k], lw=1)
    eta = float(np.max(fl.eta))
    axs[2, 1].axhline(20 * np.log10(1 / eta), color="r", ls="--", lw=1, label=f"1/eta = {1 / eta:.1f} (circle bound)")
    for i in range(2):
        axs[0, i].axhline(0, color="k", lw=0.6)
        axs[1, i].axhline(-180, color="k", lw=0.6, ls="--")
        axs[0, i].set_title(f"L{i + 1}: loop at u_q[{i}] ({'drive' if i == 0 else 'sense'}), other loop closed")
        axs[0, i].set_ylabel("|L| [dB]")
        axs[1, i].set_ylabel("phase L [deg]")
    axs[2, 0].set_ylabel("sigma_max S [dB]")
    axs[2, 1].set_ylabel("sigma_max T [dB]")
    axs[2, 0].set_title("input sensitivity S = (I + L)^-1")
    axs[2, 1].set_title("complementary sensitivity T = L (I + L)^-1")
    for ax in axs[2]:
        ax.set_xlabel("frequency [rad/s]")
    for ax in axs.ravel():
        ax.grid(True, which="both", alpha=0.3)
    axs[0, 0].legend(fontsize=7, ncol=2)
    axs[2, 1].legend(fontsize=7)
    fig.suptitle("Frozen-time loops broken at the plant input, along the orbit (markers: gain crossover)")
    return fig


def plot_margins(fl):
    """Margins along the orbit: phase margins, gain margins, sensitivity peak, circle margin, slowest pole."""
    plt = _plt()
    rows = fl.table()
    t = np.array([r["t"] for r in rows])
    fig, axs = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    for i, mk in ((1, "o-"), (2, "s-")):
        axs[0, 0].plot(t, [r[f"pm{i}_deg"] for r in rows], mk, label=f"PM{i} (loop {i})")
        gm = np.array([r[f"gm{i}_db"] for r in rows])
        axs[0, 1].plot(t, np.where(np.isfinite(gm), gm, np.nan), mk, label=f"GM{i} (no point: no phase crossover, GM = inf)")
        axs[1, 1].plot(t, [r[f"sm{i}"] for r in rows], mk, label=f"min |1 + L{i}| (loop {i})")
    axs[0, 0].set_ylabel("phase margin [deg]")
    axs[0, 1].set_ylabel("gain margin [dB] (< 0: decrease margin)")
    axs[1, 0].plot(t, [r["S_peak_db"] for r in rows], "d-", color="C3", label="peak sigma_max S")
    axs[1, 0].set_ylabel("sensitivity peak [dB]")
    ax2 = axs[1, 0].twinx()
    ax2.plot(t, [r["max_re_pole"] for r in rows], "^--", color="C4", label="slowest closed-loop pole Re")
    ax2.set_ylabel("max Re(pole) [1/s]")
    axs[1, 1].plot(t, [r["circle_margin"] for r in rows], "x-", color="C5", label="circle margin 1/(eta ||T||)")
    axs[1, 1].axhline(1.0, color="r", ls="--", lw=1, label="circle criterion limit (1)")
    axs[1, 1].set_ylabel("margin [-]")
    for ax in axs[1]:
        ax.set_xlabel("t [s] (point of the orbit)")
    h1, l1 = axs[1, 0].get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    axs[1, 0].legend(h1 + h2, l1 + l2, fontsize=8)
    for ax in (axs[0, 0], axs[0, 1], axs[1, 1]):
        ax.legend(fontsize=8)
    for ax in axs.ravel():
        ax.grid(True, alpha=0.3)
    fig.suptitle("Loop margins at the plant input along the orbit (frozen time, quantizer as gain 1)")
    return fig


def plot_circle_check(fl):
    """Nyquist curves of ``L_1, L_2`` near -1 with the circle-criterion disk of the sector ``[1-eta, 1+eta]``."""
    plt = _plt()
    cols = _time_colors(fl.times)
    eta = float(np.max(fl.eta))
    a, b = 1 - eta, 1 + eta
    c, r = -(1 / a + 1 / b) / 2, (1 / a - 1 / b) / 2
    fig, axs = plt.subplots(1, 2, figsize=(11, 6.2), constrained_layout=True)
    th = np.linspace(0, 2 * np.pi, 400)
    for i in range(2):
        ax = axs[i]
        for k, t in enumerate(fl.times):
            L = fl.margins[k]["axes"][i]["response"]
            ax.plot(L.real, L.imag, color=cols[k], lw=1, label=f"t = {t:.3f} s")
        ax.fill(c + r * np.cos(th), r * np.sin(th), color="r", alpha=0.5, zorder=5,
                label=f"disk on [-1/(1-eta), -1/(1+eta)], eta = {eta:.4f}")
        ax.plot([-1], [0], "k+", ms=12, zorder=6, label="-1")
        ax.set_xlim(-2.5, 0.5)
        ax.set_ylim(-1.5, 1.5)
        ax.set_aspect("equal")
        ax.set_xlabel("Re L(jw) [-]")
        ax.set_ylabel("Im L(jw) [-]")
        ax.set_title(f"Nyquist of L{i + 1} near -1 (w > 0)")
        ax.grid(True, alpha=0.3)
    h, lab = axs[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="outside lower center", ncol=5, fontsize=7.5)
    fig.suptitle("Circle criterion for the LQ sector: the curves must keep out of the red disk "
                 "(MIMO test: eta ||T||_inf < 1)")
    return fig


def plot_describing_function(cfg, amplitudes=None, axis: int = 0):
    """Describing function ``N(A)`` of the LQ against amplitude, with its sector and dead zone.

    The exact staircase formula for the unbounded LQ and for the bounded one of ``cfg``;
    crosses: the numerical Fourier coefficient (midpoint rule) as a check.
    """
    plt = _plt()
    Fu = LogQuantizerNonlinearity(cfg.quantizer.u_min[axis], cfg.quantizer.level_ratio[axis], None)
    Fb = LogQuantizerNonlinearity.from_config(cfg, axis)
    A = np.logspace(math.log10(0.3 * Fu.dead_zone), 5, 3000) if amplitudes is None else np.asarray(amplitudes, float)
    fig, ax = plt.subplots(figsize=(8.5, 5), constrained_layout=True)
    ax.semilogx(A, [Fu.describing_function(a) for a in A], "C0", lw=1.2, label="N(A), unbounded LQ (exact)")
    if Fb.levels is not None:
        ax.semilogx(A, [Fb.describing_function(a) for a in A], "C1", lw=1.2,
                    label=f"N(A), N = {Fb.levels} levels (saturates at u_N = {Fb(1e300):.3g})")
    An = np.logspace(math.log10(0.8 * Fu.dead_zone), 4, 25)
    ax.semilogx(An, [describing_function_numeric(Fu, a, 40000) for a in An], "kx", ms=6,
                label="numerical Fourier coefficient")
    lo, hi = Fu.sector
    ax.axhspan(lo, hi, color="g", alpha=0.15, label=f"sector [1 - eta, 1 + eta] = [{lo:.4f}, {hi:.4f}]")
    ax.axvline(Fu.dead_zone, color="r", ls="--", lw=1, label=f"dead zone u_min/(1+eta) = {Fu.dead_zone:.4f}")
    ax.set_xlabel("amplitude A of u [-]")
    ax.set_ylabel("describing function N(A) [-]")
    ax.set_ylim(-0.05, 1.15)
    ax.set_title(f"Logarithmic quantizer, axis {axis + 1}: u_min = {Fu.u_min:g}, d = {Fu.level_ratio:g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    return fig


def plot_floquet(of, fl=None):
    """Frozen-time ``max Re eig A(t)`` over one period of the orbit against the Floquet decay rate.

    Right: resolved Floquet exponents ``ln(mu)/T`` (imaginary parts modulo ``2 pi/T``) and the
    QR characteristic exponents, with the frozen-time eigenvalues of the period as a cloud.
    """
    plt = _plt()
    r = of.result
    fig, axs = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    t = of.frozen_t - of.orbit.t0
    axs[0].plot(t, of.frozen_max_re, "C0", lw=1.2, label="frozen time: max Re eig A(t)")
    axs[0].axhline(0, color="k", lw=0.7)
    axs[0].axhline(-r.decay_rate, color="C3", ls="--", lw=1.5,
                   label=f"Floquet: ln(max|mu|)/T = {-r.decay_rate:.2f} 1/s")
    axs[0].axhline(of.frozen_max_re.mean(), color="C2", ls=":", lw=1.5,
                   label=f"mean of frozen max Re = {of.frozen_max_re.mean():.2f} 1/s")
    axs[0].set_xlabel("t - t0 [s] (one period of the reference, disturbance off)")
    axs[0].set_ylabel("growth rate [1/s]")
    axs[0].set_title("Frozen time vs the periodic orbit")
    axs[0].legend(fontsize=8)
    axs[0].grid(True, alpha=0.3)
    E = of.frozen_eigs
    axs[1].plot(E.real.ravel(), E.imag.ravel(), ".", color="0.65", ms=2.5, label="frozen eig A(t) over the period")
    if fl is not None:
        P = fl.poles()
        axs[1].plot(P.real.ravel(), P.imag.ravel(), "+", color="C0", ms=5, alpha=0.7,
                    label="frozen closed-loop poles, run with disturbance")
    ex = r.exponents[r.resolved]
    axs[1].plot(ex.real, ex.imag, "o", color="C3", ms=7, zorder=5, label="Floquet exponents ln(mu)/T (resolved)")
    axs[1].plot(of.qr_exponents, np.zeros_like(of.qr_exponents), "x", color="k", ms=8, zorder=6,
                label="characteristic exponents (QR)")
    axs[1].set_xlabel("Re [1/s]")
    axs[1].set_ylabel("Im [rad/s]")
    axs[1].set_title(f"Floquet exponents, T = {r.period:.4f} s, spectral radius {r.spectral_radius:.3g}")
    axs[1].legend(fontsize=8, loc="lower left")
    axs[1].grid(True, alpha=0.3)
    return fig
