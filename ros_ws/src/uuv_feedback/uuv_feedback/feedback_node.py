"""uuv_feedback_node: the high-rate saturated PD law on every measured state.

Each ``/uuv/state`` is answered with one ``/uuv/command`` carrying the same
stamp (each change of mode is published on ``/uuv/feedback/status`` and
``/diagnostics``): ``sat(u_ff + K (x_nom - x))`` on the plan in force, or a
documented safe hold (see ``uuv_feedback.tracker``). The law's integral ``F_I``
that a command was made with goes on ``/uuv/feedback/integral`` for the states
the planner plans from (in lockstep the first at or after each tick, otherwise
every one): the replans start their samples from it.
Plans are validated (joint names, lengths, strictly increasing times, NaN);
a bad plan is logged and the previous one kept. The gains and the model are
the mission's (``/uuv/mission``): the node answers no state before the first
mission, and takes the gains of each later leg.

Lockstep: the planner answers every replan tick on ``/uuv/planner/tick`` (a
``uuv_interfaces/PlannerTick``), naming the next tick and the plan it published, if any. At ``t >= tick + activation_latency_s`` the
answer to state t waits until that status and plan are both here, so the plan
takes over at exactly the same simulated instant on every run. A solve may
take long (a cold one under load, 20 s was seen); a planner at work says so on
``/uuv/planner/heartbeat``, and the node passes it on to the simulator on
``/uuv/feedback/heartbeat`` while it holds a state for it. A planner silent for
``planner_answer_timeout_s``, or with no answer after
``planner_solve_timeout_s`` however alive (wall), is declared dead and the
vehicle carries on with the plan in force, then holds.
"""
from __future__ import annotations

import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from uuv_interfaces.msg import PlannerTick
from trajectory_msgs.msg import JointTrajectory
from uuv_msgs_py import convert, topics
from uuv_msgs_py.params import declare_config
from uuv_msgs_py.runner import (LATENCY_WINDOW, answer_state, run_node, stamp_guard, state_in_stream,
                               subscribe_heartbeat, subscribe_json)

from uuv_sim.mission import Mission, mission_for_graph, state_window_s

from .tracker import HOLD_BAD_STATE, PlanTracker, TrackerConfig


#: tick answers, plans seen and plans waiting for their answer kept at most (a genuine run needs two or three:
#: a flood of forged ones is pruned, the newest plans and the nearest ticks kept)
MAX_PENDING = 64


def _keep_newest(ordered: dict) -> None:
    """Drop the oldest entries of an insertion-ordered dict beyond :data:`MAX_PENDING`."""
    while len(ordered) > MAX_PENDING:
        del ordered[next(iter(ordered))]


@dataclass(frozen=True)
class FeedbackNodeConfig:
    """Feedback node settings.

    Attributes:
        lockstep: wait for the planner's answer at each tick (deterministic runs).
        expect_first_tick_s: lockstep: the first planner tick to wait for (negative with delay
            compensation: the offline plan's, answered before the clock) [s].
        planner_answer_timeout_s: lockstep: declare a planner dead that is silent (neither answer nor
            heartbeat) this long while a state waits for it [wall s].
        planner_solve_timeout_s: lockstep: declare it dead when a tick's answer takes this long, heartbeats
            or not (a hung solve) [wall s].
        state_timeout_s: real time: with no state for this long, command the trim [wall s].
    """

    lockstep: bool = True
    expect_first_tick_s: float = field(default=0.0, metadata={"range": (-600.0, 1e6)})
    planner_answer_timeout_s: float = field(default=5.0, metadata={"range": (0.01, 600.0)})
    planner_solve_timeout_s: float = field(default=120.0, metadata={"range": (0.01, 3600.0)})
    state_timeout_s: float = field(default=0.5, metadata={"range": (0.01, 60.0)})


