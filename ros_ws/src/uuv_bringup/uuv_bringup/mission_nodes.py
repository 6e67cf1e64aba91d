"""Launching the graph: all nodes in one process, or one OS process each (the launch file).

There is no ``ros2 launch`` here (docs/design.md §7); this module is what
``scripts/mission.py`` and the tests call. Users with a full ROS 2 install
have ``launch/mission.launch.py``, which starts the same executables
(:data:`PROCESS_NODES`) with the installed params file (:func:`params_file`,
``config/mission.yaml``, the defaults of :func:`node_parameters`); a test
keeps the three in agreement. In one process each role gets an
executor of its own on its own thread (the 200 Hz sim-feedback loop, the
planner's intake, the recorder if it is not a process of its own); see
:mod:`uuv_msgs_py.executors` for which executor and why.

Child processes (each node, the recorder) run in process groups of their
own, so a Ctrl-C in the terminal reaches the launcher only, which stops them
with SIGTERM (the nodes close cleanly on it; the recorder finishes its bag);
and they get SIGTERM from the kernel when the launcher dies however it dies
(:func:`uuv_msgs_py.processes.die_with_parent`).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from uuv_msgs_py import topics
from uuv_msgs_py.processes import die_with_parent
from uuv_msgs_py.runner import executable
from uuv_planner import methods
from uuv_planner.certify import CertifyConfig
from uuv_sim.mission import for_graph
from uuv_sim.sim_node import SimNodeConfig
from uuv_sim.uncertainty import PAPER_ALPHA

from . import missions

# role -> (package, executable, node name) of the graph of a planning method; a
# method that does not plan runs the method node in the feedback's place
PROCESS_NODES = {
    "recorder": ("uuv_msgs_py", "uuv_recorder", "uuv_recorder"),
    "mission": ("uuv_bringup", "uuv_mission_node", "uuv_mission"),
    "planner": ("uuv_planner", "uuv_planner_node", "uuv_planner"),
    "feedback": ("uuv_feedback", "uuv_feedback_node", "uuv_feedback"),
    "sim": ("uuv_sim", "uuv_sim_node", "uuv_sim"),
}
METHOD_NODE = ("uuv_planner", "uuv_method_node", "uuv_method")


def params_file() -> Path:
    """The installed params YAML (``node: ros__parameters:``) of the default mission."""
    from importlib.resources import files

    return Path(str(files("uuv_bringup") / "config" / "mission.yaml"))


def params_yaml(params: dict) -> str:
    """``params`` (by node name) as a ROS 2 params file, for that node in any namespace (``/**/name``)."""
    import yaml

    return yaml.safe_dump({f"/**/{name}": {"ros__parameters": values} for name, values in params.items()},
                          sort_keys=True)


# the planner parameters of MissionOptions.fast_replans (uuv_planner.online.OnlineConfig)
FAST_REPLANS = {"warm_solver": "sqp", "lazy_final_depth": True, "certify_search": "step"}


@dataclass
class MissionOptions:
    """What a mission run needs (the CLI of scripts/mission.py maps onto this)."""

    bag: Path
    seed: int = 17  # the seeded mission (without mission_file)
    eps: float = 0.2
    alpha: float = PAPER_ALPHA  # the seeded mission's CVaR level (uuv_sim.mission.Mission.alpha)
    method: str = methods.DEFAULT
    current_m_s: float = 0.0  # the seeded mission's water
    waves_m: float = 0.0
    mission_file: Path | None = None  # a mission YAML instead of seed, eps and method
    samples: int = 10
    plant_seed: int = 1
    planner_seed: int = 1
    realtime: bool = False
    latency: float = 0.3  # lockstep: the simulated compute delay of a replan [sim s]
    # the two-phase online mode (uuv_planner.online.OnlineConfig.delay_compensation); None: on in real time only
    delay_compensation: bool | None = None
    period: float = 1.0
    state_rate: float = 200.0
    physics_rate: float = 1000.0
    dwell_s: float = 5.0
    command_timeout: float = 10.0
    kill_planner_at: float | None = None
    wall_timeout: float = 600.0
    no_compile: bool = False
    recorder_process: bool = True  # record from a process of its own (its callbacks off this GIL)
    executor: str = "events"  # uuv_msgs_py.executors: events or single
    namespace: str = topics.NAMESPACE  # the graph's namespace: its topics are <namespace>/state, ...
    foxglove_port: int = 0  # > 0: the recorder serves every topic to Foxglove on this WebSocket port
    goals: tuple = ()  # (t_s, (x, d)) goals an operator sends at these sim times (uuv_bringup.operator_node)
    certify: bool = False  # the planner certifies every plan (uuv_planner.online.OnlineConfig.certify)
    risk_target: float = CertifyConfig.risk_target  # with certify: the P(collision) to certify
    cold_start: str = "trim"  # where the planner's first solve starts (uuv_planner.online.OnlineConfig.cold_start)
    # replans by the SQP, the final-depth rows lazy (docs/planner.md, "Solvers")
    fast_replans: bool = False
    peer_timeout_s: float = SimNodeConfig.peer_timeout_s  # the simulator's wait for the graph (SimNodeConfig)


@dataclass
class MissionRun:
    """What a launcher saw of a run (the bag holds the rest).

    Attributes:
        wall_s: the run's wall time [s].
        died: node role -> exit code of each node that ended before the simulator.
        goals_sent_s: the sim times at which the operator sent its goals [s].
        mission_answers: the mission node's answers ``(t_s, level, message)``.
        start_failure: why the clock never started (empty: it did).
        death_at: ``time.monotonic()`` when the launcher saw a node die, which ends the run at once
            whatever its phase (the planner's first build, the start gate, flight, the dwell);
            ``None``: none died (a planner killed on request, ``kill_planner_at``, does not count).
        wall_timed_out: the wall-clock timeout stopped the run before its end.
    """

    wall_s: float
    died: dict
    goals_sent_s: list
    mission_answers: list
    start_failure: str = ""
    death_at: float | None = None
    wall_timed_out: bool = False


@dataclass
class InProcessRun(MissionRun):
    """A run with every node in this process: also the simulator's history and the nodes' figures.

    Attributes:
        sim_wall_s: wall time of the simulated part [s]; t_end_s: its simulated end [s].
        clock_stalled_wall_s: wall time from the clock's last advance to the run's end [s] (a run the
            wall timeout stopped with this large had a stalled clock).
        history_t, history_x: the true states ``(T, 12)`` at their times [s].
        mission: the last leg's :class:`uuv_sim.mission.Mission`; world: the simulator's truth.
        events: slack onsets, re-tensions, hull-stop substeps; command_timeouts: lockstep's.
        modes: commands by feedback mode; feedback_latencies_s: state in to command out [s].
        planner_wait_s: wall time states waited for the planner (lockstep) [s].
        planner_solve_times_s, planner_results: each replan's wall time [s] and status values.
        callback_errors: node role -> callbacks that raised (guarded).
    """

    sim_wall_s: float = math.nan
    t_end_s: float = math.nan
    clock_stalled_wall_s: float = 0.0
    history_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    history_x: np.ndarray = field(default_factory=lambda: np.zeros((0, 12)))
    mission: object = None
    world: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    command_timeouts: int = 0
    modes: dict = field(default_factory=dict)
    feedback_latencies_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    planner_wait_s: float = 0.0
    planner_solve_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    planner_results: list = field(default_factory=list)
    callback_errors: dict = field(default_factory=dict)


@dataclass
class ProcessesRun(MissionRun):
    """A run with one OS process per node: also their exit codes and where they were launched from."""

    returncodes: dict = field(default_factory=dict)
    launched_from: str = ""


def mission_of(args: MissionOptions):
    """The mission these options describe (a ``ValueError`` says what is wrong with it)."""
    if args.mission_file is not None:
        return for_graph(missions.load(args.mission_file))
    return missions.seeded(args.seed, args.method, args.eps, args.current_m_s, args.waves_m, args.alpha)


def node_parameters(args: MissionOptions) -> dict[str, dict]:
    """Every node's parameters (the params YAML of ``--processes``), by node name.

    What to do is the mission node's (its file, or seed, method and eps);
    every other node builds from the mission it publishes. A planning method
    (``methods.Method.publishes_plan``) runs as planner + feedback node; any
    other method runs in the method node.
    """
    lockstep = not args.realtime
    compensate = args.realtime if args.delay_compensation is None else bool(args.delay_compensation)
    method = methods.get(mission_of(args).method)
    mission = ({"mission_file": str(args.mission_file)} if args.mission_file is not None
               else {"seed": args.seed, "eps": args.eps, "method": args.method,
                     **({"current_m_s": float(args.current_m_s), "waves_m": float(args.waves_m)}
                        if args.current_m_s or args.waves_m else {}),
                     **({"alpha": float(args.alpha)} if args.alpha != PAPER_ALPHA else {})})
    params = {
        "uuv_mission": {"use_sim_time": False, **mission},
        "uuv_sim": {"plant_seed": args.plant_seed,
                    "physics_rate_hz": float(args.physics_rate), "state_rate_hz": float(args.state_rate),
                    "lockstep": lockstep, "dwell_s": float(args.dwell_s),
                    "min_state_subscribers": 3 if method.publishes_plan else 2,  # with the recorder
                    "wait_for_recorder_bag": str(args.bag), "command_timeout_s": float(args.command_timeout),
                    "peer_timeout_s": float(args.peer_timeout_s),
                    "wait_for_first_plan": bool(compensate and method.publishes_plan)},
        "uuv_recorder": {"use_sim_time": True, "bag": str(args.bag), "foxglove_port": int(args.foxglove_port),
                         "expect_publishers": published_topics(method.publishes_plan)},
    }
    if method.publishes_plan:
        # feedback and planner run on message stamps; only the recorder times by /clock
        # lockstep's simulated compute delay: a plan takes over no earlier than its tick plus it; with delay
        # compensation the planner predicts over it and starts the plan there, and the offline plan answers
        # a tick that far before the clock (docs/graph.md, "Two phases")
        latency = float(args.latency) if lockstep else 0.0
        params["uuv_feedback"] = {"use_sim_time": not lockstep, "lockstep": lockstep, "activation_latency_s": latency,
                                  "expect_first_tick_s": -latency if compensate else 0.0}
        params["uuv_planner"] = {"use_sim_time": not lockstep, "n_samples": args.samples, "rng_seed": args.planner_seed,
                                 "realtime": args.realtime, "period_s": float(args.period),
                                 "compile": not args.no_compile, "certify": bool(args.certify),
                                 "risk_target": float(args.risk_target), "cold_start": args.cold_start,
                                 "delay_compensation": compensate,
                                 "compute_delay_s": latency if compensate else 0.0,
                                 **(FAST_REPLANS if args.fast_replans else {})}
    else:
        params["uuv_method"] = {"use_sim_time": not lockstep}
    return params


def published_topics(planning: bool) -> list[str]:
    """Every topic the nodes of the graph publish (the recorder's start gate waits to have matched them)."""
    from uuv_feedback.feedback_node import FeedbackNode
    from uuv_planner.method_node import MethodNode
    from uuv_planner.planner_node import PlannerNode
    from uuv_sim.sim_node import SimNode

    from .mission_node import MissionNode

    roles = (MissionNode, SimNode, PlannerNode, FeedbackNode) if planning else (MissionNode, SimNode, MethodNode)
    return sorted({topic for role in roles for topic in role.PUBLISHES if topic in topics.TOPIC_TYPES})


def run_in_process(args: MissionOptions, params: dict | None = None) -> InProcessRun:
    """Run the graph in this process; returns live figures and the sim's history."""
    params = node_parameters(args) if params is None else params
    import rclpy
    from rclpy.context import Context

    from uuv_feedback.feedback_node import FeedbackNode
    from uuv_msgs_py.executors import make_executor, spin_in_thread
    from uuv_msgs_py.recorder_node import RecorderNode
    from uuv_planner.method_node import MethodNode
    from uuv_planner.planner_node import PlannerNode
    from uuv_sim.sim_node import SimNode

    from .mission_node import MissionNode
    from .operator_node import GoalSender

    def overrides(name):
        return [rclpy.Parameter(k, value=v) for k, v in params[name].items()]

    context = Context()
    rclpy.init(context=context, args=["--ros-args"])
    # in one process nobody calls the parameter services; each is an entity
    # the executors walk on every wait
    quiet = {"context": context, "start_parameter_services": False,
             "cli_args": ["--ros-args", *topics.remaps(args.namespace)]}
    nodes = {}
    # one executor per role, each on its own thread: the 200 Hz sim-feedback
    # loop, the planner's intake (its solve has a worker thread), the recorder
    executors = {"loop": make_executor(args.executor, context)}
    spinners: dict = {}
    recorder_proc = None
    operator = None
    try:
        if args.recorder_process:
            recorder_params = params["uuv_recorder"]
            recorder_proc = subprocess.Popen([str(executable(*PROCESS_NODES["recorder"][:2])), "--ros-args",
                                              *topics.remaps(args.namespace),
                                              "-p", f"bag:={recorder_params['bag']}", "-p", "use_sim_time:=true",
                                              "-p", f"expect_publishers:={recorder_params['expect_publishers']!r}",
                                              "-p", f"foxglove_port:={recorder_params['foxglove_port']}"],
                                             preexec_fn=die_with_parent, process_group=0,
                                             env={**os.environ, "UUV_EXECUTOR": args.executor})
        else:
            nodes["recorder"] = RecorderNode(**quiet, parameter_overrides=overrides("uuv_recorder"))
        if "uuv_planner" in params:
            nodes["planner"] = PlannerNode(**quiet, parameter_overrides=overrides("uuv_planner"))
            nodes["feedback"] = FeedbackNode(**quiet, parameter_overrides=overrides("uuv_feedback"))
        else:
            nodes["feedback"] = MethodNode(**quiet, parameter_overrides=overrides("uuv_method"))
        nodes["sim"] = SimNode(**quiet, parameter_overrides=overrides("uuv_sim"))
        nodes["mission"] = MissionNode(**quiet, parameter_overrides=overrides("uuv_mission"))
        operator = GoalSender(args.goals, **quiet) if args.goals else None
        executors["loop"].add_node(nodes["sim"])
        executors["loop"].add_node(nodes["feedback"])
        for role in ("planner", "recorder"):
            if role in nodes:
                executors[role] = make_executor(args.executor, context)
                executors[role].add_node(nodes[role])
        # the mission node (and an operator) do little: a thread of their own would only
        # contend for the GIL (measured: lockstep RTF 6.0 against 7 with it on the planner's)
        low_rate = executors.get("planner", executors["loop"])
        low_rate.add_node(nodes["mission"])
        if operator is not None:
            low_rate.add_node(operator)
        spinners = {role: spin_in_thread(executor, context, f"executor_{role}") for role, executor in executors.items()}
        sim = nodes["sim"]
        wall0 = time.monotonic()
        sim.start()
        killed, recorder_death, timed_out = False, None, False
        clock, clock_moved = -1.0, time.monotonic()
        while not sim.done.wait(0.05):
            if sim.sim is not None and sim.sim.t_s != clock:
                clock, clock_moved = sim.sim.t_s, time.monotonic()
            if recorder_proc is not None and recorder_proc.poll() is not None:
                recorder_death = time.monotonic()
                print(f"[mission] recorder exited with {recorder_proc.returncode} before the end of the run: ending "
                      "the run (nothing records it)", file=sys.stderr, flush=True)
                break
            if (args.kill_planner_at is not None and not killed and "planner" in nodes
                    and sim.sim.t_s >= args.kill_planner_at):
                thread, stop = spinners.pop("planner")
                stop.set()
                thread.join()
                executors["planner"].remove_node(nodes["planner"])
                nodes.pop("planner").destroy_node()
                killed = True
                print(f"[mission] planner killed at t = {sim.sim.t_s:.2f} s", file=sys.stderr)
            if time.monotonic() - wall0 > args.wall_timeout:
                print("[mission] wall-clock timeout: stopping", file=sys.stderr)
                timed_out = True
                break
        wall = time.monotonic() - wall0
        stalled_s = time.monotonic() - clock_moved
        time.sleep(0.3)  # let the last messages reach the recorder
        died = {}
        if recorder_proc is not None:
            if recorder_proc.poll() is not None:
                died["recorder"] = recorder_proc.returncode
                if recorder_death is None:
                    print(f"[mission] recorder exited with {recorder_proc.returncode} before the end of the run",
                          file=sys.stderr, flush=True)
            else:
                recorder_proc.send_signal(signal.SIGTERM)  # closes the bag cleanly
                recorder_proc.wait(timeout=30)
        else:
            nodes["recorder"].recorder.close()
        _close_bag(Path(params["uuv_recorder"]["bag"]))
        fb = nodes["feedback"]
        planner = nodes.get("planner")
        started = sim.sim is not None  # a simulation is built from the first mission
        return InProcessRun(
            wall_s=wall, died=died, goals_sent_s=list(operator.sent) if operator else [],
            mission_answers=list(operator.answers) if operator else [], start_failure=sim.start_failure,
            death_at=recorder_death, wall_timed_out=timed_out,
            sim_wall_s=sim.wall_duration_s, t_end_s=sim.sim.t_s if started else 0.0, clock_stalled_wall_s=stalled_s,
            history_t=np.array(sim.history_t), history_x=np.array(sim.history_x).reshape(-1, 12),
            mission=nodes["mission"].mission, world=sim.sim.world_info() if started else {},
            events=sim.sim.events.tolist() if started else [0, 0, 0],
            command_timeouts=sim.command_timeouts, modes=dict(fb.modes),
            feedback_latencies_s=np.array(fb.latencies_s),
            planner_wait_s=getattr(fb, "planner_wait_s", 0.0),  # the method node waits for no planner
            planner_solve_times_s=np.array(planner.solve_times_s if planner else []),
            planner_results=list(planner.results) if planner else [],
            callback_errors={role: getattr(node, "callback_errors", 0) for role, node in nodes.items()})
    finally:
        if recorder_proc is not None and recorder_proc.poll() is None:
            recorder_proc.send_signal(signal.SIGTERM)
            try:
                recorder_proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                recorder_proc.kill()
        for thread, stop in spinners.values():
            stop.set()
        for thread, _ in spinners.values():
            thread.join(timeout=5.0)
        for executor in executors.values():
            executor.shutdown()
        for node in nodes.values():
            node.destroy_node()
        if operator is not None:
            operator.destroy_node()
        rclpy.try_shutdown(context=context)


def run_processes(args: MissionOptions, params: dict | None = None) -> ProcessesRun:
    """One OS process per node (console scripts, a params YAML)."""
    params = node_parameters(args) if params is None else params
    # the params YAML is a file without a name (O_TMPFILE), handed to each node
    # as an inherited descriptor: no kill, however hard, can leave it behind
    params_fh = tempfile.TemporaryFile("w+")
    params_fh.write(params_yaml(params))
    params_fh.flush()
    params_file = f"/proc/self/fd/{params_fh.fileno()}"
    commands = {role: executable(pkg, exe) for role, (pkg, exe, _name) in PROCESS_NODES.items()
                if role != "planner" or "uuv_planner" in params}
    if "uuv_planner" not in params:
        commands["feedback"] = executable(*METHOD_NODE[:2])
    procs = {}
    died: dict[str, int] = {}  # node role -> exit code, for nodes that ended before the simulator
    wall0 = time.monotonic()
    operator = _start_operator(args.goals, args.executor, args.namespace) if args.goals else None
    try:
        for name, exe in commands.items():
            procs[name] = subprocess.Popen([str(exe), "--ros-args", "--params-file", params_file,
                                            *topics.remaps(args.namespace)],
                                           env={**os.environ, "UUV_EXECUTOR": args.executor},
                                           pass_fds=(params_fh.fileno(),), preexec_fn=die_with_parent,
                                           process_group=0)
            print(f"[mission] started {name} ({exe.name}) pid {procs[name].pid}", file=sys.stderr, flush=True)
        killed, death_at, timed_out = False, None, False
        while procs["sim"].poll() is None and death_at is None:
            time.sleep(0.1)
            for name, p in procs.items():
                if name != "sim" and name not in died and p.poll() is not None:
                    died[name] = p.returncode
                    if name == "planner" and killed:  # the fault asked for: the vehicle flies on without it
                        continue
                    # whatever the phase: no peer timeout is waited out for a node the launcher saw die
                    print(f"[mission] {name} exited with {p.returncode} before the end of the run: ending the run"
                          + (" (nothing records it)" if name == "recorder" else ""), file=sys.stderr, flush=True)
                    death_at = time.monotonic()
            if args.kill_planner_at is not None and not killed and time.monotonic() - wall0 > args.kill_planner_at:
                procs["planner"].kill()
                killed = True
            if time.monotonic() - wall0 > args.wall_timeout:
                print("[mission] wall-clock timeout: stopping", file=sys.stderr)
                timed_out = True
                break
        wall = time.monotonic() - wall0
        if procs["sim"].returncode not in (0, None):
            died["sim"] = procs["sim"].returncode
            death_at = time.monotonic() if death_at is None else death_at
            print(f"[mission] sim exited with {procs['sim'].returncode} before the end of the run",
                  file=sys.stderr, flush=True)
        time.sleep(0.5)
    finally:
        # the graph first, then the recorder, which records to the end and closes its bag with no peer
        # leaving under it (stopped together, a recorder now and then crashed in its shutdown)
        for group in (("sim", "feedback", "planner", "mission"), ("recorder",)):
            running = [procs[name] for name in group if name in procs and procs[name].poll() is None]
            for p in running:
                p.send_signal(signal.SIGTERM)
            for p in running:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        params_fh.close()
        answers = _stop_operator(operator) if operator is not None else ([], [])
        _close_bag(Path(params["uuv_recorder"]["bag"]))  # Ctrl-C included
    if "recorder" in procs and procs["recorder"].returncode != 0:
        died.setdefault("recorder", procs["recorder"].returncode)
    return ProcessesRun(wall_s=wall, died=dict(died), goals_sent_s=answers[0], mission_answers=answers[1],
                        death_at=death_at, wall_timed_out=timed_out,
                        returncodes={k: p.returncode for k, p in procs.items()}, launched_from=str(commands["sim"]))


def _close_bag(bag: Path) -> None:
    """A bag whose recorder died is closed here (:func:`uuv_msgs_py.bag.recover`), so it scores like any other."""
    if bag.is_dir() and not (bag / "metadata.yaml").exists():
        from uuv_msgs_py.bag import recover

        n = recover(bag)
        print(f"[mission] the recorder did not close {bag}: recovered {n} messages into a closed bag "
              "(the original is kept as *.mcap.partial)", file=sys.stderr, flush=True)


def _start_operator(goals, executor_kind: str, namespace: str):
    """A :class:`GoalSender` in a context and on a thread of its own (the launcher's process)."""
    import rclpy
    from rclpy.context import Context

    from uuv_msgs_py.executors import make_executor, spin_in_thread

    from .operator_node import GoalSender

    context = Context()
    rclpy.init(context=context, args=["--ros-args"])
    node = GoalSender(goals, context=context, cli_args=["--ros-args", *topics.remaps(namespace)])
    executor = make_executor(executor_kind, context)
    executor.add_node(node)
    return context, node, executor, spin_in_thread(executor, context, "operator")


def _stop_operator(operator) -> tuple[list, list]:
    import rclpy

    context, node, executor, (thread, stop) = operator
    stop.set()
    thread.join(timeout=5.0)
    executor.shutdown()
    result = (list(node.sent), list(node.answers))
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return result


def free_domain_id() -> int:
    try:
        import domain_coordinator

        ctx = domain_coordinator.domain_id()
        value = ctx.__enter__()
        free_domain_id.keep = ctx  # hold the lock for the life of this process
        return int(value)
    except Exception:  # noqa: BLE001 - any failure: a pid-derived id
        return 100 + os.getpid() % 100


