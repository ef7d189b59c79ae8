"""Simulated teacher: reference path, hand model (intrinsic impedance, delayed loop, tremor), and the
shipped demonstration that lands."""

import hashlib
from pathlib import Path

import numpy as np
import pytest

from bic_ros.experiments.teacher_landing import profile_teacher, teacher_landings, write_landings
from bic_ros.kuka_fri_sim import BallInCupSim
from bic_ros.kuka_fri_sim.teacher import HandModel, TeacherPath, demonstrate
from bic_ros.params.nodes import hand_model, reference_path_file

SHIPPED = Path(__file__).resolve().parents[1] / "src/bic_ros/config/teacher/reference_path.yaml"
STROKES = [(0.4, 0.2, 0.0), (0.5, -0.3, 0.1), (0.3, 0.05, -0.05)]


def quiet_hand(**kwargs):
    return HandModel(**{"tremor_std": 0.0, "damping": 0.0, **kwargs})


def test_reference_is_continuous_and_rests_at_start_via_points_and_end():
    path = TeacherPath(STROKES, hold_time=0.5)
    assert path.duration == pytest.approx(1.7)
    dt = 1e-4
    t = np.arange(-0.1, path.duration + 0.1, dt)
    pos, vel = path.sample(t)
    assert np.abs(np.diff(pos, axis=0)).max() < 2.0 * dt * np.abs(vel).max()
    np.testing.assert_allclose(np.gradient(pos, dt, axis=0)[1:-1], vel[1:-1], atol=1e-3)
    for boundary, via in ((0.0, [0, 0]), (0.4, [0.2, 0]), (0.9, [-0.1, 0.1]), (1.2, [-0.05, 0.05])):
        offset, rate = path.reference(boundary)
        np.testing.assert_allclose(offset, via, atol=1e-12)
        np.testing.assert_allclose(rate, 0.0, atol=1e-12)
    np.testing.assert_allclose(pos[t < 0], 0.0)
    np.testing.assert_allclose(pos[t > 1.2], np.tile(path.end_offset, ((t > 1.2).sum(), 1)))
    second = (t > 0.4) & (t < 0.9)  # peak speed of a minimum-jerk stroke: 1.875 D / T
    assert np.linalg.norm(vel[second], axis=1).max() == pytest.approx(
        1.875 * np.hypot(0.3, 0.1) / 0.5, rel=1e-4)


