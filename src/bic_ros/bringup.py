"""Start the bic_ros node graph, each node its own process, and run one learning trial.

    python scripts/bringup.py                       # record a demo with the simulated teacher, then learn
    python scripts/bringup.py --demo BAG --rollouts 150 --seed 3
    python scripts/bringup.py --resume RUN_DIR       # continue a trial after a crash or a stop
    python scripts/bringup.py --record-only          # only record a demonstration bag
    python scripts/bringup.py --foxglove             # also serve the graph to Foxglove (ws://127.0.0.1:8765)

Nodes: fri_sim (simulated KUKA LWR4+ + FRI + Kinect), vision, power, logic, and for recording
teacher + recorder. Parameters are declared in ``bic_ros/params/nodes.py``; the shipped
``bic_ros/config/<node>.yaml`` (or ``--config-dir``) changes some, ``--set node.param=value``
overrides one. The terminal shows one status line per rollout, each node warning once (with a
count at the end) and bringup's own events; every node's output goes to ``<run dir>/logs/<node>.log``
(``--verbose`` shows it too, prefixed with the node name). A node that dies is reported and
restarted (``--on-node-exit restart``, default) or takes the graph down (``shutdown``); a node
that refuses its configuration is not restarted. ctrl+C (SIGINT) and SIGTERM stop everything
cleanly and print the summary and the run directory; no process outlives this script. Exit codes:
``bic_ros.exit_codes`` (README, "Operations").
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import time
from pathlib import Path

from bic_ros import exit_codes
from bic_ros.cli import ArgumentParser, positive_int
from bic_ros.learning.journal import EARLIER_DEFAULTS, JournalError, read_trial
from bic_ros.params import CONFIG_DIR, SCHEMAS, ParameterError, load_config_dir, parse_set
from bic_ros.params.free_space import FREE_SPACE, with_free_space
from bic_ros.params.profiles import DEFAULT_PROFILE, profile_names, with_profile
from bic_ros.terminal_display import ConciseDisplay
from bic_ros.ros_env import (MAX_SAFE_DOMAIN_ID, apply_ros_defaults, bic_ros_home, remove_stale_shm_segments,
                             user_domain_id)

NODES = {  # name: module
    "fri_sim": "bic_ros.nodes.fri_sim_node",
    "vision": "bic_ros.nodes.vision_node",
    "power": "bic_ros.nodes.power_node",
    "logic": "bic_ros.nodes.logic_node",
    "teacher": "bic_ros.nodes.teacher_node",
    "recorder": "bic_ros.nodes.recorder_node",
    "foxglove": "bic_ros.nodes.foxglove_node",
}
LOG_DIR = "logs"  # the nodes' output, under the run directory
# the defaults of the flags a resumed trial takes from trial.json
DEFAULTS = {"seed": 0, "rollouts": 150, "reward": "vision", "profile": DEFAULT_PROFILE}
# trial.json key: the bringup flag that sets it (the trial's seed also seeds fri_sim and power)
RESUMED_FLAGS = {"seed": "seed", "reward_source": "reward", "max_rollouts": "rollouts", "profile": "profile"}
# trial.json key: the logic parameter that sets it
RESUMED_PARAMS = {"bag_path": "bag_path", "seed": "seed", "reward_source": "reward_source",
                  "success_judge": "success_judge", "max_rollouts": "max_rollouts", "n_kernels": "n_kernels",
                  "perturbed": "perturbed_dofs", "n_best": "n_best", "initial_rollouts": "initial_rollouts"}
# trial.json key: the PoWER node parameter that sets it (the exploration noise is the search's)
RESUMED_POWER_PARAMS = {"noise": "noise", "beta_mode": "beta_mode"}
RUN_FILES_BEFORE_ROLLOUT_0 = ("trial.json", "power_state.npz")  # what a trial that never started can hold


class BringupError(Exception):
    """Stop bringup with one line and an exit code of :mod:`bic_ros.exit_codes`."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived: stop the graph cleanly."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _on_signal(signum, _frame):
    # only the first signal interrupts; the clean stop that follows must not be cut short
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Interrupted(signum)


