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
    Attack("Malformed payloads", "10 000 per decoder (state, command, feedback integral, plan, estimate, tick, goal, mission, "
           "any value at any key of a valid mission, status values, campaign cells): wrong shapes and types, "
           "valid JSON of the wrong shape, huge, NaN, giant arrays",
           "a typed object or a `MessageError`, never another exception",
           ("tests/test_fuzz.py::test_any_joint_state_is_a_state_a_command_and_an_integral_or_a_message_error",
            "tests/test_fuzz.py::test_any_typed_estimate_is_an_obstacle_estimate_or_a_message_error",
            "tests/test_fuzz.py::test_any_planner_tick_is_a_tick_answer_or_a_message_error",
            "tests/test_fuzz.py::test_any_point_is_a_goal_or_a_message_error",
            "tests/test_fuzz_mission.py::test_any_joint_trajectory_is_a_plan_or_a_message_error",
            "tests/test_fuzz_mission.py::test_any_string_is_a_mission_or_a_clear_refusal",
            "tests/test_fuzz_mission.py::test_any_value_at_any_key_of_a_valid_mission_is_a_mission_or_one_value_error",
            "tests/test_fuzz.py::test_any_status_is_statuses_or_a_message_error",
            "tests/test_fuzz.py::test_any_cell_payload_is_a_cell_or_a_reason")),
    Attack("Forged messages in a running graph", "mid-run, from a second participant: planner status with "
           "`tick_s=\"abc\"`, simulator status with `slack_onsets=\"abc\"`, a goal and 300 states stamped 1e6 s, "
           "a consistent stream of 300 states from 1e6 s, malformed ticks and estimates, a 1e30 plan, a 10^5-point plan, a state stamped "
           "1e6 s, `{}` as the mission, a bad world",
           "each refused at the node's edge, no callback error, no stall; ground truth byte-identical to the "
           "unattacked run; the bag scores the same",
           ("tests/test_nodes.py::test_forged_messages_on_every_input_change_nothing_in_a_running_mission",
            "tests/test_nodes.py::test_a_goal_waits_for_a_state_of_the_missions_time_and_a_forged_far_stamp_moves_nothing",
            "tests/test_feedback.py::test_one_far_stamp_moves_no_clock_but_a_confirmed_jump_does",
            "tests/test_feedback.py::test_a_consistent_forged_stream_outside_the_missions_time_cannot_capture_the_guard")),
    Attack("Bad plans and states at the feedback", "NaN/inf states, non-increasing times, out-of-bounds and "
           "over-long plans; a callback that raises",
           "`hold:bad-state` or the plan refused with its reason; no NaN command; the node lives on",
           ("tests/test_nodes.py::test_feedback_node_rejects_bad_plans_and_states_and_never_emits_nan",
            "tests/test_nodes.py::test_a_plan_out_of_bounds_or_too_long_is_refused_and_a_raising_callback_does_not_kill_its_node")),  # noqa: E501
    Attack("Bad goals", "NaN, above the surface, below the seabed, inside the obstacle, wrong frame; "
           "10 km away (a 20 002 s leg); beyond the tether; 100 m in 10 s; a Foxglove client publishing on "
           "another channel",
           "refused with the reason on `mission/status`; the run byte-identical to one without them; a leg of "
           "at most 120 s, within `max_tether_m` of its vessel, reachable at the actuators' limits; a client's "
           "only channel the goal's, validated like any goal",
           ("tests/test_nodes.py::test_malformed_goals_are_refused_and_the_vehicle_flies_on_exactly_as_without_them",
            "tests/test_mission.py::test_a_goal_is_a_new_leg_from_where_the_vehicle_is",
            "tests/test_mission.py::test_a_goal_lies_within_the_tether_and_a_leg_within_the_actuators_reach",
            "tests/test_nodes.py::test_a_foxglove_client_sees_frames_and_diagnostics_and_its_point_becomes_the_next_goal")),  # noqa: E501
    Attack("A node killed in lockstep", "`kill -9` of the sim, planner, feedback, mission node or recorder "
           "in flight, and of the feedback, planner or mission node at start-up (`--processes`)",
           "the run ends on the death in any phase, no peer timeout waited out (the time to exit is reported); "
           "exit 1 naming the node; the bag closed (recovered if the recorder died), scorable, said to end "
           "before `t_f`",
           ("tests/test_faults.py::test_a_node_that_dies_during_start_up_ends_the_run_at_once_naming_it",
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
           "every node ends after it (waited for; the bound against a hang scales with the load), no temporary "
           "file left; on Ctrl-C exit 130 with the bag closed",
           ("tests/test_faults.py::test_no_node_and_no_file_outlives_a_killed_launcher",)),
    Attack("A killed or mixed campaign", "`kill -9` and Ctrl-C of `evaluate.py --workers 2`; resuming with "
           "another seed or models; truncated, empty and edited cell files",
           "every worker ends with it, before finishing its cell; Ctrl-C exits 130 keeping finished cells; cells "
           "keyed by every setting; a bad cell (negative error, 1e308 energy, bad paths, `models: 2.0`, a "
           "folder) is named and recomputed",
           ("tests/test_campaign.py::test_no_campaign_worker_outlives_evaluate",
            "tests/test_fuzz.py::test_any_cell_payload_is_a_cell_or_a_reason",
            "tests/test_metrics_stats.py::test_a_resumed_campaign_never_reuses_cells_of_other_settings_and_recomputes_corrupt_ones",  # noqa: E501
            "tests/test_metrics_stats.py::test_a_cell_is_refused_naming_what_does_not_match_this_campaign")),
    Attack("A killed recorder", "`kill -9` of the recorder mid-run",
           "the MCAP chunks up to the last flush are read; the launcher rewrites them as a closed bag",
           ("tests/test_faults.py::test_recorder_killed_hard_leaves_a_file_the_mcap_library_reads",)),
    Attack("Exit codes", "`--foxglove 99999` (the recorder refuses the port and exits); `--wall-timeout 1`; a "
           "frozen clock; a bag cut before `t_f`; a flight without a plan; a collision on `hold:no-plan`",
           "the launcher ends on the death event, naming it, no timeout waited out; every such run exits 1 with "
           "one line saying why and a summary whose `result` says FAILED; `score_bag.py` says the data ends "
           "before `t_f` and exits 3",
           ("tests/test_faults.py::test_a_recorder_that_cannot_start_ends_the_launcher_on_its_death_not_on_a_timeout",
            "tests/test_faults.py::test_a_run_stopped_by_the_wall_clock_timeout_exits_non_zero_and_says_so",
            "tests/test_nodes.py::test_a_bag_whose_data_ends_before_t_f_is_scored_with_that_said_and_a_status_of_its_own",  # noqa: E501
            "tests/test_online.py::test_a_flight_without_a_plan_or_a_collision_on_hold_fails_in_any_mode_and_one_mostly_without_on_the_wall_clock")),  # noqa: E501
    Attack("A busy machine", "two processes keeping both cores busy beside a lockstep mission, and beside "
           "the whole suite",
           "the same `/uuv/state` bytes as on an idle machine (lockstep owns simulated time); no test asserts a "
           "fixed wall-clock bound (`process_support.wait_until`, `budget_s`: scaled by a unit of work measured "
           "when the wait needs it)",
           ("tests/test_nodes.py::test_lockstep_beside_two_busy_processes_measures_the_same_states",)),
    Attack("Floods", "20 000 in-range current measurements with distinct stamps; 20 000 forged tick answers, "
           "500 distinct forged plans, 5 000 bad goals",
           "every buffer bounded: the planner averages the newest 32 currents; the feedback keeps at most 64 "
           "answers, plans seen and plans waiting; the mission node the latest 100 refusals; nothing stalls",
           ("tests/test_nodes.py::test_a_flood_of_current_measurements_grows_no_buffer_of_the_planner",
            "tests/test_nodes.py::test_floods_of_forged_ticks_plans_and_goals_grow_no_buffer_of_the_feedback_or_the_mission_node")),  # noqa: E501
    Attack("Bad bags", "NaN states, malformed plans and corrupt CDR inside a bag, missions with `leg` null, "
           "`[1]` or 400 digits, a status with `solve_time_s=\"abc\"`; zero-byte, garbage and "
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


@dataclass(frozen=True)
class Defect:
    number: int
    severity: str
    found: str  # what an attack did at DEFECTS_FOUND_AT
    expected: str
    tests: tuple[str, ...]


#: the commit an attack run of 106 cases against the graph and the scripts was made at; the 13 cases that
#: did not hold, the supervision the launcher lacked and the suite's fixed wall-clock bounds are below
DEFECTS_FOUND_AT = "1c617f2"
_FORGED = "tests/test_nodes.py::test_forged_messages_on_every_input_change_nothing_in_a_running_mission"
_WALL_TIMEOUT = "tests/test_faults.py::test_a_run_stopped_by_the_wall_clock_timeout_exits_non_zero_and_says_so"
_EXITS = ("tests/test_online.py::test_a_flight_without_a_plan_or_a_collision_on_hold_fails_in_any_mode_and_one_mostly_"
          "without_on_the_wall_clock")
_MISSION_FILES = "tests/test_mission.py::test_a_mission_file_of_any_size_and_shape_is_a_mission_or_one_line"
DEFECTS = (
    Defect(1, "high", "one goal 10 km away: a 20 002 s leg froze lockstep at sim 3.3 s; after the 90 s wall "
           "timeout `mission.py` exited 0 with a final error of 14 142 m",
           "refused with its reason: a leg of at most 120 s, within the tether, reachable at the actuators' limits; "
           "a wall timeout exits 1 and names a stalled clock",
           ("tests/test_mission.py::test_a_goal_is_a_new_leg_from_where_the_vehicle_is",
            "tests/test_mission.py::test_a_goal_lies_within_the_tether_and_a_leg_within_the_actuators_reach",
            "tests/test_nodes.py::test_malformed_goals_are_refused_and_the_vehicle_flies_on_exactly_as_without_them",
            _WALL_TIMEOUT, _EXITS)),
    Defect(2, "high", "a goal and 300 states stamped 1e6 s moved the mission to t = 1e6 s; the feedback's guard "
           "followed the consistent forged stream and refused every genuine state",
           "one stamp guard in every node that takes state, the mission node's included, limited to the mission's "
           "time: the forged states are passed over, the run byte-identical",
           ("tests/test_nodes.py::test_a_goal_waits_for_a_state_of_the_missions_time_and_a_forged_far_stamp_moves_nothing",
            "tests/test_feedback.py::test_a_consistent_forged_stream_outside_the_missions_time_cannot_capture_the_guard",
            _FORGED)),
    Defect(3, "high", "`--realtime` under CPU load: every command `hold:no-plan`, a collision, exit 0 saying "
           "\"replans 3/4 feasible\", no word of the pacing",
           "exit 1 for no plan flown and for a collision on hold, a `result: FAILED` row; a pacing warning below "
           "0.9 simulated s per wall s",
           (_EXITS, "tests/test_scripts.py::test_a_real_time_run_that_fell_behind_says_so_and_one_that_kept_up_or_ran_lockstep_does_not",  # noqa: E501
            "tests/test_online.py::test_a_real_time_run_that_flies_no_plan_exits_non_zero_saying_so")),
    Defect(4, "high", "one forged `/uuv/mission` with `\"leg\": null` or `[1]` crashed the launcher's scoring "
           "and `score_bag.py` (a TypeError)",
           "the forged mission skipped and counted; the bag scores as without it",
           ("tests/test_nodes.py::test_a_bag_with_bad_messages_is_read_and_scored_with_them_skipped_and_counted",
            "tests/test_mission.py::test_a_bad_mission_is_refused_with_its_reason",
            "tests/test_fuzz_mission.py::test_any_value_at_any_key_of_a_valid_mission_is_a_mission_or_one_value_error")),
    Defect(5, "medium", "a planner status with `solve_time_s=\"abc\"` or a simulator status with "
           "`slack_onsets=\"abc\"` made `score_bag.py` refuse the whole bag",
           "the status skipped and counted; the bag scores the same",
           ("tests/test_nodes.py::test_a_bag_with_bad_messages_is_read_and_scored_with_them_skipped_and_counted",
            _FORGED, "tests/test_fuzz.py::test_any_status_is_statuses_or_a_message_error")),
    Defect(6, "medium", "a bag cut at 7 s of a 10 s `t_f` (a killed recorder) scored rc 0 as the final error "
           "at `t_f`",
           "scored at the data's end with that said; `score_bag.py` exits 3, the launcher 1",
           ("tests/test_nodes.py::test_a_bag_whose_data_ends_before_t_f_is_scored_with_that_said_and_a_status_of_its_own",)),  # noqa: E501
    Defect(7, "medium", "edited cells on resume: negative errors and 1e308 energies accepted; garbage "
           "`paths_y`, `models: 2.0` or a folder as a cell crashed `evaluate.py`",
           "each named and recomputed",
           ("tests/test_fuzz.py::test_any_cell_payload_is_a_cell_or_a_reason",
            "tests/test_metrics_stats.py::test_a_cell_is_refused_naming_what_does_not_match_this_campaign",
            "tests/test_metrics_stats.py::test_a_resumed_campaign_never_reuses_cells_of_other_settings_and_recomputes_corrupt_ones")),  # noqa: E501
    Defect(8, "medium", "20 000 forged in-range currents with distinct stamps stalled the loop 7.4 s (an "
           "unpruned buffer, its mean shifted, stamps of 2^31 s taken)",
           "a bounded buffer of the newest 32 in the mission's time; nothing stalls",
           ("tests/test_nodes.py::test_a_flood_of_current_measurements_grows_no_buffer_of_the_planner",)),
    Defect(9, "medium", "the README promised goals by Foxglove's publish point; the server had no "
           "`clientPublish`",
           "client publishing on the goal channel only, validated like any goal (built with the ROS 2 interfaces)",
           ("tests/test_nodes.py::test_a_foxglove_client_sees_frames_and_diagnostics_and_its_point_becomes_the_next_goal",)),  # noqa: E501
    Defect(10, "medium", "a wall timeout exited 0",
           "exit 1 with one line naming it",
           (_WALL_TIMEOUT,)),
    Defect(11, "low", "mission YAML with `leg: [1]`, `null`, `.inf`, a 400-digit number or 10 000-deep "
           "nesting gave a traceback",
           "one line naming the file and the key, exit 2",
           (_MISSION_FILES, "tests/test_mission.py::test_a_bad_mission_is_refused_with_its_reason")),
    Defect(12, "low", "a 10 MB file parsed for 27 s; 20 000 obstacles validated for 14.6 s; a 10 MB name "
           "accepted; YAML 1.1 read `1e308` as a string",
           "at most 1 MiB, 64 obstacles, a 200-character name, refused in one line; YAML 1.2 numbers",
           (_MISSION_FILES,)),
    Defect(13, "low", "a FIFO named `z.mcap` in a bag folder hung `score_bag.py`",
           "refused in one line, exit 2",
           ("tests/test_scripts.py::test_scripts_refuse_bad_arguments_and_bad_bags_in_one_line",)),
    Defect(14, "high", "a feedback killed 6 s into a `--processes` run: the simulator waited out its 120 s "
           "peer timeout and flew on the trim (141 s in all); a recorder dead at start ended the run after 154 s",
           "the launcher ends the run on the death in any phase, naming the node",
           ("tests/test_faults.py::test_a_node_that_dies_during_start_up_ends_the_run_at_once_naming_it",
            "tests/test_faults.py::test_a_recorder_that_cannot_start_ends_the_launcher_on_its_death_not_on_a_timeout")),
    Defect(15, "medium", "on a machine with load 4-5 the suite took 29 min and failed 3 kill tests on a "
           "fixed 30 s bound",
           "each kill test waits on the launcher's exit; no fixed wall bound; lockstep beside busy processes "
           "measures the same states",
           ("tests/test_faults.py::test_any_node_killed_in_lockstep_ends_the_mission_naming_it_with_a_closed_bag",
            "tests/test_nodes.py::test_lockstep_beside_two_busy_processes_measures_the_same_states")),
)


def defect_tests() -> list[str]:
    """Every test named by a defect, once, in order."""
    return list(dict.fromkeys(t for d in DEFECTS for t in d.tests))


def _matches(nodeid: str, test: str) -> bool:
    return nodeid == test or nodeid.startswith(test + "[")


def defect_key(defect: Defect) -> str:
    return f"defect {defect.number}"


def observed(outcomes: dict[str, str]) -> dict[str, dict[str, int]]:
    """Per attack class and per defect (``defect N``), how many of its tests ``passed``, ``failed`` or were
    ``skipped`` in ``outcomes``."""
    record = {}
    for name, tests in [(a.name, a.tests) for a in ATTACKS] + [(defect_key(d), d.tests) for d in DEFECTS]:
        results = [o for nodeid, o in outcomes.items() for t in tests if _matches(nodeid, t)]
        record[name] = {k: sum(r == k for r in results) for k in ("passed", "failed", "skipped")}
    return record


def known_names() -> set[str]:
    return {a.name for a in ATTACKS} | {defect_key(d) for d in DEFECTS}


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


def render_defects(record: dict[str, dict[str, int]], reproduced: dict) -> str:
    """The table of :data:`DEFECTS`: what each test did at the commit the defect was found at
    (``reproduced``: test -> ``failed: <reason>`` or ``passed``) and in the full run of ``record``."""
    def at_found(test: str) -> str:
        outcome = reproduced["outcomes"].get(test, "not run")
        return outcome.replace("|", "\\|")

    lines = [f"| # | Severity | Found at `{DEFECTS_FOUND_AT}` | Expected now | Tests, and what each did at "
             f"`{DEFECTS_FOUND_AT}` | Now |", "|---|---|---|---|---|---|"]
    for d in DEFECTS:
        tests = "<br>".join(f"`{t.split('::')[1]}`: {at_found(t)}" for t in d.tests)
        lines.append(f"| {d.number} | {d.severity} | {d.found} | {d.expected} | {tests} | "
                     f"{verdict(record.get(defect_key(d)))} |")
    return "\n".join(lines)


def complete(outcomes: dict[str, str]) -> bool:
    """Whether ``outcomes`` holds every test of every row (a full run, not a ``-k`` subset)."""
    tests = [t for attack in ATTACKS for t in attack.tests] + defect_tests()
    return all(any(_matches(nodeid, t) for nodeid in outcomes) for t in tests)


def record_path() -> Path:
    """Where a full run writes its record: ``$UUV_RELIABILITY_RECORD``, else the system's temporary folder."""
    return Path(os.environ.get("UUV_RELIABILITY_RECORD") or Path(tempfile.gettempdir()) / "uuv_reliability.json")


def write_record(outcomes: dict[str, str], path: Path | None = None) -> Path:
    """Write the run's :func:`observed` record as JSON; returns the path."""
    path = path or record_path()
    path.write_text(json.dumps(observed(outcomes), indent=1, sort_keys=True) + "\n")
    return path