def test_yaml_round_trip_and_bad_paths(tmp_path):
    path = TeacherPath(STROKES, hold_time=0.8, meta={"found_by": "test", "success": 0.9})
    path.save(tmp_path / "p.yaml")
    loaded = TeacherPath.load(tmp_path / "p.yaml")
    assert loaded == path and loaded.meta == path.meta and loaded.hold_time == 0.8
    for bad, match in (([], "non-empty"), ([(0.0, 0.1, 0.0)], "positive"),
                       ([(0.3, np.nan, 0.0)], "NaN"), ([(0.3, 0.1)], r"\[duration, dy, dz\]")):
        with pytest.raises(ValueError, match=match):
            TeacherPath(bad)
    with pytest.raises(ValueError, match="hold_time"):
        TeacherPath(STROKES, hold_time=-1.0)
    (tmp_path / "bad.yaml").write_text("strokes: [[0.3, 0.1, 0.0]]\nspeed: 3\n")
    with pytest.raises(ValueError, match="unknown teacher path keys"):
        TeacherPath.load(tmp_path / "bad.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="strokes"):
        TeacherPath.load(tmp_path / "list.yaml")


def test_spring_and_damper_forces_act_in_y_z_only():
    path = TeacherPath(STROKES)
    start = np.array([0.7, 0.05, 0.3])
    hand = quiet_hand(stiffness=2000.0)
    hand.reset(start, 10.0, path)
    w = hand.wrench(10.0, start + [0.03, 0.01, -0.02])  # reference = start at t0
    np.testing.assert_allclose(w, [0.0, -20.0, 40.0, 0.0, 0.0, 0.0])
    damped = HandModel(stiffness=0.0, damping=100.0, tremor_std=0.0)
    damped.reset(start, 0.0, path)
    damped.wrench(0.0, start)
    w = damped.wrench(0.01, start + [0.0, 0.001, 0.0])  # measured 0.1 m/s in y, reference ~0
    ref_rate = path.reference(0.01)[1]
    np.testing.assert_allclose(w[1:3], 100.0 * (ref_rate - [0.1, 0.0]), atol=1e-9)
    np.testing.assert_array_equal(damped.wrench(0.01, start + [0.0, 0.001, 0.0]), w)  # same stamp


def tremor(hand, dt, n):
    start = np.zeros(3)
    hand.reset(start, 0.0, TeacherPath([(1.0, 0.0, 0.0)]))
    return np.array([hand.wrench(k * dt, start) for k in range(n)])


def test_tremor_is_deterministic_per_seed_and_has_the_set_std_and_bandwidth():
    kwargs = dict(stiffness=0.0, damping=0.0, tremor_std=0.8, tremor_bandwidth=10.0)
    a = tremor(HandModel(seed=3, **kwargs), 0.01, 20000)
    np.testing.assert_array_equal(a, tremor(HandModel(seed=3, **kwargs), 0.01, 20000))
    assert not np.allclose(a, tremor(HandModel(seed=4, **kwargs), 0.01, 20000))
    np.testing.assert_array_equal(a[:, [0, 3, 4, 5]], 0.0)
    force = a[:, 1:3]
    np.testing.assert_allclose(force.std(axis=0), 0.8, rtol=0.05)
    rho = np.array([np.corrcoef(f[:-1], f[1:])[0, 1] for f in force.T])
    np.testing.assert_allclose(-np.log(rho) / (2 * np.pi * 0.01), 10.0, rtol=0.1)  # corner, Hz
    fast = tremor(HandModel(seed=3, **kwargs), 0.001, 20000)[:, 1:3]  # 20 s at 1 kHz
    np.testing.assert_allclose(fast.std(axis=0), 0.8, rtol=0.15)


def test_bad_hand_parameters_and_calls():
    with pytest.raises(ValueError, match="stiffness"):
        HandModel(stiffness=-1.0)
    with pytest.raises(ValueError, match="tremor_bandwidth"):
        HandModel(tremor_bandwidth=0.0)
    with pytest.raises(ValueError, match="unknown HandModel keys"):
        HandModel.from_dict({"stiffnes": 1000.0})
    hand = HandModel()
    with pytest.raises(ValueError, match="reset"):
        hand.wrench(0.0, np.zeros(3))
    hand.reset(np.zeros(3), 0.0, TeacherPath(STROKES))
    with pytest.raises(ValueError, match="measured_position"):
        hand.wrench(0.0, np.zeros(2))
    with pytest.raises(ValueError, match="start_position"):
        hand.reset([0.0, np.nan, 0.0], 0.0, TeacherPath(STROKES))


@pytest.fixture(scope="module")
def shipped_demos():
    path = TeacherPath.load(SHIPPED)
    sim = BallInCupSim()
    return path, sim, [demonstrate(sim, path, HandModel(seed=seed)) for seed in range(6)]


def test_shipped_path_lands_the_ball_for_the_default_hand_and_most_tremor_seeds(shipped_demos):
    path, sim, demos = shipped_demos
    assert demos[0].ball_in_cup and demos[0].safety_stop is None
    assert abs(demos[0].crossing.distance) < sim.config.game.cup_outer_radius
    assert sum(d.ball_in_cup for d in demos[1:]) >= 4
    assert sim.mode == "execution"
    for demo in demos:
        assert demo.peak_joint_speed_ratio.max() < 1.0  # within every rated joint speed


def test_recording_is_100_hz_in_the_y_z_plane(shipped_demos):
    path, sim, demos = shipped_demos
    demo = demos[0]
    assert len(demo.times) == round((path.duration + 1.0) / sim.config.cycle_time) + 1
    np.testing.assert_allclose(np.diff(demo.times), sim.config.cycle_time, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(demo.quaternions_xyzw, axis=1), 1.0, atol=1e-9)
    x_drift = np.abs(demo.positions[:, 0] - demo.positions[0, 0]).max()
    assert x_drift < 0.01  # x held at 5000 N/m: drift of a few mm, not the notes' 15 mm
    assert np.ptp(demo.positions[:, 1:], axis=0).min() > 0.1  # while y and z move > 10 cm
    np.testing.assert_allclose(demo.positions[-1, 1:], demo.reference_positions[-1, 1:], atol=0.01)
    np.testing.assert_array_equal(demo.hand_wrenches[:, [0, 3, 4, 5]], 0.0)


# sha256 of demonstrate()'s arrays (times, positions, quaternions, hand wrenches, ball) for the ideal
# profile's sim and hand with seed 0 and the shipped path, computed with the hand model of 234c2e0
# (before the delayed loop and the band-limited tremor existed), on the host it was recorded on; and
# the same demonstration on a host whose floating point ends in other last bits (an AMD EPYC with AVX2
# and FMA, a fresh install of the pinned dependencies, where b3a0930 itself computes it: the arrays
# agree to ~1e-15, e.g. the rim crossing 0.0088517796564133 and 0.008851779656411986 m). A third digest
# means another host, or a change to the ideal hand.
IDEAL_DEMONSTRATION_SHA256 = {"afebfc63012950c3dd6dd44715de23f59d794f830ff72506892938e786fcabc6",
                              "c10a28b613e4a46bdeb45fe7a7ea09ff21f2783ebad644ebf4cb096d311fd9b5"}


def test_the_ideal_profiles_demonstration_is_bit_for_bit_the_one_before_the_human_hand():
    sim, teacher = profile_teacher("ideal", 0)
    hand = hand_model(teacher)
    assert hand == HandModel()  # the ideal profile's hand is the model's defaults
    assert (hand.feedback_stiffness, hand.tremor_frequency) == (0.0, 0.0)
    result = demonstrate(sim, TeacherPath.load(reference_path_file(teacher)), hand)
    digest = hashlib.sha256()
    for array in (result.times, result.positions, result.quaternions_xyzw, result.hand_wrenches,
                  result.ball_relative_to_rim):
        digest.update(np.ascontiguousarray(array).tobytes())
    assert digest.hexdigest() in IDEAL_DEMONSTRATION_SHA256 and result.ball_in_cup


def test_a_band_tremor_has_its_std_and_the_autocorrelation_and_band_power_of_its_closed_form():
    f0, fc, dt, n = 10.0, 2.0, 0.01, 60000
    force = tremor(HandModel(stiffness=0.0, damping=0.0, tremor_std=0.1, tremor_bandwidth=fc,
                             tremor_frequency=f0, seed=5), dt, n)[:, 1:3]
    np.testing.assert_allclose(force.std(axis=0), 0.1, rtol=0.05)
    lags = np.arange(1, 16)
    expected = np.exp(-2 * np.pi * fc * lags * dt) * np.cos(2 * np.pi * f0 * lags * dt)
    for f in force.T:
        f = f - f.mean()
        rho = np.array([np.dot(f[:-k], f[k:]) / np.dot(f, f) for k in lags])
        np.testing.assert_allclose(rho, expected, atol=0.05)  # ~4 standard errors at n = 60000
        power = np.abs(np.fft.rfft(f)) ** 2
        freq = np.fft.rfftfreq(len(f), dt)
        band = power[(freq >= f0 - fc) & (freq <= f0 + fc)].sum() / power[1:].sum()
        # a Lorentzian of half width fc at f0 and its image at -f0: half its power within f0 +- fc
        image = (np.arctan((f0 + fc + f0) / fc) - np.arctan((f0 - fc + f0) / fc)) / np.pi
        assert band == pytest.approx(0.5 + image, abs=0.03)
        assert 8.0 <= freq[np.argmax(np.convolve(power, np.ones(50) / 50, "same"))] <= 12.0


def test_the_delayed_loop_pushes_back_by_its_stiffness_on_the_error_sensed_its_delay_ago():
    dt, delay = 0.01, 0.1
    hand = HandModel(stiffness=0.0, damping=0.0, tremor_std=0.0, feedback_stiffness=800.0,
                     feedback_delay=delay)
    start = np.zeros(3)
    hand.reset(start, 0.0, TeacherPath([(100.0, 0.0, 0.0)]))  # a path that stays at the start
    error = np.random.default_rng(2).standard_normal((3000, 2)).cumsum(axis=0) * 1e-4  # a random walk
    forces = np.array([hand.wrench(k * dt, np.r_[0.0, -error[k]])[1:3] for k in range(len(error))])
    shift = round(delay / dt)
    np.testing.assert_allclose(forces[shift:], 800.0 * error[:-shift], atol=1e-9)
    np.testing.assert_allclose(forces[:shift], np.tile(800.0 * error[0], (shift, 1)))  # the first error
    lags = np.arange(0, 30)
    correlation = [np.dot(forces[k:, 0] - forces[:, 0].mean(), error[:len(error) - k, 0]) for k in lags]
    assert lags[int(np.argmax(correlation))] == shift
    between = HandModel(stiffness=0.0, damping=0.0, tremor_std=0.0, feedback_stiffness=800.0,
                        feedback_delay=0.105)  # halfway between two calls: the mean of their errors
    between.reset(start, 0.0, TeacherPath([(100.0, 0.0, 0.0)]))
    late = np.array([between.wrench(k * dt, np.r_[0.0, -error[k]])[1:3] for k in range(100)])
    np.testing.assert_allclose(late[12:], 800.0 * 0.5 * (error[1:89] + error[2:90]), atol=1e-9)


def test_a_held_offset_meets_the_intrinsic_stiffness_at_once_and_both_stiffnesses_after_the_delay():
    dt, delay, offset = 0.01, 0.1, np.array([0.0, 0.004, -0.002])
    hand = HandModel(stiffness=500.0, damping=25.0, tremor_std=0.0, feedback_stiffness=300.0,
                     feedback_delay=delay, seed=1)
    start = np.array([0.5, 0.0, 0.4])
    hand.reset(start, 0.0, TeacherPath([(100.0, 0.0, 0.0)]))
    times = np.arange(0.0, 1.0, dt)
    forces = np.array([hand.wrench(t, start + (offset if t >= 0.5 - 1e-9 else 0.0))[1:3] for t in times])
    step = int(np.argmin(np.abs(times - 0.5)))
    np.testing.assert_allclose(forces[:step], 0.0, atol=1e-12)
    np.testing.assert_allclose(forces[step + 1:step + 10], -500.0 * offset[1:] * np.ones((9, 1)), atol=1e-9)
    static = forces[step + 11:]  # the delayed loop has caught up: F / x = K + K_f
    np.testing.assert_allclose(static / -offset[1:], 800.0, rtol=1e-9)


def test_the_landing_table_records_each_seeds_demonstration_and_names_a_bad_path(tmp_path):
    rows = teacher_landings("ideal", [0])
    assert rows[0].landed and rows[0].safety_stop is None
    assert rows[0].crossing_miss == pytest.approx(0.0088517796564133)  # the digest's demonstration
    paths = write_landings(rows, tmp_path, "landing_ideal")
    assert "| 0 | yes | +0.9 |" in paths["md"].read_text() and "Landed: 1 of 1." in paths["md"].read_text()
    assert paths["csv"].read_text().splitlines()[1].startswith("0,True,0.0088")
    with pytest.raises(OSError, match="nowhere.yaml"):
        teacher_landings("ideal", [0], path_file=str(tmp_path / "nowhere.yaml"))