def parse_args(argv=None):
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--headless", action="store_true",
                   help="no MuJoCo viewer window (implied without a display)")
    p.add_argument("--rollouts", type=positive_int, help="maximum learning rollouts (default 150)")
    p.add_argument("--demo", type=Path,
                   help="demonstration bag; default: record a fresh one with the simulated teacher")
    p.add_argument("--record-only", action="store_true", help="record a demonstration and stop")
    p.add_argument("--demo-attempts", type=positive_int, default=5,
                   help="record up to this many demonstrations (new hand tremor each) until one lands "
                        "the ball")
    p.add_argument("--realtime", action="store_true",
                   help="pace the simulation to the wall clock (default lock-step)")
    p.add_argument("--seed", type=int, help="seed of the trial (exploration noise, ball reset; default 0)")
    p.add_argument("--run-dir", type=Path,
                   help="results directory (default $BIC_ROS_HOME/runs/<time>_seed<S>)")
    p.add_argument("--resume", type=Path, metavar="RUN_DIR",
                   help="continue the trial checkpointed in RUN_DIR, with its seed, reward and rollout limit")
    p.add_argument("--reward", choices=("vision", "ground_truth"),
                   help="where the reward's distance comes from (default: the vision node)")
    p.add_argument("--robot", choices=("sim", "external"), default="sim",
                   help="sim: start the simulated LWR4+/FRI/Kinect (fri_sim); external: expect /fri/* and "
                        "/camera/* from a driver already running (a real robot: no scene services, the "
                        "operator steadies the ball and presses ENTER before each rollout)")
    p.add_argument("--on-node-exit", choices=("restart", "shutdown"), default="restart")
    p.add_argument("--verbose", action="store_true",
                   help="show every node's output in the terminal (it always goes to <run dir>/logs/)")
    p.add_argument("--foxglove", action="store_true",
                   help="start the Foxglove bridge: the graph's topics, the 3-D scene and the learning curve "
                        "on ws://HOST:8765 (port: --set foxglove.port=N); turns the Kinect on")
    p.add_argument("--foxglove-host", default=None, metavar="HOST",
                   help="address the bridge listens on (default 127.0.0.1, this machine only); 0.0.0.0 "
                        "opens it to the network, deliberately")
    p.add_argument("--foxglove-mcap", action="store_true",
                   help="the bridge also writes its channels to <run dir>/foxglove.mcap")
    p.add_argument("--free-space", action="store_true",
                   help="learn in free space (issue 19): a teaching mode compliant in x too and the "
                        "teacher's 3-D path, x, y and z DMPs perturbed, the reward exp(-alpha (dx^2 + dy^2)) "
                        "from a second Kinect (/camera_side/*) fused with the first (/vision/miss_vector); "
                        "bic_ros/params/free_space.py")
    p.add_argument("--profile", choices=profile_names(),
                   help="simulation profile: ideal (default) or realistic (the testbed's imperfections, "
                        "docs/realistic_profile.md); --set still wins over it")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="override one node parameter, e.g. --set logic.n_kernels=40")
    p.add_argument("--config-dir", type=Path, default=CONFIG_DIR,
                   help="where <node>.yaml params files are read from (default: the shipped configuration)")
    args = p.parse_args(argv)
    if args.robot == "external" and (args.record_only or not (args.demo or args.resume)):
        p.error("--robot external learns from a given demonstration: pass --demo BAG (record one with the "
                "recorder node against the robot) or --resume RUN_DIR")
    if args.robot == "external" and args.realtime:
        p.error("--realtime paces the simulator; an external robot keeps its own time")
    if (args.foxglove_host or args.foxglove_mcap) and not args.foxglove:
        p.error("--foxglove-host and --foxglove-mcap configure the bridge: add --foxglove")
    if args.resume and (args.demo or args.run_dir):
        p.error("--resume takes the demonstration and the run directory from RUN_DIR; "
                "do not pass --demo or --run-dir")
    return args


