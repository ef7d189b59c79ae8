#!/usr/bin/env python3
"""Via-point benchmark (Theodorou et al. 2010; thesis Figure 17): PoWER, PI², eNAC, VPG and CMA-ES.

Learns the task of :mod:`bic_ros.power.via_point` with each algorithm for several seeds and
writes, to ``--out`` (default ``runs/via_point/``):

- ``learning_curves.csv``: rollouts, then per algorithm the mean and std over seeds of the cost
  J(θ_k) of the noiseless policy after the last update within that many rollouts, and J*.
- ``via_point.png``: (a) the initial and learned trajectories of the first seed with the via
  point, (b) the mean learning curves on a log scale against the optimum J*.

It prints, per algorithm, the rollouts to converge (median and range over seeds of the first
update after which the noiseless policy passes within ``--via-tolerance`` of the via point, and
of the first with J(θ_k) ≤ ``--converge-factor`` × J*), the final cost and via-point error, and
the CPU time.

    .venv/bin/python scripts/via_point.py [--seeds 10] [--rollouts 1000] [--out runs/via_point]
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from bic_ros.cli import ArgumentParser, positive_float, positive_int
from bic_ros.power.via_point import (VIA_POSITION, VIA_TIME, ViaPointTask, learning_curve,
                                     minimum_jerk)

LABELS = {"power": "PoWER", "pi2": "PI²", "enac": "eNAC", "vpg": "VPG", "cma": "CMA-ES"}


def cost_at(grid: np.ndarray, rollouts: np.ndarray, costs: np.ndarray) -> np.ndarray:
    """Cost of the policy in force after ``grid`` rollouts (the last update not beyond them)."""
    return costs[np.searchsorted(rollouts, grid, side="right") - 1]


def first_rollouts(rollouts: np.ndarray, reached: np.ndarray) -> float:
    """Rollouts at the first update where ``reached`` holds; inf if never."""
    hit = np.flatnonzero(reached)
    return float(rollouts[hit[0]]) if hit.size else float("inf")


def summary(values: list[float]) -> str:
    """Median (min-max), converged/all of rollout counts."""
    v = np.array(values)
    return f"{np.median(v):5.0f} ({v.min():.0f}-{v.max():.0f}) {np.isfinite(v).sum()}/{v.size}"


def plot(path: Path, task: ViaPointTask, grid: np.ndarray, mean_costs: dict[str, np.ndarray],
         final_thetas: dict[str, np.ndarray], optimum: np.ndarray, n_seeds: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_traj, ax_learn) = plt.subplots(1, 2, figsize=(11, 4.2))
    fine_t = np.linspace(0.0, task.times[-1], 200)
    ax_traj.plot(fine_t, minimum_jerk(fine_t), color="0.6", ls=":", label="demonstration")
    ax_traj.plot(task.times, task.perform(task.theta0), color="0.3", label="initial policy")
    for name, theta in final_thetas.items():
        ax_traj.plot(task.times, task.perform(theta), label=LABELS[name])
    ax_traj.plot(task.times, task.perform(optimum), "k--", lw=0.8, label="optimum")
    ax_traj.plot([VIA_TIME], [VIA_POSITION], "kx", ms=10, mew=2, label="via point")
    ax_traj.set(xlabel="t [s]", ylabel="y", title="a) trajectories after learning (seed 0)")
    ax_traj.legend(fontsize=8)
    for name, costs in mean_costs.items():
        ax_learn.semilogy(grid, costs, label=LABELS[name])
    ax_learn.axhline(task.cost(optimum), color="k", ls="--", lw=0.8, label="optimum J*")
    ax_learn.set(xlabel="rollouts", ylabel="cost J of the noiseless policy",
                 title=f"b) learning curves, mean over {n_seeds} seeds")
    ax_learn.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=positive_int, default=10)
    parser.add_argument("--rollouts", type=positive_int, default=1000)
    parser.add_argument("--algorithms", nargs="+", default=list(LABELS), choices=list(LABELS))
    parser.add_argument("--converge-factor", type=positive_float, default=5.0,
                        help="cost criterion: J(theta) <= factor x J*")
    parser.add_argument("--via-tolerance", type=positive_float, default=0.005,
                        help="via-point criterion: |y(0.3 s) - 0.25| <= tolerance")
    parser.add_argument("--out", type=Path, default=Path("runs/via_point"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    task = ViaPointTask()
    optimum = task.optimum()
    optimum_cost = task.cost(optimum)
    print(f"via-point task: {task.n_kernels} kernels, dt {task.dt * 1e3:g} ms; initial cost "
          f"{task.initial_cost:.4g} (via error {task.via_error(task.theta0) * 1e3:.1f} mm); "
          f"optimum J* {optimum_cost:.4g} (via error {task.via_error(optimum) * 1e3:.3f} mm)")
    print(f"{args.seeds} seeds x {args.rollouts} rollouts. Rollouts to converge: median (range) "
          f"converged/seeds")
    print(f"{'':10s} {f'via error <= {args.via_tolerance * 1e3:g} mm':>22s} "
          f"{f'J <= {args.converge_factor:g} J*':>22s} {'final J/J*':>11s} "
          f"{'final |via| mm mean/max':>24s} {'CPU s':>6s}")

    grid = np.arange(0, args.rollouts + 1, 10)
    columns: dict[str, np.ndarray] = {"rollouts": grid}
    mean_costs, final_thetas = {}, {}
    for name in args.algorithms:
        start = time.process_time()
        curves, to_via, to_cost, final_via = [], [], [], []
        for seed in range(args.seeds):
            run = learning_curve(name, seed, args.rollouts, task)
            curves.append(cost_at(grid, run.rollouts, run.costs))
            near = np.abs(run.via_errors) <= args.via_tolerance
            to_via.append(first_rollouts(run.rollouts, near))
            cheap = run.costs <= args.converge_factor * optimum_cost
            to_cost.append(first_rollouts(run.rollouts, cheap))
            final_via.append(abs(run.via_errors[-1]) * 1e3)
            if seed == 0:
                final_thetas[name] = run.theta
        curves = np.array(curves)
        mean_costs[name] = curves.mean(axis=0)
        columns[f"{name}_mean"], columns[f"{name}_std"] = curves.mean(axis=0), curves.std(axis=0)
        print(f"{LABELS[name]:10s} {summary(to_via):>22s} {summary(to_cost):>22s} "
              f"{curves[:, -1].mean() / optimum_cost:11.2f} "
              f"{np.mean(final_via):15.2f} /{np.max(final_via):6.2f} "
              f"{time.process_time() - start:6.1f}")
    columns["optimum"] = np.full(grid.shape, optimum_cost)

    csv_path = args.out / "learning_curves.csv"
    with open(csv_path, "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(list(columns))
        writer.writerows(zip(*(np.asarray(c).tolist() for c in columns.values()), strict=True))
    png_path = args.out / "via_point.png"
    plot(png_path, task, grid, mean_costs, final_thetas, optimum, args.seeds)
    print(f"wrote {csv_path} and {png_path}")


if __name__ == "__main__":
    main()
