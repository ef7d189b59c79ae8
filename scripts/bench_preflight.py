#!/usr/bin/env python3
"""The two policies for an unsafe sample, measured on the initial rollouts of case A (prints figures).

    python scripts/bench_preflight.py [--seeds 1 2] [--rollouts 25] [--limit 0.98]

For each seed and rollout the search's ε (β = 1, θ = θ₀: case A's 11 initial rollouts are of
this kind) is checked by the pre-flight twin, and the two policies are compared:

* scale (what the session does): the twin runs per rollout and how much of ‖ε‖ is kept;
* reject and resample: redraws ε (``default_rng([seed, rollout, draw])``, as a search would have to
  give it) until one passes: the draws and twin runs per rollout.

Prints the rejection rate, the cost of each policy, and the exploration each keeps.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bic_ros.cli import ArgumentParser, non_negative_int, positive_float, positive_int
from bic_ros.learning.trial import node_values, search_settings, trial_setup
from bic_ros.power.search import PolicySearch

REPO_DEMO = "data/demos/teacher_demo"


def main() -> None:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=non_negative_int, nargs="+", default=[1, 2])
    p.add_argument("--rollouts", type=positive_int, default=25)
    p.add_argument("--limit", type=positive_float, default=0.98)
    p.add_argument("--max-draws", type=positive_int, default=20)
    args = p.parse_args()
    logic = node_values("logic", {"bag_path": REPO_DEMO, "preflight_limit": args.limit})
    setup = trial_setup(logic)
    check, theta0 = setup.preflight, setup.policy.theta0
    rejected, scale_runs, kept, draws, started = 0, [], [], [], time.monotonic()
    for seed in args.seeds:
        search = PolicySearch.build(search_settings(node_values("power", {"seed": seed}), logic),
                                    setup.policy.weights)
        for k in range(args.rollouts):
            eps = search.ask(k).noise
            runs = check.twin_runs
            safe = check.make_safe(theta0, eps)
            scale_runs.append(check.twin_runs - runs)
            kept.append(np.linalg.norm(safe.noise) / np.linalg.norm(eps))
            rejected += safe.scale < 1.0
            for draw in range(args.max_draws):  # reject and resample: the first sample is ε itself
                noise = eps if draw == 0 else search.optimizer.explore(np.random.default_rng([seed, k, draw]))
                if check.predict(theta0 + noise).worst <= check.limit:
                    break
            draws.append(draw + 1)  # one twin run per draw
    n = len(kept)
    print(f"{n} samples (seeds {args.seeds}, rollouts 0..{args.rollouts - 1}, theta0, beta 1), "
          f"limit {args.limit}: {rejected} predicted over it ({rejected / n:.0%})")
    shrunk = [x for x in kept if x < 1]
    print(f"scale:    {np.mean(scale_runs):.2f} twin runs per rollout; |eps'| / |eps| mean "
          f"{np.mean(kept):.3f}, over the rejected {np.mean(shrunk) if shrunk else float('nan'):.3f}")
    print(f"resample: {np.mean(draws):.2f} draws (= twin runs) per rollout, at most {max(draws)}; "
          f"|eps| kept whole, drawn from the Gaussian truncated to the safe set")
    print(f"{check.twin_runs} twin runs (resampling's cached where scaling ran them) in "
          f"{time.monotonic() - started:.1f} s wall")


if __name__ == "__main__":
    main()