def resume_settings(args, overrides: dict[str, dict]) -> dict:
    """Take the resumed trial's settings from its ``trial.json`` into ``args``; return them.

    A flag or ``--set logic.*`` that contradicts the trial is refused: the trial would go on
    with other noise, another reward or another limit than it started with.
    """
    if not (args.resume / "trial.json").is_file():
        raise BringupError(exit_codes.BAD_INPUT,
                           f"bringup: {args.resume} is not a run directory (no trial.json)")
    try:
        trial = {**EARLIER_DEFAULTS, **read_trial(args.resume)}
    except (JournalError, OSError) as err:  # the journal's message names the file
        raise BringupError(exit_codes.BAD_INPUT, f"bringup: {err}") from None
    for key, flag in RESUMED_FLAGS.items():
        given = getattr(args, flag)
        if given is not None and given != trial.get(key, given):
            raise BringupError(exit_codes.BAD_INPUT, f"bringup: --{flag} {given} conflicts with the trial in "
                                                     f"{args.resume} ({key} {trial[key]}); drop it to resume")
        setattr(args, flag, trial.get(key, given))
    # free space is the trial's too, said by its miss axes (--free-space is a switch: only "on" can conflict)
    free_space = trial["miss_axes"] == FREE_SPACE["logic"]["miss_axes"]
    if args.free_space and not free_space:
        raise BringupError(exit_codes.BAD_INPUT,
                           f"bringup: --free-space conflicts with the trial in {args.resume} "
                           f"(miss_axes {trial['miss_axes']}: plane-constrained); drop it to resume")
    args.free_space = free_space
    logic = overrides.get("logic", {})
    for key, param in RESUMED_PARAMS.items():
        if key in trial and param in logic and not _same_setting(key, logic[param], trial[key]):
            raise BringupError(exit_codes.BAD_INPUT,
                               f"bringup: --set logic.{param}={logic[param]} conflicts with "
                               f"the trial in {args.resume} ({key} {trial[key]})")
    power = overrides.setdefault("power", {})
    for key, param in RESUMED_POWER_PARAMS.items():
        if key in trial and param in power and power[param] != trial[key]:
            raise BringupError(exit_codes.BAD_INPUT,
                               f"bringup: --set power.{param}={power[param]} conflicts with "
                               f"the trial in {args.resume} ({key} {trial[key]})")
        if key in trial:
            power[param] = trial[key]
    return {param: trial[key] for key, param in RESUMED_PARAMS.items() if key in trial}


def _same_setting(key: str, given, recorded) -> bool:
    if key == "bag_path":  # the journal holds the resolved path
        return Path(str(given)).resolve() == Path(recorded).resolve()
    return given == recorded or (isinstance(given, (list, tuple)) and list(given) == recorded)


def checked_parameters(args) -> tuple[dict, dict]:
    """The params files' and ``--set`` values per node, checked against the node schemas.

    A typo, a wrong type or a bad params file ends bringup here with one line, before any
    process starts.
    """
    try:
        configured, overrides = load_config_dir(args.config_dir, SCHEMAS), parse_set(args.set, SCHEMAS)
    except ParameterError as err:
        raise BringupError(exit_codes.BAD_INPUT, f"bringup: {err}") from None
    if "profile" in overrides.get("logic", {}):
        raise BringupError(exit_codes.BAD_INPUT, "bringup: the profile is chosen with --profile, not --set")
    return configured, overrides


def profiled_parameters(configured: dict, profile: str, free_space: bool = False) -> dict:
    """The params files' values per node with the profile's and (``--free-space``) the free-space layer
    laid over them (``--set`` wins over all)."""
    try:
        configured = with_profile(configured, profile, SCHEMAS)
        return with_free_space(configured, profile, SCHEMAS) if free_space else configured
    except ParameterError as err:
        raise BringupError(exit_codes.BAD_INPUT, f"bringup: {err}") from None


