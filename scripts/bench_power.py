#!/usr/bin/env python3
"""Print timing figures of bic_ros.power for the thesis' problem size (2 DoFs x 55 kernels).

Figures: one PoWER update with a memory of 8 (target < 1 ms), episodic (the thesis' eq-36
returns) and with rewards per time step; sampling the correlated noise of one rollout; the
other algorithms' updates for comparison. Each figure is the median over repeated calls.

    .venv/bin/python scripts/bench_power.py [--repeats 2000] [--steps 500 2300]
"""

from __future__ import annotations

import time

import numpy as np

from bic_ros.cli import ArgumentParser, positive_int
from bic_ros.power import ExplorationNoise, beta_from_rewards, make_optimizer

N_DOFS, N_KERNELS, MEMORY = 2, 55, 8


def median_us(function, repeats: int) -> float:
    """Median wall time of ``function()`` in microseconds."""
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        function()
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


def gaussian_basis(n_steps: int) -> np.ndarray:
    """A normalised, phase-gated Gaussian basis like a DMP's φ(t) (shape (n_steps, 55))."""
    x = np.exp(-np.log(100.0) * np.linspace(0.0, 1.0, n_steps))
    centres = np.exp(-np.log(100.0) * np.linspace(0.0, 1.0, N_KERNELS))
    widths = 1.0 / (0.4 * np.append(-np.diff(centres), centres[-2] - centres[-1])) ** 2
    psi = np.exp(-widths * (x[:, None] - centres) ** 2)
    return psi / psi.sum(axis=1, keepdims=True) * x[:, None]


def tell_us(opt, reward_shape: tuple[int, ...], positive: bool, repeats: int,
            rng: np.random.Generator) -> float:
    """Median time of ``opt.tell`` in steady state: memories are full before timing starts."""
    for _ in range(MEMORY):
        opt.tell(opt.ask(), rng.random(reward_shape))
    times = np.empty(repeats)
    for i in range(repeats):
        params = opt.ask()
        rewards = rng.random(reward_shape) if positive else -rng.random(reward_shape)
        start = time.perf_counter()
        opt.tell(params, rewards)
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


def main() -> None:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=positive_int, default=2000)
    parser.add_argument("--steps", type=positive_int, nargs="+", default=[500, 2300],
                        help="reward time steps T for the per-step figures")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    noise = ExplorationNoise.correlated(N_KERNELS, gamma=[1e-3, 4e-4])
    sample_rng = np.random.default_rng(1)

    print(f"bic_ros.power timings, {N_DOFS} DoFs x {N_KERNELS} kernels = {noise.n_params} "
          f"parameters, median of {args.repeats} calls")
    fixed = [("build correlated noise (Cholesky of R, once)",
              lambda: ExplorationNoise.correlated(N_KERNELS, [1.0, 1.0]), 200),
             ("sample noise for one rollout", lambda: noise.sample(sample_rng, 1), args.repeats),
             (f"beta of eq 40 over {MEMORY} rewards",
              lambda: beta_from_rewards(rng.random(12), MEMORY), args.repeats)]
    for label, function, repeats in fixed:
        print(f"  {label:46s}: {median_us(function, repeats):9.1f} us")

    rows = [("power", None, {"n_best": MEMORY}, f"PoWER update, memory {MEMORY}, episodic")]
    rows += [("power", steps, {"n_best": MEMORY}, f"PoWER update, memory {MEMORY}, T = {steps}")
             for steps in args.steps]
    rows += [("pi2", args.steps[0], {"batch_size": 10},
              f"PI2 update, 10 rollouts, T = {args.steps[0]}"),
             ("erwr", None, {"batch_size": 10}, "eRWR update, 10 rollouts, episodic"),
             ("vpg", None, {"batch_size": 10, "learning_rate": 1e-9}, "VPG update, 10 rollouts"),
             ("enac", None, {"batch_size": 10, "learning_rate": 1e-9}, "eNAC update, 10 rollouts")]
    for name, steps, settings, label in rows:
        if steps is not None:
            settings = {**settings, "basis": gaussian_basis(steps)}
        opt = make_optimizer(name, theta0=rng.normal(size=noise.n_params), noise=noise, seed=0,
                             **settings)
        shape = (opt.batch_size,) if steps is None else (opt.batch_size, steps)
        repeats = args.repeats if steps is None or steps <= 500 else max(args.repeats // 4, 50)
        figure = tell_us(opt, shape, name in ("power", "erwr"), repeats, rng)
        print(f"  {label:46s}: {figure:9.1f} us")


if __name__ == "__main__":
    main()
