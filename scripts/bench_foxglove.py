#!/usr/bin/env python3
"""Benchmark: what the Foxglove bridge costs the running graph; prints figures, asserts nothing.

    python scripts/bench_foxglove.py [--rollouts 4] [--repeats 2] [--out docs/results/foxglove/bench.md]

Runs the main job (``scripts/bringup.py``, lock-step, vision reward so the Kinect renders in every
case, the shipped demonstration, seed 0) three ways, ``--repeats`` times each, interleaved:
without the bridge, with ``--foxglove`` and no client, and with a WebSocket client (subprotocol
``foxglove.sdk.v1``) subscribed to the camera and the scene. The real-time factor of a run is its
rollouts' sim time over their wall time (``sim_time`` / ``wall_time`` of ``rollouts.jsonl``, so the
start-up does not count). On a shared machine the wall time moves with the other users' load, so
the CPU time of the whole graph (every node, bringup, start-up included: ``getrusage`` of the
reaped process tree) per rollout is given too: it depends far less on what else runs, and so is the
bridge's own CPU time from the end of the first rollout to the end of the last (its process, sampled
from ``/proc`` every 0.5 s: its start-up, imports and model, is left out). Each run is on
``ROS_DOMAIN_ID`` (default 21) with a fresh ``BIC_ROS_HOME``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import resource
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from bic_ros.cli import ArgumentParser, domain_id, positive_int

REPO = Path(__file__).resolve().parents[1]
CASES = ("without bridge", "bridge, no client", "bridge, client on camera + scene")
WATCHED = ("/camera/color/image_raw", "/bic_ros/scene")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _client(port: int, stop: threading.Event, counts: dict) -> None:
    import websockets

    while not stop.is_set():
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                          max_size=None)
        except OSError:
            await asyncio.sleep(0.3)
            continue
        subscribed = set()
        try:
            async with ws:
                while not stop.is_set():
                    try:
                        frame = await asyncio.wait_for(ws.recv(), 0.5)
                    except TimeoutError:
                        continue
                    if isinstance(frame, str):
                        message = json.loads(frame)
                        subs = [{"id": c["id"], "channelId": c["id"]} for c in message.get("channels", [])
                                if c["topic"] in WATCHED and c["id"] not in subscribed]
                        if subs:
                            subscribed.update(s["id"] for s in subs)
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    else:
                        counts["messages"] += 1
                        counts["bytes"] += len(frame)
        except websockets.ConnectionClosed:
            pass


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _rollouts_in(journal: Path) -> int:
    return sum('"type": "rollout"' in line for line in journal.read_text().splitlines())


def _descendants(pid: int) -> list[int]:
    try:
        children = [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []
    return children + [d for c in children for d in _descendants(c)]


def _bridge_cpu(root: int) -> float | None:
    """CPU seconds of the bridge process under ``root`` so far, or None while there is none."""
    for pid in _descendants(root):
        try:
            if b"bic_ros.nodes.foxglove_node" in Path(f"/proc/{pid}/cmdline").read_bytes():
                fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except OSError:
            continue
    return None


def run_once(case: int, rollouts: int, domain: int) -> dict:
    home = Path(tempfile.mkdtemp(prefix="bench_foxglove_"))
    port = free_port()
    args = ["--headless", "--demo", str(REPO / "data/demos/teacher_demo"), "--reward", "vision",
            "--seed", "0", "--rollouts", str(rollouts), "--run-dir", str(home / "run")]
    if case:
        args += ["--foxglove", "--set", f"foxglove.port={port}"]
    env = dict(os.environ, BIC_ROS_HOME=str(home), ROS_DOMAIN_ID=str(domain), MUJOCO_GL="egl")
    stop, counts = threading.Event(), {"messages": 0, "bytes": 0}
    client = threading.Thread(target=lambda: asyncio.run(_client(port, stop, counts)), daemon=True)
    if case == 2:
        client.start()
    started, cpu_before = time.monotonic(), _children_cpu()
    command = ["timeout", "-k", "10", "900", sys.executable, str(REPO / "scripts/bringup.py"), *args]
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = home / "run" / "rollouts.jsonl"
    bridge_cpu, first = 0.0, None  # first: (bridge CPU, rollouts) when the first rollout was written
    while proc.poll() is None:  # the bridge's last reading before bringup stops it
        bridge_cpu = _bridge_cpu(proc.pid) or bridge_cpu
        if first is None and journal.exists():
            first = (bridge_cpu, _rollouts_in(journal))
        time.sleep(0.5)
    code = proc.returncode
    total, cpu = time.monotonic() - started, _children_cpu() - cpu_before
    stop.set()
    if case == 2:
        client.join(5)
    records = [json.loads(line) for line in (home / "run" / "rollouts.jsonl").read_text().splitlines()]
    rollout_records = [r for r in records if r["type"] == "rollout"]
    sim = sum(r["sim_time"] for r in rollout_records)
    wall = sum(r["wall_time"] for r in rollout_records)
    return {"case": CASES[case], "code": code, "rtf": sim / wall, "rollout_wall": wall / len(rollout_records),
            "total_wall": total, "cpu_per_rollout": cpu / len(rollout_records),
            "bridge_cpu_per_rollout": (bridge_cpu - first[0]) / max(1, len(rollout_records) - first[1])
            if first else 0.0,
            "client_messages": counts["messages"], "client_mb": counts["bytes"] / 1e6}


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rollouts", type=positive_int, default=4)
    p.add_argument("--repeats", type=positive_int, default=2)
    p.add_argument("--domain", type=domain_id, default=int(os.environ.get("ROS_DOMAIN_ID", 21)))
    p.add_argument("--out", type=Path, help="also write the table (markdown) here")
    args = p.parse_args(argv)
    results = []
    for repeat in range(args.repeats):
        for case in range(len(CASES)):
            r = run_once(case, args.rollouts, args.domain)
            results.append(r)
            print(f"repeat {repeat + 1}, {r['case']}: exit {r['code']}, real-time factor {r['rtf']:.3f}, "
                  f"{r['rollout_wall']:.2f} s per rollout, {r['total_wall']:.1f} s in all, "
                  f"graph CPU {r['cpu_per_rollout']:.2f} s per rollout "
                  f"(bridge {r['bridge_cpu_per_rollout']:.2f} s)"
                  + (f", client got {r['client_messages']} messages ({r['client_mb']:.0f} MB)"
                     if r["client_messages"] else ""), flush=True)
    lines = ["| case | real-time factor (each run) | mean | graph CPU s per rollout (each run) | mean | "
             "bridge CPU s per rollout (mean) | client received |", "|---|---|---|---|---|---|---|"]
    for name in CASES:
        runs = [r for r in results if r["case"] == name]
        rtf = [r["rtf"] for r in runs]
        received = ", ".join(f"{r['client_messages']} msgs / {r['client_mb']:.0f} MB" for r in runs
                             if r["client_messages"]) or "–"
        cpu = [r["cpu_per_rollout"] for r in runs]
        lines.append(f"| {name} | {', '.join(f'{v:.3f}' for v in rtf)} | {statistics.mean(rtf):.3f} | "
                     f"{', '.join(f'{v:.2f}' for v in cpu)} | {statistics.mean(cpu):.2f} | "
                     f"{statistics.mean(r['bridge_cpu_per_rollout'] for r in runs):.2f} | {received} |")
    print("\n".join(lines))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