class Graph:
    """The node processes of one bringup (the rclpy client that drives a recording lives only as long
    as it)."""

    def __init__(self, args, configured, overrides, display=None):
        from bic_ros.process_graph import NodeSpec, ProcessGraph

        self.args, self.configured, self.overrides, self.NodeSpec = args, configured, overrides, NodeSpec
        self.display = display
        self.procs = ProcessGraph(display=display)

    def spec(self, name: str, on_exit: str | None = None, **params):
        # params files are passed as checked values: an int given for a double arrives as a double
        try:
            given = SCHEMAS[name].check_all(params)
            params = {**self.configured[name], **given, **self.overrides.get(name, {})}
        except ParameterError as err:  # a bringup option out of the node's range, e.g. --rollouts
            raise BringupError(exit_codes.BAD_INPUT, f"bringup: {err}") from None
        # only the recorder reads the node clock; the others stamp from /clock when they report, and
        # the bridge serves its clients in wall time
        params = {"use_sim_time": name == "recorder", **params}
        return self.NodeSpec(name, NODES[name], [], params, on_exit or self.args.on_node_exit)

    def start(self, name: str, on_exit: str | None = None, **params):
        return self.procs.start(self.spec(name, on_exit, **params))

    def exit_code(self) -> int:
        """Bringup's exit code after a node took the graph down."""
        return exit_codes.REFUSED if self.procs.refused else exit_codes.TRIAL_FAILED


def record_demo(graph: Graph, ros, seed: int, timeout: float = 300.0) -> tuple[Path, dict]:
    """Start teacher + recorder, record one demonstration, stop them.

    Returns the bag path and the simulator's ground truth at the end of the demonstration
    (whether the teacher's own run landed the ball).
    """
    import yaml
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    from rclpy.qos import DurabilityPolicy, QoSProfile

    graph.start("recorder", on_exit="shutdown")
    graph.start("teacher", on_exit="shutdown", seed=seed)
    node, spin = ros
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    states = {}
    subs = [node.create_subscription(String, f"/{name}/state",
                                     lambda m, n=name: states.__setitem__(n, m.data), latched)
            for name in ("teacher", "recorder")]
    clients = {name: node.create_client(Trigger, name)
               for name in ("/recorder/start", "/recorder/stop", "/sim/ground_truth")}

    def wait(predicate, what, limit=timeout):
        t0 = time.monotonic()
        while not predicate():
            if graph.procs.watch() is not None:
                raise BringupError(graph.exit_code(), f"bringup: {graph.procs.failure} while {what}")
            if time.monotonic() - t0 > limit:
                raise BringupError(exit_codes.TRIAL_FAILED,
                                   f"bringup: timed out after {limit:g} s while {what}")
            spin(0.05)

    def call(name, what):
        wait(clients[name].service_is_ready, f"waiting for {name}")
        future = clients[name].call_async(Trigger.Request())
        wait(future.done, what)
        if not future.result().success:
            raise BringupError(exit_codes.TRIAL_FAILED, f"bringup: {what} failed: {future.result().message}")
        return future.result().message

    try:
        wait(lambda: states.get("teacher") == "ready" and states.get("recorder") in ("idle", "saved"),
             "waiting for recorder and teacher")
        # (the recorder is idle only once it has found fri_sim's services: a slow fri_sim waits)
        call("/recorder/start", "starting the recording")
        wait(lambda: states.get("teacher") == "done" or str(states.get("recorder", "")).startswith("failed"),
             "the teacher demonstrates")
        if str(states.get("recorder")).startswith("failed"):
            raise BringupError(exit_codes.TRIAL_FAILED, f"bringup: recording {states['recorder']}")
        truth = yaml.safe_load(call("/sim/ground_truth", "reading the ground truth"))
        bag = Path(call("/recorder/stop", "saving the bag").rsplit(" (", 1)[0])
    finally:
        for sub in subs:
            node.destroy_subscription(sub)
        for client in clients.values():
            node.destroy_client(client)
        for name in ("teacher", "recorder"):
            graph.procs.stop(name)
    return bag, truth


