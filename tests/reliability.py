"""The reliability catalogue: each attack class tried, what must happen, and the tests that try it.

``conftest.py`` records every test's outcome. When a run has executed every test
named here, it writes the run's outcomes per attack class as a JSON record to a
temporary file (``$UUV_RELIABILITY_RECORD``, or ``uuv_reliability.json`` in the
system's temporary folder) and names it. No test writes to the repository:
``tools/make_docs.py --reliability-record FILE`` takes a record into the committed
``docs/data/reliability.json``, from which it writes the table of
``docs/reliability.md``.
"""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Attack:
    name: str
    tried: str
    expected: str
    tests: tuple[str, ...]  # node ids; a parametrized test counts with all its cases


ATTACKS = (
    Attack("Plant poisoning", "`sat(1e20)`; 10 000 random finite commands up to 1e300 N",
           "exact saturation; the plant stays finite; actuators deliver at most their bounds",
           ("tests/test_fuzz.py::test_sat_is_exact_for_any_finite_input",
            "tests/test_fuzz.py::test_the_plant_stays_finite_under_random_commands_of_any_magnitude")),
    Attack("Malformed payloads", "10 000 per decoder (state, command, feedback integral, plan, estimate, tick, goal, mission): "
           "wrong shapes and types, valid JSON of the wrong shape, huge, NaN, giant arrays",
           "a typed object or a `MessageError`, never another exception",
           ("tests/test_fuzz.py::test_any_joint_state_is_a_state_a_command_and_an_integral_or_a_message_error",
            "tests/test_fuzz.py::test_any_typed_estimate_is_an_obstacle_estimate_or_a_message_error",
            "tests/test_fuzz.py::test_any_planner_tick_is_a_tick_answer_or_a_message_error",
            "tests/test_fuzz.py::test_any_point_is_a_goal_or_a_message_error",
            "tests/test_fuzz_mission.py::test_any_joint_trajectory_is_a_plan_or_a_message_error",
            "tests/test_fuzz_mission.py::test_any_string_is_a_mission_or_a_clear_refusal",
            "tests/test_fuzz.py::test_any_status_is_statuses_or_a_message_error",
            "tests/test_fuzz.py::test_any_cell_payload_is_a_cell_or_a_reason")),
    Attack("Forged messages in a running graph", "mid-run, from a second participant: planner status with "
           "`tick_s=\"abc\"`, simulator status with `slack_onsets=\"abc\"`, a goal and 300 states stamped 1e6 s, "
           "malformed ticks and estimates, a 1e30 plan, a 10^5-point plan, a state stamped "
           "1e6 s, `{}` as the mission, a bad world",
           "each refused at the node's edge, no callback error, no stall; ground truth byte-identical to the "
           "unattacked run; the bag scores the same",
           ("tests/test_nodes.py::test_forged_messages_on_every_input_change_nothing_in_a_running_mission",
            "tests/test_nodes.py::test_a_goal_waits_for_a_state_of_the_missions_time_and_a_forged_far_stamp_moves_nothing",
            "tests/test_feedback.py::test_one_far_stamp_moves_no_clock_but_a_confirmed_jump_does")),
    Attack("Bad plans and states at the feedback", "NaN/inf states, non-increasing times, out-of-bounds and "
           "over-long plans; a callback that raises",
           "`hold:bad-state` or the plan refused with its reason; no NaN command; the node lives on",
           ("tests/test_nodes.py::test_feedback_node_rejects_bad_plans_and_states_and_never_emits_nan",
            "tests/test_nodes.py::test_a_plan_out_of_bounds_or_too_long_is_refused_and_a_raising_callback_does_not_kill_its_node")),  # noqa: E501
    Attack("Bad goals", "NaN, above the surface, below the seabed, inside the obstacle, wrong frame; "
           "10 km away (a 20 002 s leg); a Foxglove client publishing on another channel",
           "refused with the reason on `mission/status`; the run byte-identical to one without them; a leg of "
           "at most 120 s; a client's only channel the goal's, validated like any goal",
           ("tests/test_nodes.py::test_malformed_goals_are_refused_and_the_vehicle_flies_on_exactly_as_without_them",
            "tests/test_mission.py::test_a_goal_is_a_new_leg_from_where_the_vehicle_is",
            "tests/test_nodes.py::test_a_foxglove_client_sees_frames_and_diagnostics_and_its_point_becomes_the_next_goal")),  # noqa: E501
    Attack("A node killed in lockstep", "`kill -9` of the sim, planner, feedback, mission node or recorder "
           "mid-run (`--processes`)",
           "the mission ends within 30 s; exit 1 naming the node; the bag closed (recovered if the recorder "
           "died) and scorable",
           ("tests/test_faults.py::test_a_feedback_killed_in_lockstep_ends_the_run_on_the_trim_and_the_launcher_says_so",
            "tests/test_faults.py::test_any_node_killed_in_lockstep_ends_the_mission_naming_it_with_a_closed_bag",
            "tests/test_faults.py::test_a_planner_killed_mid_mission_leaves_safe_hold_and_a_readable_bag",
            "tests/test_faults.py::test_a_planner_that_raises_still_answers_every_tick_and_the_vehicle_holds")),
    Attack("A slow or hung planner in lockstep", "a solve longer than the feedback's 5 s silence (a cold "
           "harbour solve took 21 s under CI's load); a planner at work that never answers",
           "the slow solve waited for on its heartbeat, passed on to the simulator (no command timeout); the "
           "hung one given up after `planner_solve_timeout_s`, the vehicle on the plan in force, then holding",
           ("tests/test_faults.py::test_a_planner_at_work_longer_than_a_silence_may_last_is_waited_for_and_a_hung_one_given_up",)),  # noqa: E501
    Attack("A planner too slow for its period", "a simulated compute delay of 2 periods in lockstep; on the "
           "wall clock, a first plan that can never be feasible",
           "every late replan discarded with how late it was, the offline plan flown to the target without "
           "collision; without a first plan the clock never starts and the run exits 1 saying so",
           ("tests/test_online.py::test_a_compute_delay_of_two_periods_discards_every_replan_and_the_offline_plan_is_flown",  # noqa: E501
            "tests/test_online.py::test_a_real_time_run_that_flies_no_plan_exits_non_zero_saying_so")),
    Attack("A killed launcher", "`kill -9` and Ctrl-C of `mission.py --processes`",
           "no node alive after 20 s, no temporary file left; on Ctrl-C exit 130 with the bag closed",
           ("tests/test_faults.py::test_no_node_and_no_file_outlives_a_killed_launcher",)),
    Attack("A killed or mixed campaign", "`kill -9` and Ctrl-C of `evaluate.py --workers 2`; resuming with "
           "another seed or models; truncated, empty and edited cell files",
           "no worker alive after 3 s; Ctrl-C exits 130 keeping finished cells; cells keyed by every setting; "
           "a bad cell is named and recomputed",
           ("tests/test_campaign.py::test_no_campaign_worker_outlives_evaluate",
            "tests/test_metrics_stats.py::test_a_resumed_campaign_never_reuses_cells_of_other_settings_and_recomputes_corrupt_ones",  # noqa: E501
            "tests/test_metrics_stats.py::test_a_cell_is_refused_naming_what_does_not_match_this_campaign")),
    Attack("A killed recorder", "`kill -9` of the recorder mid-run",
           "the MCAP chunks up to the last flush are read; the launcher rewrites them as a closed bag",
           ("tests/test_faults.py::test_recorder_killed_hard_leaves_a_file_the_mcap_library_reads",)),
    Attack("A recorder that dies, a run stopped short", "`--foxglove 99999` (the recorder refuses the port "
           "and exits); `--wall-timeout 1`; a bag cut before `t_f`",
           "the launcher ends on the death event, naming it, no timeout waited out; every such run exits 1 with "
           "one line saying why; `score_bag.py` says the data ends before `t_f` and exits 3",
           ("tests/test_faults.py::test_a_recorder_that_cannot_start_ends_the_launcher_on_its_death_not_on_a_timeout",
            "tests/test_faults.py::test_a_run_stopped_by_the_wall_clock_timeout_exits_non_zero_and_says_so",
            "tests/test_nodes.py::test_a_bag_whose_data_ends_before_t_f_is_scored_with_that_said_and_a_status_of_its_own")),  # noqa: E501
    Attack("A busy machine", "two processes keeping both cores busy beside a lockstep mission",
           "the same `/uuv/state` bytes as on an idle machine (lockstep owns simulated time)",
           ("tests/test_nodes.py::test_lockstep_beside_two_busy_processes_measures_the_same_states",)),
    Attack("Floods", "20 000 in-range current measurements with distinct stamps",
           "the planner's buffer stays bounded (the newest 32 are averaged); nothing stalls",
           ("tests/test_nodes.py::test_a_flood_of_current_measurements_grows_no_buffer_of_the_planner",)),
    Attack("Bad bags", "NaN states, malformed plans and corrupt CDR inside a bag; zero-byte, garbage and "
           "missing files, an empty folder, a FIFO named `z.mcap`; a bag of the untyped 0.16.0 form",
           "bad messages skipped and counted, the rest scored; a broken bag refused in one line (exit 2)",
           ("tests/test_nodes.py::test_a_bag_with_bad_messages_is_read_and_scored_with_them_skipped_and_counted",
            "tests/test_scripts.py::test_scripts_refuse_bad_arguments_and_bad_bags_in_one_line",
            "tests/test_nodes.py::test_a_bag_of_the_untyped_form_still_scores_as_it_did")),
    Attack("Bad parameters and arguments", "out-of-range and wrong-type node parameters (recorder "
           "`flush_period_s` 0, -1), `set_parameters` at run time, bad script arguments, bad mission files "
           "(`leg: [1]`, 10 000-deep nesting, 1 MiB, 65 obstacles)",
           "exit 2 with one line naming it, before anything is created; run-time changes refused with a reason",
           ("tests/test_nodes.py::test_out_of_range_parameters_are_refused_with_a_message",
            "tests/test_nodes.py::test_every_node_executable_explains_its_parameters_and_refuses_bad_ones_in_one_line",
            "tests/test_nodes.py::test_recorder_parameters_are_checked_before_the_bag_exists_and_refused_at_run_time",
            "tests/test_mission.py::test_a_bad_mission_is_refused_with_its_reason",
            "tests/test_mission.py::test_a_mission_file_that_is_not_a_mission_is_refused_naming_the_file",
            "tests/test_mission.py::test_a_mission_file_of_any_size_and_shape_is_a_mission_or_one_line")),
    Attack("Network exposure", "node executables with `ROS_AUTOMATIC_DISCOVERY_RANGE` unset; "
           "`--domain-id -1` and `300`",
           "discovery on this machine only (no multicast group joined off loopback, read from "
           "`/proc/net/igmp`); bad domain ids exit 2",
           ("tests/test_nodes.py::test_node_entry_points_keep_discovery_on_this_machine_and_bad_domain_ids_are_refused",)),
)