class FeedbackNode(Node):
    CONFIGS = (TrackerConfig, FeedbackNodeConfig)  # its parameters (``--help`` lists them)
    PUBLISHES = (topics.COMMAND, topics.FEEDBACK_INTEGRAL, topics.FEEDBACK_STATUS, topics.FEEDBACK_HEARTBEAT,
                 topics.DIAGNOSTICS)

    def __init__(self, **kwargs):
        super().__init__("uuv_feedback", **kwargs)
        self.tracker_cfg = declare_config(self, TrackerConfig)
        self.cfg = declare_config(self, FeedbackNodeConfig)
        self.tracker: PlanTracker | None = None  # built from the first mission
        self.mission: Mission | None = None
        self._group = group = MutuallyExclusiveCallbackGroup()
        self._pub_cmd = topics.publisher(self, JointState, topics.COMMAND)
        self._pub_integral = topics.publisher(self, JointState, topics.FEEDBACK_INTEGRAL)
        self._pub_heartbeat = topics.publisher(self, Header, topics.FEEDBACK_HEARTBEAT)
        self.status = self._pub_status = topics.StatusPublisher(self, topics.FEEDBACK_STATUS)
        subscribe_json(self, topics.MISSION, mission_for_graph, self._on_mission, group)
        # raw: a plan too large to be one is refused by its size, before it costs a deserialization
        topics.subscription(self, JointTrajectory, topics.PLAN, self._on_plan, group, raw=True)
        topics.subscription(self, PlannerTick, topics.PLANNER_TICK, self._on_planner_tick, group)
        subscribe_heartbeat(self, topics.PLANNER_HEARTBEAT, self._on_planner_heartbeat, group)
        topics.wall_timer(self, 0.05, self._watchdog, group)
        self._lock = threading.Lock()
        self._next_tick = self.cfg.expect_first_tick_s if self.cfg.lockstep else None
        self._answers: dict = {}  # tick -> (plan t0 or None, next tick or None), not yet consumed
        self._integral_tick: float | None = None  # the tick whose state's integral was published last
        self._plans_seen: dict[int, None] = {}  # plan starts [us], the newest MAX_PENDING (insertion-ordered)
        self._unoffered: dict[int, object] = {}  # lockstep: plans (by start, in us) waiting for their tick's answer
        self._deferred: tuple[float, JointState, float] | None = None
        self.planner_alive = True
        self._planner_heard_wall = -float("inf")  # the planner's last heartbeat [monotonic s]
        self._last_state_wall = time.monotonic()
        self._last_t = 0.0
        self.modes: dict[str, int] = {}
        self.mode: str | None = None
        self.latencies_s: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self.rejected_plans = 0
        self._flown = None  # the plan in force after the last state answered
        self.planner_wait_s = 0.0  # wall time states waited for the planner's answers (lockstep)
        self._early_plans: deque[bytes] = deque(maxlen=8)  # before the mission; a flood keeps only the last

    def _on_mission(self, mission: Mission) -> None:
        first = self.tracker is None
        if first:
            self.tracker = PlanTracker(self.tracker_cfg, mission.model, mission.gains)
        elif mission.gains != self.mission.gains:
            self.tracker.set_gains(mission.gains)
        self.tracker.arrive(mission.scenario.target_y, mission.scenario.t_f_s)
        self.mission = mission
        stamp_guard(self).limit_to(*state_window_s(mission))
        if first:  # only now can a state be answered: subscribing says "ready" to the simulator
            topics.subscription(self, JointState, topics.STATE, self._on_state, self._group)
            for plan in self._early_plans:
                self._on_plan(plan)
            self._early_plans.clear()

    # -- planner hand-over (lockstep) ----------------------------------------------------------------
    def _waiting(self, t: float) -> bool:
        if not self.cfg.lockstep or not self.planner_alive or self._next_tick is None:
            return False
        return t + 1e-9 >= self._next_tick + self.tracker_cfg.activation_latency_s

    def _advance_schedule(self) -> None:
        """Consume complete answers: status received and its plan (if any) too."""
        while self._next_tick is not None:
            key = round(self._next_tick, 6)
            if key not in self._answers:
                return
            plan_t0, next_tick = self._answers[key]
            if plan_t0 is not None and round(plan_t0 * 1e6) not in self._plans_seen:
                return
            del self._answers[key]  # consumed: its plan, if any, has been offered
            self._next_tick = next_tick

    def _release(self) -> None:
        self._advance_schedule()
        if self._deferred is not None and not self._waiting(self._deferred[0]):
            _, msg, since = self._deferred
            self._deferred = None
            self.planner_wait_s += time.monotonic() - since
            self._answer(msg)

    # -- callbacks ---------------------------------------------------------------------------------------
    def _on_state(self, msg: JointState) -> None:
        self._last_state_wall = time.monotonic()
        t = convert.from_stamp(msg.header.stamp)
        if not state_in_stream(self, t):  # a lone far stamp: answered with the fallback, moves no clock
            answer_state(self, msg, self.tracker.command, self._pub_cmd, in_stream=False)
            return
        self._last_t = t
        if self._waiting(t):
            # the wait is timed from the first state that had to wait for this tick
            since = self._deferred[2] if self._deferred is not None else time.monotonic()
            if self._deferred is not None:
                self._answer(self._deferred[1])  # a newer state overtook it: answer in order
            self._deferred = (t, msg, since)
            self._release()
            return
        self._answer(msg)

    def _answer(self, msg: JointState) -> None:
        answer_state(self, msg, self.tracker.command, self._pub_cmd, in_stream=True)
        t = convert.from_stamp(msg.header.stamp)
        if self.tracker.active is not self._flown:  # a plan took over: when, and which (the report's plan age)
            self._flown = self.tracker.active
            self.status.publish(convert.plan_taken_msg(self.get_name(), self._flown.t0_s, t))
        if self._integral_due(t):  # the integral the command was made with: a replan from this state starts from it
            self._pub_integral.publish(convert.integral_to_msg(self.tracker.integral_n, t))

    def _integral_due(self, t: float) -> bool:
        """Lockstep, with the planner's next tick known: only the first state at or after that tick, the
        one the planner plans from (a 200 Hz stream would be sent, recorded and read for nothing).
        Otherwise every state, whichever the planner takes."""
        if not self.cfg.lockstep or self._next_tick is None:
            return True
        if t + 1e-9 >= self._next_tick and self._integral_tick != self._next_tick:
            self._integral_tick = self._next_tick
            return True
        return False

    def _on_plan(self, raw: bytes) -> None:
        if self.tracker is None:
            self._early_plans.append(raw)
            return
        try:
            plan = convert.raw_to_plan(raw)
        except convert.MessageError as exc:
            self.rejected_plans += 1
            self.get_logger().error(f"rejected plan: {exc}; keeping the plan in force")
            self._status("error", f"rejected plan: {exc}")
            return
        key = round(plan.t0_s * 1e6)
        self._plans_seen[key] = None
        _keep_newest(self._plans_seen)
        if self.cfg.lockstep:  # it takes over by its tick's answer: offered once that is here too
            self._unoffered[key] = plan
            _keep_newest(self._unoffered)
            self._offer_answered()
        else:
            self._offer(plan, None)
        self._release()

    def _offer(self, plan, tick_s: float | None) -> None:
        """Hand a plan to the tracker; in lockstep it takes over no earlier than its tick plus the
        simulated compute delay (``activation_latency_s``), whatever its own start."""
        not_before = None if tick_s is None else tick_s + self.tracker_cfg.activation_latency_s
        reason = self.tracker.offer(plan, self._last_t, not_before)
        if reason:
            self.rejected_plans += 1
            self.get_logger().error(f"rejected plan: {reason}; keeping the plan in force")
            self._status("error", f"rejected plan: {reason}")

    def _offer_answered(self) -> None:
        """Offer every plan whose tick's answer names it."""
        for tick, (plan_t0, _next) in list(self._answers.items()):
            key = None if plan_t0 is None else round(plan_t0 * 1e6)
            if key in self._unoffered:
                self._offer(self._unoffered.pop(key), tick)

    def _on_planner_tick(self, msg: PlannerTick) -> None:
        try:
            answer, _figures = convert.msg_to_tick(msg)
        except convert.MessageError as exc:
            self.get_logger().error(f"ignored planner tick: {exc}")
            return
        if self._next_tick is not None and answer.tick_s > self._next_tick + 1e-9:
            self._next_tick = answer.tick_s  # ticks were missed (planner was down): resume from this one
        self._answers[round(answer.tick_s, 6)] = (answer.plan_t0_s, answer.next_tick_s)
        while len(self._answers) > MAX_PENDING:  # a flood of forged ticks: the farthest ahead go first
            del self._answers[max(self._answers)]
        self._offer_answered()
        self.planner_alive = True
        self._release()

    def _on_planner_heartbeat(self, _t_s: float) -> None:
        self._planner_heard_wall = time.monotonic()
        if self._deferred is not None and self.planner_alive:  # the simulator waits on the state held
            self._pub_heartbeat.publish(convert.heartbeat_msg(self._deferred[0], self.get_name()))

    def _planner_presumed_dead(self, now: float) -> str:
        """Why the planner a state waits for is presumed dead (empty: it is not, or nothing waits)."""
        if self._deferred is None:
            return ""
        since = self._deferred[2]
        if now - max(since, self._planner_heard_wall) > self.cfg.planner_answer_timeout_s:
            return f"silent for {self.cfg.planner_answer_timeout_s} s"
        if now - since > self.cfg.planner_solve_timeout_s:
            return f"at work but unanswered for {self.cfg.planner_solve_timeout_s} s"
        return ""

    def _watchdog(self) -> None:
        now = time.monotonic()
        why = self._planner_presumed_dead(now)
        if why:
            self.get_logger().error(f"no planner answer for the tick due at t = {self._deferred[0]:.3f} s, {why}: "
                                    "planner presumed dead, continuing on the plan in force, then holding")
            self._status("error", "planner presumed dead")
            self.planner_alive = False
            self._release()
        if not self.cfg.lockstep and self.tracker is not None and now - self._last_state_wall > self.cfg.state_timeout_s:
            self._pub_cmd.publish(convert.command_to_msg(self.tracker.trim, self._last_t))
            if self.mode != HOLD_BAD_STATE:
                self.mode = HOLD_BAD_STATE
                self.status.publish(convert.mode_msg(self.get_name(), HOLD_BAD_STATE, self._last_t))
            self._last_state_wall = now

    def _status(self, level: str, message: str) -> None:
        self._pub_status.publish(convert.diagnostics_msg(
            "uuv_feedback", level, message, {"t_s": self._last_t, "rejected_plans": self.rejected_plans,
                                             **{f"mode:{k}": v for k, v in self.modes.items()}}, self._last_t))


def main(args=None) -> int:
    return run_node("uuv_feedback_node", FeedbackNode, args)


if __name__ == "__main__":
    sys.exit(main())
