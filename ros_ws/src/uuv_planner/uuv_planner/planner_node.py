"""uuv_planner_node: low-rate RA-SAA(+FB) replanning from the measured state.

What to plan for is the mission on ``/uuv/mission`` (:mod:`uuv_sim.mission`);
the node builds every horizon of its first leg from it (compiling if needed)
and only then subscribes to the state, which tells the simulator it is ready.
A later leg (a new goal) is planned toward from the next tick; nothing is
rebuilt. At each tick (``t = k * period_s`` while ``t_f - t >=
min_remaining_s``) it plans from the first state stamped at or after the tick,
over the remaining horizon, warm-started, on the obstacle estimate in force
at that stamp (:func:`estimate_in_force`) and, in water, on the current
measured up to then: inputs are chosen by stamps, never by arrival order.
The solve runs on a worker thread (CasADi releases the GIL), so intake goes on.

Every tick is answered on ``/uuv/planner/status`` (tick, next tick, status,
reason, solve time, iterations, CVaR, terminal error, the plan's stamp or -1).
Only feasible plans are published; a failed, infeasible or late solve keeps
the last feasible plan in force and says so. While it holds a tick's state
unanswered the node says so on ``/uuv/planner/heartbeat``, so the lockstep
feedback tells a long solve from a dead planner. With ``certify`` on, every
feasible plan is certified before it is published and an uncertified one
follows ``uncertified_policy`` (:class:`OnlineConfig`; docs/certification.md).
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import threading
import time
from dataclasses import dataclass, field

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Path
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from uuv_interfaces.msg import ObstacleEstimate as ObstacleEstimateMsg
from uuv_interfaces.msg import PlannerTick
from uuv_msgs_py import convert, topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import run_node, stamp_guard, state_in_stream, subscribe_json
from uuv_msgs_py.types import ObstacleEstimate, TickAnswer
from visualization_msgs.msg import MarkerArray

import numpy as np

from uuv_sim.mission import Mission, mission_for_graph, state_window_s
from uuv_sim.model import output_map
from uuv_sim.uncertainty import ObstacleUncertainty

from .certify import CERTIFICATION_STREAM
from .methods import make_online_planner, retarget
from .online import CertifiedInForce, ComputeBudget, OnlineConfig, judge_arrival, predict_state
from .saa import SolveBudget


@dataclass(frozen=True)
class PlannerNodeConfig:
    """Planner node settings.

    Attributes:
        period_s: replanning period [s, sim time].
        min_remaining_s: no replanning when less than this is left to t_f [s].
        late_after_s: real time without ``delay_compensation``: a solve that takes longer is
            discarded as late [wall s].
        estimate_wait_s: how long a tick waits for the obstacle estimate in force at
            its state (and, with an integrating law, for the feedback's integral ``F_I``
            at that state) before it is planned on the newest estimate held (or the prior)
            and from the newest integral before the state (or zero) [wall s].
    """

    period_s: float = field(default=1.0, metadata={"range": (0.05, 60.0)})
    min_remaining_s: float = field(default=1.0, metadata={"range": (0.05, 60.0)})
    late_after_s: float = field(default=1.0, metadata={"range": (0.01, 600.0)})
    estimate_wait_s: float = field(default=2.0, metadata={"range": (0.0, 600.0)})


def estimate_in_force(estimates: list[tuple[float, ObstacleEstimate]], t_s: float, give_up: bool = False):
    """The obstacle estimate in force at sim time ``t_s``, once it is known to be the one.

    ``estimates`` are ``(stamp, estimate)`` pairs sorted by stamp. The one in
    force is the newest stamped at or before ``t_s``; it is known final when
    it says its successor comes after ``t_s``, or a later one is already
    here. Choosing by stamps means a tick plans on the same estimate however
    the state and estimate topics happen to interleave. Returns ``(found,
    estimate)``; with ``give_up`` the best held one (``None``: the prior).
    """
    before = [e for s, e in estimates if s <= t_s + 1e-9]
    later = any(s > t_s + 1e-9 for s, _ in estimates)
    if before and (later or before[-1].next_update_s > t_s + 1e-9):
        return True, before[-1]
    if give_up:
        return True, before[-1] if before else (estimates[0][1] if estimates else None)
    return False, None


class PlannerNode(Node):
    CONFIGS = (PlannerNodeConfig, OnlineConfig)  # its parameters (``--help`` lists them)
    PUBLISHES = (topics.PLAN, topics.PLAN_PATH, topics.PLAN_SAMPLES, topics.PLANNER_STATUS, topics.PLANNER_TICK,
                 topics.PLANNER_HEARTBEAT, topics.DIAGNOSTICS)

    def __init__(self, **kwargs):
        super().__init__("uuv_planner", **kwargs)
        self.cfg = declare_config(self, PlannerNodeConfig)
        self.online_cfg = declare_config(self, OnlineConfig)
        self.mission: Mission | None = None
        self.planner = None  # built from the first mission
        self._intake = intake = MutuallyExclusiveCallbackGroup()
        self._pub_plan = topics.publisher(self, JointTrajectory, topics.PLAN)
        self._pub_path = topics.publisher(self, Path, topics.PLAN_PATH)
        self._pub_samples = topics.publisher(self, MarkerArray, topics.PLAN_SAMPLES)
        self._pub_status = topics.StatusPublisher(self, topics.PLANNER_STATUS)
        self._pub_tick = topics.publisher(self, PlannerTick, topics.PLANNER_TICK)
        self._pub_heartbeat = topics.publisher(self, Header, topics.PLANNER_HEARTBEAT)
        subscribe_json(self, topics.MISSION, mission_for_graph, self._on_mission, intake)
        topics.subscription(self, ObstacleEstimateMsg, topics.OBSTACLE_ESTIMATE, self._on_estimate, intake)
        topics.subscription(self, TwistStamped, topics.CURRENT, self._on_current, intake)
        topics.wall_timer(self, 0.05, self._launch, intake)
        topics.wall_timer(self, topics.HEARTBEAT_PERIOD_S, self._heartbeat, intake)
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._closing = False
        self._worker = threading.Thread(target=self._work, name="uuv_planner_solve", daemon=True)
        self._request: tuple | None = None  # (tick, state stamp, state, wall time taken) until answered
        # (tick, state, estimate or None, current or None, (F_I or None, its source)) handed to the worker
        self._job: tuple | None = None
        self._estimates: list[tuple[float, ObstacleEstimate]] = []  # by stamp, the last few
        self._currents: dict[float, float] = {}  # current measurements by stamp [s] -> [m/s]
        # the feedback's integral F_I by the stamp of the state it answered, raw (decoded when a tick needs it)
        self._integrals: dict[float, bytes] = {}
        self._next_tick: float | None = 0.0
        self._last_state_s = 0.0
        self.solve_times_s: list[float] = []
        self.results: list[dict] = []
        # certification's fresh samples: a stream of their own, so certifying changes no plan's samples
        self._certify_rng = np.random.default_rng([self.online_cfg.rng_seed, CERTIFICATION_STREAM])
        self._certified = CertifiedInForce(self.online_cfg.uncertified_policy)
        self._budget: ComputeBudget | None = None  # built with the planner (its plan step)
        self._published: list = []  # the plans published this leg, in order (the one in force: the latest started)
        self._worker.start()

    def destroy_node(self):
        self._closing = True
        self._wake.set()
        self._worker.join(timeout=30.0)
        return super().destroy_node()

    def _work(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            if self._closing:
                return
            with self._lock:
                job = self._job
            if job is None:
                continue
            try:
                self._solve(*job)
            except Exception as exc:  # noqa: BLE001 - a solver bug must not kill the node silently
                if not self.context.ok():
                    return  # shut down (SIGINT/SIGTERM) under the solve: nobody is left to answer
                self._answer_failure(job[0], exc)  # the tick is still answered, so nobody waits for it

    def _schedule_after(self, tick: float) -> float | None:
        nxt = round(tick + self.cfg.period_s, 9)
        return nxt if self.mission.scenario.t_f_s - nxt >= self.cfg.min_remaining_s - 1e-9 else None

    def _on_mission(self, mission: Mission) -> None:
        if self.planner is None:
            with self._preparing():  # before the state subscription: the simulator waits for it
                try:
                    self.planner = make_online_planner(self.online_cfg, mission)
                except ValueError as exc:
                    self.get_logger().error(f"cannot plan this mission: {exc}; waiting for another")
                    return
                self.planner.prepare_horizons()
                self._budget = ComputeBudget(self.online_cfg, self.cfg.period_s, self.planner.config.dt_s,
                                             self.online_cfg.realtime)
                self.mission = mission
                stamp_guard(self).limit_to(*state_window_s(mission))
                if self.online_cfg.delay_compensation:  # the offline phase: the first plan before the clock
                    try:
                        self._plan_offline(mission)
                    except Exception as exc:  # noqa: BLE001 - answered all the same, so nobody waits for it
                        self._answer_failure(-self.online_cfg.compute_delay_s, exc, next_tick=0.0, phase="offline")
            # raw: the stamp is read from the bytes; only a tick's state is deserialized
            topics.subscription(self, JointState, topics.STATE, self._on_state, self._intake, raw=True)
            if self.planner.config.gains.has_integral:  # the samples start from the vehicle's F_I
                topics.subscription(self, JointState, topics.FEEDBACK_INTEGRAL, self._on_integral, self._intake,
                                    raw=True)
            return
        if mission.method != self.mission.method or mission.gains != self.mission.gains:
            self.get_logger().error(f"ignored mission leg {mission.leg}: a running planner keeps its method "
                                    "and gains (restart it for another)")
            return
        with self._lock:
            self.mission = mission  # the worker retargets before its next solve
            stamp_guard(self).limit_to(*state_window_s(mission))
            self._certified.new_leg()
            if self._next_tick is None:  # the old leg's schedule had ended: resume on the tick grid
                period = self.cfg.period_s
                self._next_tick = round(math.ceil((self._last_state_s + 1e-9) / period) * period, 9)
        self.get_logger().info(f"mission leg {mission.leg}: planning toward "
                               f"{tuple(round(v, 3) for v in mission.scenario.target_y)} by "
                               f"t = {mission.scenario.t_f_s:.2f} s")

    def _on_estimate(self, msg: ObstacleEstimateMsg) -> None:
        try:
            stamp, est = convert.msg_to_obstacle_estimate(msg)
        except convert.MessageError as exc:
            self.get_logger().error(f"rejected obstacle estimate: {exc}")
            return
        with self._lock:
            self._estimates = sorted([e for e in self._estimates if abs(e[0] - stamp) > 1e-9] + [(stamp, est)],
                                     key=lambda e: e[0])[-8:]
        self._launch()

    def _on_current(self, msg: TwistStamped) -> None:
        try:
            stamp, value = convert.msg_to_current(msg)
        except convert.MessageError as exc:
            self.get_logger().error(f"rejected current measurement: {exc}")
            return
        with self._lock:
            self._currents[round(stamp, 6)] = value
            if len(self._currents) > 2 * CURRENT_WINDOW:  # bounded: the oldest go, no estimate reads them
                for key in sorted(self._currents)[: len(self._currents) - CURRENT_WINDOW]:
                    del self._currents[key]
        self._launch()

    def _on_integral(self, raw: bytes) -> None:
        stamp = convert.raw_header_stamp_s(raw)
        if not math.isfinite(stamp):
            return
        with self._lock:
            self._integrals[round(stamp, 6)] = raw
            if len(self._integrals) > 2 * topics.STREAM_DEPTH:  # the oldest half: no tick will ask for them
                for key in sorted(self._integrals)[: topics.STREAM_DEPTH]:
                    del self._integrals[key]
        if self._request is not None:
            self._launch()

    def _integral_in_force(self, t_s: float, give_up: bool) -> tuple[bool, np.ndarray | None, str]:
        """The feedback's integral ``F_I`` [N] with which it answered the state at ``t_s``: ``(found, F_I or
        None (zero), source)``. Giving up, the newest one before ``t_s``; none, or one that does not decode:
        zero, as the first plan of a mission."""
        if not self.planner.config.gains.has_integral:
            return True, None, "none"
        raw = self._integrals.get(round(t_s, 6))
        source = "feedback"
        if raw is None:
            if not give_up:
                return False, None, ""
            before = [k for k in self._integrals if k <= t_s + 1e-9]
            raw, source = (self._integrals[max(before)], "feedback (earlier)") if before else (None, "zero")
        if raw is None:
            return True, None, source
        try:
            _, integral = convert.msg_to_integral(deserialize_message(raw, JointState))
        except Exception as exc:  # noqa: BLE001 - any payload (corrupt CDR, refused values): plan from zero
            self.get_logger().error(f"unusable feedback integral at t = {t_s:.3f} s ({exc}); planning from zero")
            return True, None, "zero"
        return True, integral, source

    def _current_in_force(self, t_s: float, give_up: bool) -> tuple[bool, float | None]:
        """The current estimate at ``t_s`` [m/s]: the mean of the newest :data:`CURRENT_WINDOW`
        measurements stamped at or before it, once the one of the newest obstacle estimate's stamp
        before ``t_s`` is here (``None``: none yet)."""
        if self.planner is None or self.planner.environment is None:
            return True, None
        stamps = [s for s, _ in self._estimates if s <= t_s + 1e-9]
        if stamps and round(stamps[-1], 6) not in self._currents and not give_up:
            return False, None
        values = [v for _s, v in sorted((s, v) for s, v in self._currents.items() if s <= t_s + 1e-9)]
        return True, (float(np.mean(values[-CURRENT_WINDOW:])) if values else None)

    def _on_state(self, raw: bytes) -> None:
        stamp = convert.raw_header_stamp_s(raw)
        if not state_in_stream(self, stamp):
            return  # a lone far stamp (forged, corrupt) neither plans nor moves the tick grid
        with self._lock:
            self._last_state_s = max(self._last_state_s, stamp)
            if self._request is not None or self._next_tick is None:
                return
            if stamp + 1e-9 < self._next_tick:
                return
        try:
            t, x = convert.msg_to_state(deserialize_message(raw, JointState))
        except convert.MessageError as exc:
            self.get_logger().warning(f"ignoring unusable state: {exc}")
            return
        with self._lock:
            if self._request is not None or self._next_tick is None or t + 1e-9 < self._next_tick:
                return
            self._request = (self._next_tick, t, x, time.monotonic())
        self._launch()

    @contextlib.contextmanager
    def _preparing(self):
        """Beat the heartbeat (about the first tick's state) while the first problems build.

        The build runs in the mission callback, which holds the intake group, so the heartbeat
        timer cannot fire; a thread of its own beats instead. On a machine with an empty compile
        cache the build takes minutes, longer than the simulator's ``peer_timeout_s``.
        """
        done = threading.Event()

        def beat() -> None:
            while self.context.ok():
                try:
                    self._pub_heartbeat.publish(convert.heartbeat_msg(self._next_tick or 0.0, self.get_name()))
                except Exception:  # noqa: BLE001 - shut down under the build: nobody is left to tell
                    return
                if done.wait(topics.HEARTBEAT_PERIOD_S):
                    return

        thread = threading.Thread(target=beat, name="uuv_planner_preparing", daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join()

    def _heartbeat(self) -> None:
        """Taken a tick's state and not yet answered it (waiting for its estimate, or solving): say so, so
        that a long solve is not taken for a dead planner."""
        with self._lock:
            request = self._request
        if request is not None:
            self._pub_heartbeat.publish(convert.heartbeat_msg(request[1], self.get_name()))

    def _launch(self) -> None:
        """Hand the tick's state to the solver once the estimate in force at it is here."""
        with self._lock:
            if self._request is None or self._job is not None:
                return
            tick, t, x, since = self._request
            waited = time.monotonic() - since
            found, est = estimate_in_force(self._estimates, t, give_up=waited > self.cfg.estimate_wait_s)
            found_current, current = self._current_in_force(t, give_up=waited > self.cfg.estimate_wait_s)
            found_integral, integral, source = self._integral_in_force(t, give_up=waited > self.cfg.estimate_wait_s)
            if not (found and found_current and found_integral):
                return
            if waited > self.cfg.estimate_wait_s:
                self.get_logger().warning(f"tick {tick:.2f} s: no obstacle estimate or feedback integral for "
                                          f"t = {t:.3f} s within {self.cfg.estimate_wait_s} s; planning on the "
                                          f"newest estimate held, from the integral of: {source}")
            self._job = (tick, x, est, current, (integral, source), t)
        self._wake.set()

    def _plan_offline(self, mission: Mission) -> None:
        """The offline phase: the leg's first plan, from the mission's known start at t = 0, solved (and
        certified, with no wall budget) before the clock starts, and published as tick 0's answer."""
        wall0 = time.perf_counter()
        result = self.planner.plan(mission.scenario.initial_state(), 0.0)
        solve_wall = time.perf_counter() - wall0
        if self.online_cfg.certify and result.feasible and result.plan is not None:
            result = self.planner.certify(result, self._certify_rng,
                                          dataclasses.replace(self.online_cfg.certify_config(), budget_s=1e9))
        # it answers a tick as early before the clock as a replan's compute delay, so that a lockstep
        # feedback takes it over at its start, t = 0 (docs/graph.md, "Two phases")
        self._finish(-self.online_cfg.compute_delay_s, result, solve_wall, time.perf_counter() - wall0, "none", None,
                     {"phase": "offline", "budget_s": 0.0, "plan_start_s": 0.0, "late_by_s": 0.0}, next_tick=0.0)

    def _in_force(self, t_s: float):
        """The plan in force at ``t_s``: the latest published that has started (``None``: none)."""
        started = [plan for plan in self._published if plan.t0_s <= t_s + 1e-9]
        return started[-1] if started else None

    def _solve(self, tick: float, x, estimate: ObstacleEstimate | None, current_m_s: float | None = None,
               integral: tuple = (None, "none"), state_t: float | None = None) -> None:
        """Replan from the tick's state ``x`` (stamped ``state_t``) and the feedback's ``integral``: ``(F_I
        [N] or None (zero), where it came from)``."""
        integral_n, integral_source = integral
        state_t = tick if state_t is None else state_t
        with self._lock:
            mission = self.mission
        if mission.scenario != self.planner.scenario:
            retarget(self.planner, mission)
            self._published = []
        if current_m_s is not None:  # the measured current replaces the mission's estimate of it
            self.planner.update_environment(dataclasses.replace(self.planner.environment,
                                                                current_surface_m_s=current_m_s))
        if estimate is not None:
            self.planner.update_obstacles(estimate.obstacles, ObstacleUncertainty(
                estimate.position_halfwidth_m, estimate.size_rel))
        wall0 = time.perf_counter()
        timing = None
        start, x0, integral0, budget = tick, x, integral_n, None
        if self.online_cfg.delay_compensation:
            b = self._budget.next(limit_s=mission.scenario.t_f_s - tick - self.planner.config.dt_s)  # a step is left
            start = round(tick + b, 9)
            # where the vehicle will be when the plan takes over, flying the plan in force till then
            x0, integral0 = predict_state(self.planner, self._in_force(state_t), x, integral_n, state_t,
                                          max(start, state_t))
            if self.online_cfg.realtime:  # on the wall clock the solve stops at its start, with its best iterate
                budget = SolveBudget(deadline_s=time.monotonic() + max(start - self._now_s(), 0.0))
            timing = {"budget_s": b, "plan_start_s": start}
        result = self.planner.plan(x0, start, integral_n=integral0, measured=True, budget=budget)
        solve_wall = time.perf_counter() - wall0
        if self.online_cfg.certify and result.feasible and result.plan is not None:
            config = self.online_cfg.certify_config()
            if budget is not None:  # certification keeps within what is left of the budget
                config = dataclasses.replace(config, budget_s=max(budget.deadline_s - time.monotonic(), 1e-3))
            result = self.planner.certify(result, self._certify_rng, config)
        wall = time.perf_counter() - wall0
        if timing is not None:
            self._budget.record(wall)
            ready = self._now_s() if self.online_cfg.realtime else tick + self.online_cfg.compute_delay_s
            taken, late_by = judge_arrival(start, ready, self.online_cfg.late_tolerance_s)
            timing.update(late_by_s=late_by, discarded_late=not taken)
        self._finish(tick, result, solve_wall, wall, integral_source, integral_n, timing)

    def _now_s(self) -> float:
        """Sim time now, as the newest state says [s] (on the wall clock it runs at the wall's pace)."""
        return self._last_state_s

    def _finish(self, tick: float, result, solve_wall: float, wall: float, integral_source: str, integral_n,
                timing: dict | None, next_tick: float | None = None) -> None:
        """Publish the plan if it is to be flown, and answer the tick."""
        self.solve_times_s.append(wall)
        if timing is None:  # without delay compensation: on the wall clock a solve past late_after_s is late
            late = self.online_cfg.realtime and wall > self.cfg.late_after_s
        else:
            late = timing.get("discarded_late", False)
        publish = result.feasible and result.plan is not None and not late
        certification = result.certification
        held = publish and not self._certified.admits(result, tick)
        publish = publish and not held
        if publish:
            self._certified.flown(result)
            self._published = self._published[-4:] + [result.plan]
            self._pub_plan.publish(convert.plan_to_msg(result.plan))
            self._pub_path.publish(convert.path_msg(output_map(result.plan.nominal), result.plan.t0_s))
            if result.samples is not None:
                self._pub_samples.publish(convert.plan_samples_markers(output_map(result.samples), result.plan.t0_s))
        flagged = certification is not None and not certification.certified
        late_by = (timing or {}).get("late_by_s", 0.0)
        level = "ok" if publish and not flagged and late_by <= 0.0 else ("warn" if result.plan is not None else "error")
        if held:
            message = "uncertified: keeping the last certified plan in force"
        elif publish:
            message = "uncertified plan published (flagged)" if flagged else "plan published"
        elif late and timing is not None:
            message = f"late by {late_by:.3f} s: discarded, keeping the plan in force"
        else:
            message = f"{'late' if late else result.status}: keeping the last feasible plan in force"
        certified = {} if certification is None else {**certification.summary(), "solve_only_time_s": solve_wall}
        solved_from = self.planner.start_integral_n if result.plan is not None else integral_n
        integral_values = {} if solved_from is None else {f"integral0_n_{j}": float(v) for j, v in enumerate(solved_from)}
        self._answer(tick, level, message, result.plan.t0_s if publish else None, next_tick=next_tick, values={
            **(timing or {}),
            "status": result.status, "reason": result.reason,
            "method": self.mission.method, "solve_time_s": wall, "iterations": result.iterations,
            "cvar_m": _num(result.cvar_m), "objective": _num(result.objective),
            "terminal_mean_sq_error_m2": _num(result.terminal_mean_sq_error_m2),
            "terminal_mean_distance_m": _num(result.terminal_mean_distance_m),
            "terminal_mean_speed_m_s": _num(result.terminal_mean_speed_m_s), "late": late, **certified,
            "integral_source": integral_source, **integral_values,
            **({} if self.planner.environment is None  # the water planned in: the current estimate in force
               else {"current_estimate_m_s": self.planner.environment.current_surface_m_s}),
        })

    def _answer_failure(self, tick: float, exc: Exception, next_tick: float | None = None, phase: str = "") -> None:
        """A solve that raised: logged, and its tick answered with no plan."""
        self.get_logger().error(f"{'the offline plan' if phase else 'planning'} failed: {exc!r}")
        self._answer(tick, "error", f"failed: {exc!r}", None,
                     {"status": "failed", "reason": repr(exc), **({"phase": phase} if phase else {})}, next_tick)

    def _answer(self, tick: float, level: str, message: str, plan_t0_s: float | None, values: dict,
                next_tick: float | None = None) -> None:
        """Publish the tick's status (naming the next tick and the plan, if any) and take the next tick's state;
        ``next_tick``: the tick after ``next_tick`` is the one named (the offline answer: the first after 0)."""
        next_tick = self._schedule_after(tick if next_tick is None else next_tick)
        answer = TickAnswer(tick, next_tick, plan_t0_s)
        values = {**convert.tick_answer_values(answer), **values}
        self.results.append(values)
        self._pub_status.publish(convert.diagnostics_msg("uuv_planner", level, message, values, tick))
        # the typed handshake last: once the feedback has it, the status is already out
        self._pub_tick.publish(convert.tick_msg(
            answer, values.get("solve_time_s", math.nan), values.get("iterations", 0),
            _finite_or_nan(values.get("cvar_m")), _finite_or_nan(values.get("terminal_mean_sq_error_m2")),
            values.get("status") in ("feasible", "budget"), _finite_or_nan(values.get("certified_collision_bound")),
            str(values.get("status", "")), str(values.get("reason", ""))))
        with self._lock:
            self._next_tick, self._request, self._job = next_tick, None, None


#: the current estimate averages this many of the newest measurements (one a second: the last half minute);
#: the buffer holds at most twice as many, so no flood of them grows it
CURRENT_WINDOW = 32


def _finite_or_nan(v) -> float:
    return float(v) if v is not None and math.isfinite(float(v)) and float(v) > -1e299 else math.nan


def _num(v: float) -> float:
    return float(v) if math.isfinite(v) else -1e300


def main(args=None) -> int:
    return run_node("uuv_planner_node", PlannerNode, args)


if __name__ == "__main__":
    sys.exit(main())