def _matches(nodeid: str, test: str) -> bool:
    return nodeid == test or nodeid.startswith(test + "[")


def observed(outcomes: dict[str, str]) -> dict[str, dict[str, int]]:
    """Per attack class, how many of its tests ``passed``, ``failed`` or were ``skipped`` in ``outcomes``."""
    record = {}
    for attack in ATTACKS:
        results = [o for nodeid, o in outcomes.items() for t in attack.tests if _matches(nodeid, t)]
        record[attack.name] = {k: sum(r == k for r in results) for k in ("passed", "failed", "skipped")}
    return record


def verdict(counts: dict[str, int] | None) -> str:
    """One cell of the table: ``held (n tests passed)``, ``FAILED (k of n tests)`` or ``not run``."""
    if not counts or not sum(counts.values()):
        return "not run"
    total = sum(counts.values())
    if counts.get("failed"):
        return f"**FAILED** ({counts['failed']} of {total} tests)"
    if counts.get("passed") == total:
        return f"held ({total} test{'s' if total > 1 else ''} passed)"
    return f"not run ({counts.get('skipped', 0)} of {total} skipped)"


def render(record: dict[str, dict[str, int]]) -> str:
    """The table for a record of :func:`observed`."""
    lines = ["| Attack class | Tried | Expected | Observed |", "|---|---|---|---|"]
    for attack in ATTACKS:
        lines.append(f"| {attack.name} | {attack.tried} | {attack.expected} | {verdict(record.get(attack.name))} |")
    return "\n".join(lines)


def complete(outcomes: dict[str, str]) -> bool:
    """Whether ``outcomes`` holds every test of every row (a full run, not a ``-k`` subset)."""
    return all(any(_matches(nodeid, t) for nodeid in outcomes) for attack in ATTACKS for t in attack.tests)


def record_path() -> Path:
    """Where a full run writes its record: ``$UUV_RELIABILITY_RECORD``, else the system's temporary folder."""
    return Path(os.environ.get("UUV_RELIABILITY_RECORD") or Path(tempfile.gettempdir()) / "uuv_reliability.json")


def write_record(outcomes: dict[str, str], path: Path | None = None) -> Path:
    """Write the run's :func:`observed` record as JSON; returns the path."""
    path = path or record_path()
    path.write_text(json.dumps(observed(outcomes), indent=1, sort_keys=True) + "\n")
    return path