def record_landing_demo(graph: Graph, seed: int, attempts: int) -> Path:
    """Record demonstrations until the teacher's own run lands the ball (the thesis used one that did).

    The ``/bringup`` node this needs exists only while recording, and a thread spins it all that
    time, so its parameter services answer (``ros2 param list`` waits on every node's).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)  # bringup handles the signals
    node = rclpy.create_node("bringup", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=_spin_until_shutdown, args=(executor,), daemon=True)
    spinner.start()
    try:
        for attempt in range(attempts):
            bag, truth = record_demo(graph, (node, time.sleep), seed + attempt)  # the thread spins meanwhile
            landed = truth["ball_in_cup"]
            print(f"[bringup] demonstration {attempt + 1}: {bag} — ball in the cup: {landed}"
                  + ("" if landed else f" (rim crossing {truth['crossing_distance']})"), flush=True)
            if landed:
                return bag
        print(f"[bringup] no demonstration landed the ball in {attempts} attempts; "
              "learning from the last one", flush=True)
        return bag
    finally:
        executor.shutdown()
        spinner.join()
        node.destroy_node()
        context.try_shutdown()


def _spin_until_shutdown(executor) -> None:
    from rclpy.executors import ExternalShutdownException

    with contextlib.suppress(ExternalShutdownException):
        executor.spin()


def default_run_dir(seed: int) -> Path:
    return bic_ros_home() / "runs" / f"{time.strftime('%Y%m%d_%H%M%S')}_seed{seed}"


def check_inputs(args, overrides: dict[str, dict]) -> dict:
    """Everything bringup can refuse before a process starts; returns the resumed trial's logic parameters."""
    try:
        domain = user_domain_id()
    except ValueError as err:
        raise BringupError(exit_codes.BAD_INPUT, f"bringup: {err}") from None
    if domain > MAX_SAFE_DOMAIN_ID:
        print(f"[bringup] warning: ROS_DOMAIN_ID {domain} is above {MAX_SAFE_DOMAIN_ID}: its DDS ports may "
              "collide with other programs' ephemeral ports (ROS 2 documents 0..101 as safe)", flush=True)
    resumed = resume_settings(args, overrides) if args.resume else {}
    for flag, default in DEFAULTS.items():
        if getattr(args, flag) is None:
            setattr(args, flag, default)
    if args.demo:  # read now: a path that is not a demonstration bag is refused before a node starts
        from bic_ros.demo_bag import DemoBagError, load_demo

        try:
            load_demo(args.demo)
        except DemoBagError as err:
            raise BringupError(exit_codes.BAD_INPUT, f"bringup: {err}") from None
    if args.run_dir and (args.run_dir / "trial.json").exists():
        raise BringupError(exit_codes.BAD_INPUT, f"bringup: {args.run_dir} already holds a trial; "
                                                 f"continue it with --resume {args.run_dir}")
    if args.robot == "external" and args.reward == "ground_truth":
        raise BringupError(exit_codes.BAD_INPUT,
                           "bringup: --reward ground_truth needs the simulator's ground truth; "
                           "with --robot external the reward comes from vision")
    if args.resume:
        print(f"[bringup] resuming {args.resume}: seed {args.seed}, reward {args.reward}, "
              f"rollout limit {args.rollouts}, profile {args.profile} (from its trial.json)", flush=True)
    return resumed


def run_graph(graph: Graph, run_dir: Path, resumed: dict) -> int:
    """Start the nodes, record a demonstration if needed, run the trial; returns the exit code."""
    args = graph.args
    viewer = not args.headless and bool(os.environ.get("DISPLAY"))
    camera = args.reward == "vision" or args.foxglove  # the bridge shows the Kinect image
    if args.robot == "sim":
        graph.start("fri_sim", on_exit="shutdown", lock_step=not args.realtime, seed=args.seed,
                    camera_enabled=camera and not args.record_only, viewer=viewer)
    if args.foxglove:
        start_bridge(graph, run_dir)
    if args.robot == "sim" and (args.record_only or not (args.demo or args.resume)):
        bag = record_landing_demo(graph, args.seed, args.demo_attempts)
        print(f"[bringup] demonstration saved: {bag}", flush=True)
        if args.record_only:
            return exit_codes.OK
        # the camera is only needed from here on: restart the simulator with it
        graph.procs.stop("fri_sim")
        graph.start("fri_sim", on_exit="shutdown", lock_step=not args.realtime, seed=args.seed,
                    camera_enabled=camera, viewer=viewer)
    else:
        bag = args.demo
    if args.reward == "vision":  # the bridge forwards the detector's overlay
        graph.start("vision", **({"publish_debug_image": True} if args.foxglove else {}))
    graph.start("power", state_file=str(run_dir / "power_state.npz"), seed=args.seed)
    logic_params = dict(resumed, run_dir=str(run_dir), max_rollouts=args.rollouts, seed=args.seed,
                        reward_source=args.reward, resume=bool(args.resume), profile=args.profile)
    if bag is not None:
        logic_params["bag_path"] = str(bag)
    # No vision node runs with the ground-truth reward, so it cannot judge success either.
    if args.reward == "ground_truth" and not args.resume:
        logic_params["success_judge"] = "ground_truth"
    operator = None
    if args.robot == "external":
        from bic_ros.nodes.operator import OperatorRelay

        logic_params["scene"] = False
        operator = OperatorRelay(sys.stdin)
        print("[bringup] external robot: before each rollout steady the ball under the cup and press ENTER",
              flush=True)
    graph.start("logic", on_exit="expected", **logic_params)
    progress = ProgressDisplay(graph, run_dir, logic_params)
    try:
        code = graph.procs.wait_exit("logic", tick=progress.tick)
    finally:
        if operator is not None:
            operator.close()
    if code is None:
        print(f"[bringup] stopped: {graph.procs.failure}", flush=True)
        return graph.exit_code()
    if code != exit_codes.OK:
        what = "refused its configuration" if code == exit_codes.REFUSED else "failed"
        print(f"[bringup] the logic node {what} (exit code {code})", flush=True)
        return exit_codes.REFUSED if code == exit_codes.REFUSED else exit_codes.TRIAL_FAILED
    return exit_codes.OK


