"""Benchmark of bic_ros.dmp: fit and replay time, section-2.3 metrics, ball-in-a-cup fit error.

Issue 3 targets, 6 DoFs x 55 kernels from a 3 s, 100 Hz demonstration: fit < 5 ms and
replay < 5 ms. Prints figures only (no pass/fail); run with

    .venv/bin/python scripts/bench_dmp.py
"""

import numpy as np

from bic_ros.cli import ArgumentParser
from bic_ros.dmp import (
    DiscreteDMP,
    QuaternionDMP,
    learning_time,
    median_runtime,
    retrieval_time_per_step,
    rms_error,
    rms_error_dtw,
    rms_jerk,
    rotations,
)

REPEATS = 21


def min_jerk(t, duration):
    s = np.clip(t / duration, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def strokes(t, plan):
    """Chain of minimum-jerk strokes: plan rows (duration, displacement per DoF...)."""
    y = np.zeros((t.size, len(plan[0]) - 1))
    start = 0.0
    for duration, *displacement in plan:
        y += min_jerk(t - start, duration)[:, None] * displacement
        start += duration
    return y


def six_dof_demo(t):
    """3 s: 0.2 s rest, 2.6 s of strokes in 6 DoFs (x, y, z and three rotation-vector axes), 0.2 s rest."""
    rng = np.random.default_rng(3)
    durations = [0.45, 0.55, 0.5, 0.6, 0.5]
    plan = [(d, *rng.uniform(-0.3, 0.3, 6)) for d in durations]
    return strokes(t - 0.2, plan)


def ball_in_a_cup(t):
    """The feasibility study's kind of swing: 5 strokes, 2.26 s, 0.45 m in y, 0.2 m in z."""
    plan = [(0.35, -0.15, 0.0), (0.5, 0.45, 0.05), (0.45, -0.35, 0.08), (0.5, 0.12, 0.07),
            (0.46, -0.05, -0.02)]
    return strokes(t, plan)


def on_demo_clock(dmp, trajectory, t_ref, reference):
    times = trajectory.t + dmp.timing.start
    inside = times <= t_ref[-1]
    expected = np.column_stack([np.interp(times[inside], t_ref, column) for column in reference.T])
    return expected, trajectory.y[inside], times[inside]


def main(argv=None):
    ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)  # --help; no options
    t = np.arange(0.0, 3.0 + 1e-9, 0.01)
    demo = six_dof_demo(t)
    dmp = DiscreteDMP(6, 55)
    fit_s = learning_time(dmp, t, demo, repeats=REPEATS)
    dmp.fit(t, demo)
    print("== 6 DoF x 55 kernels, 3 s demonstration at 100 Hz (targets: fit < 5 ms, replay < 5 ms)")
    print(f"fit (LWR, eqs 11-14, incl. spline derivatives and onset detection): {fit_s * 1e3:.2f} ms")
    for dt in (0.001, 0.01):
        # Defaults bind this iteration's dt and theta to each timed call.
        cold = median_runtime(
            lambda dt=dt: (setattr(dmp, "_feature_cache", (None, None)), dmp.rollout(dt)), REPEATS)
        theta = dmp.get_weights_flat()
        warm = median_runtime(lambda dt=dt, theta=theta: dmp.rollout(dt, weights=theta + 1.0), REPEATS)
        print(f"replay of {dmp.tau:.2f} s at dt = {dt * 1e3:.0f} ms (RK4, substeps <= 2 ms): "
              f"{cold * 1e3:.2f} ms first, {warm * 1e3:.2f} ms for new weights on the same timing (PoWER)")
    euler = median_runtime(lambda: dmp.rollout(0.01, integrator="euler"), 5)
    print(f"replay with Euler (0.1 ms substeps): {euler * 1e3:.2f} ms")
    step_s = retrieval_time_per_step(dmp, 0.001)
    print(f"online step(1 ms) (retrieval time per step): {step_s * 1e6:.1f} us")

    print("== section 2.3 metrics of that replay against the demonstration")
    fine_t = np.arange(0.0, 3.0 + 1e-9, 0.001)
    expected, replayed, _ = on_demo_clock(dmp, dmp.rollout(0.001), fine_t, six_dof_demo(fine_t))
    print(f"RMS error {rms_error(expected, replayed) * 1e3:.3f} (units of the demo x 1e-3)")
    dtw_error = rms_error_dtw(expected[::10], replayed[::10])
    print(f"RMS error after DTW (10 ms samples) {dtw_error * 1e3:.3f} (x 1e-3)")
    replay = dmp.rollout(0.01)
    print(f"RMS jerk: demonstration {rms_jerk(t, demo):.1f}, replay {rms_jerk(replay.t, replay.y):.1f} "
          "(units/s^3)")
    print(f"learning time {fit_s * 1e3:.2f} ms, retrieval time per 1 ms step {step_s * 1e6:.1f} us")

    print("== ball-in-a-cup swing (2.26 s, 100 Hz): max fit error y / z, RMS error, RMS jerk of the replay")
    t_bic = np.arange(0.0, 2.3, 0.01)
    print(f"  (RMS jerk of the demonstration: {rms_jerk(t_bic, ball_in_a_cup(t_bic)):.1f} m/s^3)")
    t_ref = np.arange(0.0, 2.3, 0.0005)
    for n_kernels, width_scale in [(55, 0.3), (55, 0.4), (55, 0.6), (55, 1.0), (55, 1.6), (30, 0.4),
                                   (30, 1.0), (80, 0.4)]:
        fitted = DiscreteDMP(2, n_kernels, width_scale=width_scale).fit(t_bic, ball_in_a_cup(t_bic))
        expected, replayed, _ = on_demo_clock(fitted, fitted.rollout(0.001), t_ref, ball_in_a_cup(t_ref))
        worst = np.abs(replayed - expected).max(axis=0) * 1e3
        replay = fitted.rollout(0.01)
        print(f"  {n_kernels} kernels, width scale {width_scale}: {worst[0]:5.2f} / {worst[1]:5.2f} mm, "
              f"RMS {rms_error(expected, replayed) * 1e3:5.2f} mm, "
              f"RMS jerk {rms_jerk(replay.t, replay.y):6.1f} m/s^3")

    print("== QuaternionDMP (Ude 2014), 2 s turn of 1.1 rad, 55 kernels")
    t_q = np.arange(0.0, 2.0 + 1e-9, 0.01)
    s = min_jerk(t_q, 2.0)
    q = rotations.from_rotation_vector(np.column_stack([0.8 * s, 0.4 * np.sin(np.pi * s), -0.5 * s]))
    orientation = QuaternionDMP()
    print(f"fit {learning_time(orientation, t_q, q, repeats=REPEATS) * 1e3:.2f} ms, "
          f"replay at 10 ms {median_runtime(lambda: orientation.rollout(0.01), 5) * 1e3:.1f} ms, "
          f"step(1 ms) {retrieval_time_per_step(orientation, 0.001) * 1e6:.1f} us")


if __name__ == "__main__":
    main()
