"""Figures of ``drake-slide one-dof``: the template's profiles, Theorem 1's uncertainty
band and the iterative error reduction of Fig. 4.4 (pyplot, Agg)."""

from __future__ import annotations

import numpy as np


def _phase_lines(ax, plan) -> None:
    for t in (plan.T1, plan.T1 + plan.T2, plan.T1 + plan.T2 + plan.T3):
        ax.axvline(t, color="0.6", lw=0.8, ls=":")


def figure_profiles(plt, fig_data):
    """Fig. 4.2: acceleration, velocity (sliding area shaded) and position profiles."""
    plan, sim = fig_data["plan"], fig_data["nominal"]
    x = sim.dense(800)
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7.5))
    axes[0].step(x.t, x.a_f, where="post", color="tab:blue", label="finger $\\ddot q_f$")
    axes[0].step(x.t, x.a_o, where="post", color="tab:red", ls="--",
                 label="object $\\ddot q_o$")
    for level in (plan.a_o, -plan.a_o):
        axes[0].axhline(level, color="0.5", lw=0.8, ls="-.")
    axes[0].set_ylabel("acceleration [m/s$^2$]")
    axes[1].plot(x.t, x.v_f, color="tab:blue", label="finger $\\dot q_f$")
    axes[1].plot(x.t, x.v_o, color="tab:red", ls="--", label="object $\\dot q_o$")
    axes[1].fill_between(x.t, x.v_f, x.v_o, where=x.sliding, color="tab:orange", alpha=0.45,
                         label=f"relative sliding = {sim.final_d * 1e3:.3g} mm")
    axes[1].set_ylabel("velocity [m/s]")
    axes[2].plot(x.t, x.q_f, color="tab:blue", label="finger $q_f$")
    axes[2].plot(x.t, x.q_o, color="tab:red", ls="--", label="object $q_o$")
    axes[2].set_ylabel("position [m]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        _phase_lines(ax, plan)
        ax.legend(loc="best", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(
        f"1-DOF three-phase plan (Fig. 4.2): a_f = {plan.a_f:.3g}, a_o = {plan.a_o:.3g}, "
        f"a = {plan.a:.3g} m/s$^2$, d_goal = {plan.d_goal * 1e3:.3g} mm\n"
        f"T1 = {plan.T1:.3f}, T2 = {plan.T2:.3f}, T3 = {plan.T3:.3f}, T4 = {plan.T4:.3f} s",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def figure_uncertainty(plt, fig_data, epsilon):
    """Fig. 4.3: relative velocity for mu0 and mu0 (1 -+ eps), with d_2 and d_3."""
    fig, ax = plt.subplots(figsize=(7, 4))
    cases = (
        (fig_data["nominal"], "tab:orange", "$\\mu_0$ (plan)"),
        (fig_data["low_mu"], "tab:green",
         f"$\\mu_0(1-\\epsilon)$: overshoot {fig_data['d3'] * 1e3:.3g} mm = $d_3$"),
        (fig_data["high_mu"], "tab:brown",
         f"$\\mu_0(1+\\epsilon)$: undershoot {fig_data['d2'] * 1e3:.3g} mm = $d_2$"),
    )
    for sim, color, label in cases:
        x = sim.dense(800)
        ax.plot(x.t, x.d_dot, color=color, label=f"{label}; d = {sim.final_d * 1e3:.4g} mm")
    _phase_lines(ax, fig_data["plan"])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("relative velocity $\\dot d$ [m/s]")
    ax.set_title(f"Friction uncertainty eps = {epsilon:g} (Fig. 4.3, Eqs. A.1-A.2); "
                 "area under each curve = sliding distance", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_errors(plt, fig_data, rho):
    """Fig. 4.4: normalised error e_k / d_goal per iteration with the +-rho^k bounds."""
    low, high = fig_data["low_it"], fig_data["high_it"]
    k = np.arange(low.errors.size)
    kk = np.linspace(0, k[-1], 200)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].plot(kk, rho**kk, "k-", label="$\\pm\\rho^k$")
    axes[0].plot(kk, -(rho**kk), "k-")
    axes[0].plot(k, low.normalized_errors, "o-", color="tab:green",
                 label="$\\mu = \\mu_0(1-\\epsilon)$")
    axes[0].plot(k, high.normalized_errors, "s-", color="tab:brown",
                 label="$\\mu = \\mu_0(1+\\epsilon)$")
    axes[0].axhline(0, color="0.6", lw=0.8)
    axes[0].set_ylabel("$e_k / d_{goal}$")
    axes[1].semilogy(k, rho**k, "k-", label="$\\rho^k$")
    axes[1].semilogy(k, np.abs(low.normalized_errors), "o-", color="tab:green",
                     label="$|e_k|/d_{goal}$, low $\\mu$")
    axes[1].semilogy(k, np.abs(high.normalized_errors), "s-", color="tab:brown",
                     label="$|e_k|/d_{goal}$, high $\\mu$")
    for ax in axes:
        ax.set_xlabel("iteration k")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Iterative error reduction, worst cases (Fig. 4.4), rho = {rho:g}",
                 fontsize=9)
    fig.tight_layout()
    return fig
