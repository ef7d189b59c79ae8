"""The 1 kHz loop's floating-point results, pinned: speed work on the step must not change a bit.

Every other determinism test compares a run with another run of the same code; these compare the
simulator with itself before its speed work. A short commanded swing (execution mode, the FRI
handshake, 1.5 s of a y-z oscillation, 0.3 s hold) is run under each configuration the learning
loop uses, and a sha256 is taken of every cycle's measurement (pose, joints, torques, external
wrench, rejection), of the plant's whole state after each cycle, and of the KRC's peaks and the
ground truth at the end.

The reference is the code of :data:`REFERENCE_COMMIT`. :data:`DIGESTS` are its digests on the
host class that runs this project's CI (AMD EPYC with AVX2 and FMA, the second digest of
IDEAL_DEMONSTRATION_SHA256 in tests/test_kuka_fri_sim_teacher.py); on a host whose floating point
ends in other last bits, that commit's code (``git archive``, same interpreter and dependencies)
computes the reference digests here, so a difference is always a change of the step's arithmetic,
which is a change of what the nodes receive.
"""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from bic_ros.kuka_fri_sim import BallInCupSim, SimConfig, execute_trajectory
from bic_ros.learning.preflight import ArmTwin
from bic_ros.learning.trial import node_values
from bic_ros.params.nodes import SCHEMAS, sim_config
from bic_ros.params.profiles import load_profile

SEED = 5
REFERENCE_COMMIT = "f65a5b2"
DIGESTS = {
    "ideal": "564e6d7b88d47994",
    "feedforward_full": "21bab4c059c692bd",
    "realistic": "07a0e01e7f34dc08",
    "safety_stop": "f5fc8c9986496e72",
    "twin": "c90e724e4aac755d",
}


def realistic_config() -> SimConfig:
    """The realistic profile's simulator, camera off (the step's arithmetic, not the rendering)."""
    return sim_config(node_values("fri_sim", load_profile("realistic", SCHEMAS).get("fri_sim"),
                                  {"seed": SEED, "camera_enabled": False}))


def swing(start_position: np.ndarray, start_quaternion: np.ndarray, seconds: float = 1.5,
          amplitude: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    """A y-z oscillation about the start pose, one pose per 10 ms cycle, ramped in over 1 s."""
    t = np.arange(0.0, seconds, 0.01)
    positions = np.tile(start_position, (len(t), 1))
    ramp = np.minimum(1.0, t)
    positions[:, 1] += amplitude * np.sin(2 * np.pi * 1.3 * t) * ramp
    positions[:, 2] += 0.5 * amplitude * np.sin(2 * np.pi * 2.6 * t) * ramp
    return positions, np.tile(start_quaternion, (len(t), 1))


def digest_of_swing(config: SimConfig, amplitude: float = 0.15) -> tuple[str, str | None]:
    """The digest of the swing's cycles, and the KRC's safety stop if it raised one."""
    sim = BallInCupSim(config)
    sim.reset(SEED)
    digest = hashlib.sha256()
    plain_cycle = sim.cycle

    def recorded_cycle(*args, **kwargs):
        m = plain_cycle(*args, **kwargs)
        d = sim.data
        for array in (m.tcp_position, m.tcp_quaternion_xyzw, m.joint_positions, m.joint_velocities,
                      m.joint_torques, m.external_wrench, d.qpos, d.qvel, d.qfrc_applied):
            digest.update(np.asarray(array, dtype=float).tobytes())
        digest.update(repr((m.rejection, m.safety_stop, m.command_applied)).encode())
        return m

    sim.cycle = recorded_cycle
    first = sim.cycle()
    path = swing(first.tcp_position, first.tcp_quaternion_xyzw, amplitude=amplitude)
    result = execute_trajectory(sim, *path, hold_time=0.3)
    digest.update(np.concatenate([result.peak_joint_speed_ratio, result.peak_joint_torque_ratio]).tobytes())
    digest.update(repr(sim.ground_truth_report()).encode())
    sim.close()
    return digest.hexdigest()[:16], result.safety_stop


def twin_digest() -> str:
    sim = BallInCupSim(SimConfig())
    first = sim.cycle()
    sim.close()
    twin = ArmTwin()
    peaks = twin.predict(*swing(first.tcp_position, first.tcp_quaternion_xyzw, seconds=3.0))
    twin.close()
    digest = hashlib.sha256(np.concatenate([peaks.speed, peaks.torque, peaks.position]).tobytes()
                            + repr(peaks.stop).encode())
    return digest.hexdigest()[:16]


@cache
def digests() -> dict[str, str]:
    """Every case's digest by the code this process imports (computed once per process); a swing
    that stops where it should not, or runs on where it should stop, gives that instead."""

    def swing_case(config: SimConfig, amplitude: float, stops: bool) -> str:
        digest, stop = digest_of_swing(config, amplitude)
        return digest if (stop is not None) == stops else f"safety stop: {stop}"

    return {"ideal": swing_case(SimConfig(), 0.15, False),
            "feedforward_full": swing_case(SimConfig(feedforward="full"), 0.15, False),
            "realistic": swing_case(realistic_config(), 0.15, False),
            "safety_stop": swing_case(SimConfig(), 0.35, True), "twin": twin_digest()}


@cache
def reference_digests_here() -> dict[str, str]:
    """:func:`digests` computed on this host by the code of :data:`REFERENCE_COMMIT`."""
    from bic_ros.code_at_commit import environment, exported_commit

    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"import {Path(__file__).stem} as t; print(json.dumps(t.digests()))")
    with exported_commit(REFERENCE_COMMIT) as tree:
        done = subprocess.run([sys.executable, "-c", code], cwd=tree, env=environment(tree), check=True,
                              capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def assert_reference(name: str, digest: str) -> None:
    """``digest`` is the reference's: the pinned one, or (another host) the reference code's here."""
    if digest != DIGESTS[name]:
        reference = reference_digests_here()[name]
        assert digest == reference, f"{name}: the step computes other bits than {REFERENCE_COMMIT}"


@pytest.mark.parametrize("name", ["ideal", "feedforward_full", "realistic", "safety_stop", "twin"])
def test_each_case_gives_the_reference_digest(name):
    """A swing (without a stop; "safety_stop": into one, then the brakes) and the twin's peaks."""
    assert_reference(name, digests()[name])


def test_the_reference_code_computes_the_pinned_digests_on_this_host_class():
    """The pins are f65a5b2's own digests (a host of another class has other ones: not checked)."""
    here = digests()
    if here != DIGESTS:
        pytest.skip(f"this host's floating point gives other digests than the pinned ones: {here}")
    assert reference_digests_here() == DIGESTS