def start_bridge(graph: Graph, run_dir: Path) -> None:
    """The Foxglove bridge, on ``--foxglove-host`` (else its parameter's loopback default)."""
    params = {}
    if graph.args.foxglove_host is not None:
        params["host"] = graph.args.foxglove_host
    if graph.args.foxglove_mcap:
        run_dir.mkdir(parents=True, exist_ok=True)
        params["mcap_path"] = str(run_dir / "foxglove.mcap")
    spec = graph.spec("foxglove", **params)
    graph.procs.start(spec)
    values = {**SCHEMAS["foxglove"].defaults(), **spec.parameters}
    where = f"ws://{values['host']}:{values['port']}"
    print(f"[bringup] Foxglove: open {where} (Foxglove app: Open connection, Foxglove WebSocket; "
          "layout config/foxglove/bic_ros.json)", flush=True)


class ProgressDisplay:
    """Follows the trial's journal while the logic node runs: one status line per rollout."""

    def __init__(self, graph: Graph, run_dir: Path, logic_params: dict):
        from bic_ros.learning.journal import ROLLOUTS_FILE, JournalTail
        from bic_ros.learning.trial import node_values
        from bic_ros.terminal_display import RolloutStatus

        values = node_values("logic", graph.overrides.get("logic"), logic_params)
        self.display = graph.display
        self.status = RolloutStatus(values["max_rollouts"], values["success_streak"],
                                    values["failure_window"])
        self.tail = JournalTail(run_dir / ROLLOUTS_FILE)
        if graph.args.resume:  # the rollouts before this bringup are not shown again
            self.status.skip(self.tail.poll())

    def tick(self) -> None:
        if self.display is None:
            return
        try:
            records = self.tail.poll()
        except JournalError as err:  # said once; the trial goes on, the logic node owns the journal
            self.display.status(f"[bringup] progress display stopped: {err}")
            return
        for line in self.status.feed(records):
            self.display.status(line)


def write_plots(run_dir: Path) -> None:
    """The run's learning_curve.png and paths.png; a failure is one line (the records are untouched)."""
    from bic_ros.experiments.report import plot_run

    line = plot_run(run_dir)
    if line:
        print(f"[bringup] {line}", flush=True)


def keep_logs(run_dir: Path) -> Path | None:
    """Move the logs of a run directory about to be removed to ``$BIC_ROS_HOME/log/<run>``; returns where."""
    import shutil

    logs = run_dir / LOG_DIR
    if not logs.is_dir():
        return None
    target = bic_ros_home() / "log" / run_dir.name
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(target, ignore_errors=True)
    shutil.move(str(logs), str(target))
    return target


def report_run(run_dir: Path, created: bool, code: int) -> None:
    """Print the trial's summary and run directory; remove a run directory this bringup made for nothing."""
    if created and not (run_dir / "rollouts.jsonl").exists():
        logs = keep_logs(run_dir)
        if logs is not None:
            print(f"[bringup] the nodes' logs: {logs}", flush=True)
    if not (run_dir / "trial.json").exists():
        with contextlib.suppress(OSError):
            run_dir.rmdir()  # a record-only run (or one stopped before logic) made only the logs
        return
    if created and not (run_dir / "rollouts.jsonl").exists():
        for name in RUN_FILES_BEFORE_ROLLOUT_0:
            (run_dir / name).unlink(missing_ok=True)
        try:
            run_dir.rmdir()
            print(f"[bringup] no rollout ran: removed the run directory {run_dir}", flush=True)
        except OSError:
            print(f"[bringup] no rollout ran; run directory {run_dir}", flush=True)
        return
    write_plots(run_dir)
    print(f"[bringup] {summary_line(run_dir)}; run directory {run_dir}", flush=True)
    if code != exit_codes.OK:
        print(f"[bringup] continue the trial with: python scripts/bringup.py --resume {run_dir}", flush=True)


def summary_line(run_dir: Path) -> str:
    """The trial's outcome; counted rollouts (Table 2's 1-based count) are named with their rollout id."""
    from bic_ros.experiments.results import ResultsError, TrialRun

    try:
        run = TrialRun.load(run_dir)
    except (ResultsError, OSError, ValueError) as err:
        return f"summary unavailable ({err})"
    counted = run.counted

    def counted_rollout(n):
        if n is None:
            return "none"
        if n > len(counted):
            return f"counted rollout {n}"
        return f"counted rollout {n} (rollout id {counted[n - 1]['rollout_id']})"

    if run.summary is None:
        return f"trial interrupted after {len(run.rollouts)} rollouts ({len(counted)} counted)"
    return (f"summary: {run.summary['outcome']}; {run.summary['rollouts']} counted rollouts of "
            f"{len(run.rollouts)}, first success: {counted_rollout(run.summary['first_success'])}, "
            f"converged at: {counted_rollout(run.summary['converged_at'])}")


def main(argv=None) -> int:
    args = parse_args(argv)  # usage errors: argparse exits with 2 (BAD_INPUT)
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    run_dir, created, code = None, False, exit_codes.OK
    try:
        configured, overrides = checked_parameters(args)
        resumed = check_inputs(args, overrides)
        configured = profiled_parameters(configured, args.profile, args.free_space)
        apply_ros_defaults()
        stale = remove_stale_shm_segments()
        if stale:
            print(f"[bringup] removed {len(stale)} stale Fast DDS shared-memory files "
                  "(their processes are gone)", flush=True)
        from bic_ros.process_graph import GraphConflict, claim_domain

        try:
            ours = [name for name in NODES
                    if args.robot == "sim" or name not in ("fri_sim", "teacher", "recorder")]
            claim = claim_domain(user_domain_id(), ours)
        except GraphConflict as err:
            raise BringupError(exit_codes.BAD_INPUT,
                               f"bringup: {err}; stop it or use another ROS_DOMAIN_ID") from None
        run_dir = Path(args.resume or args.run_dir or default_run_dir(args.seed))
        created = not args.resume  # a fresh trial's run directory (checked above to hold none yet)
        display = ConciseDisplay(sys.stdout, run_dir / LOG_DIR, verbose=args.verbose)
        graph = Graph(args, configured, overrides, display)
        try:
            with claim, graph.procs:
                try:
                    code = run_graph(graph, run_dir, resumed)
                except Interrupted as sig:
                    print(f"[bringup] {sig}: stopping the graph", flush=True)
                    display.show_details = True  # which node stopped how
                    code = exit_codes.interrupted(sig.signum)
        finally:
            for line in display.repeated():
                print(line, flush=True)
            display.close()
    except BringupError as err:
        print(err, file=sys.stderr, flush=True)
        code = err.code
    except Interrupted as sig:  # before the graph started, or while it stopped
        code = exit_codes.interrupted(sig.signum)
    if run_dir is not None:
        report_run(run_dir, created, code)
    return code


if __name__ == "__main__":
    sys.exit(main())
