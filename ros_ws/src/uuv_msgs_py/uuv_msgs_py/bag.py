"""MCAP rosbag2 bags: record a run, read it back as typed arrays, play it onto the graph.

* :class:`Recorder` subscribes every topic raw (CDR bytes, ``raw=True``) and
  writes them unchanged with ``rosbags`` (rosbag2 version 9, MCAP storage,
  Jazzy typestore, offered QoS recorded). It closes the pending MCAP chunk
  and flushes the file every ``flush_period_s`` of wall time, so a hard kill
  loses at most that much and leaves a file the ``mcap`` library reads
  (``metadata.yaml`` is written by :meth:`Recorder.close` on a clean stop).
* :func:`read_run` turns a bag into a :class:`Run` of typed arrays;
  :func:`read_mcap_messages` reads a bag that was never closed, and
  :func:`recover` turns one into a closed bag that every reader opens.
* :class:`Player` republishes a bag with ``/clock`` at ``rate`` x speed.

Bag time is simulated time (the recorder runs on ``use_sim_time``).
"""
from __future__ import annotations

import datetime
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import topics

JAZZY = None


#: custom_data key of metadata.yaml: when the recording began, wall clock, ISO 8601 UTC
RECORDER_STARTED_KEY = "uuv/recorder_started_utc"
ROS_DISTRO = "jazzy"  # the ROS 2 of the pinned wheels (requirements.txt)


def name_the_distro(metadata_yaml: Path) -> None:
    """Put ``ros_distro: jazzy`` into a closed bag's metadata.yaml, as rosbag2 writes it (rosbags writes
    its own name there, and in the copy it keeps inside the MCAP file, which is left as it is)."""
    import yaml

    doc = yaml.safe_load(metadata_yaml.read_text())
    doc["rosbag2_bagfile_information"]["ros_distro"] = ROS_DISTRO
    tmp = metadata_yaml.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
    tmp.replace(metadata_yaml)


#: the graph's own interface packages (built by tools/ros_wheels.py), beside the typestore's standard types
INTERFACE_PACKAGES = ("uuv_interfaces",)


def interface_definitions(package: str) -> dict[str, str]:
    """``{msgtype: .msg text}`` of an installed interface package, read from the ``share/<package>/msg``
    of the prefix its Python module is installed in (a venv, or a colcon install's package folder)."""
    import importlib

    module = importlib.import_module(package)
    prefix = Path(module.__file__).resolve().parents[4]  # <prefix>/lib/python3.X/site-packages/<package>/
    folder = prefix / "share" / package / "msg"
    found = {f"{package}/msg/{path.stem}": path.read_text() for path in sorted(folder.glob("*.msg"))}
    if not found:
        raise FileNotFoundError(f"{folder} holds no .msg file: is {package} installed (tools/ros_wheels.py)?")
    return found


def typestore():
    """rosbags' Jazzy typestore with the graph's own types registered (bags store each type's
    definition, so a reader needs neither this function nor the package)."""
    global JAZZY
    if JAZZY is None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        store = get_typestore(Stores.ROS2_JAZZY)
        for package in INTERFACE_PACKAGES:
            for msgtype, text in interface_definitions(package).items():
                store.register(get_types_from_msg(text, msgtype))
        JAZZY = store
    return JAZZY


class Recorder:
    """Writes every message of ``topic_types`` seen by ``node`` into an MCAP bag at ``path``."""

    def __init__(self, node, path: str | Path, topic_types: dict[str, str] | None = None,
                 flush_period_s: float = 0.5, callback_group=None, live_view=None):
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.node = node
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag {self.path} exists; choose a new folder")
        self.topic_types = dict(topics.TOPIC_TYPES if topic_types is None else topic_types)
        self._lock = threading.Lock()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        # stamps and log times are sim time; the wall time the recording began is kept beside them
        self._writer.set_custom_data(RECORDER_STARTED_KEY, datetime.datetime.now(datetime.timezone.utc).isoformat())
        self._connections = {}
        self._subscriptions = {}
        self.live_view = live_view  # a uuv_msgs_py.live_view.LiveView, or None
        self.counts = {t: 0 for t in self.topic_types}
        group = callback_group or MutuallyExclusiveCallbackGroup()
        store = typestore()
        # the bag names each topic as the graph does (resolved in the node's namespace, remaps applied)
        self.resolved = {topic: node.resolve_topic_name(topic) for topic in self.topic_types}
        for topic, msgtype in self.topic_types.items():
            qos = topics.qos_for(topic)
            self._connections[topic] = self._writer.add_connection(
                self.resolved[topic], msgtype, typestore=store, offered_qos_profiles=[_to_rosbags_qos(qos)])
            self._subscriptions[topic] = topics.subscription(node, _msg_class(msgtype), topic, self._callback(topic),
                                                             group, raw=True)
        self._closed = False
        self._last_flush = time.monotonic()
        self.flush_period_s = flush_period_s
        self._flush_timer = topics.wall_timer(node, flush_period_s, self.flush, group)

    def _callback(self, topic):
        conn = self._connections[topic]
        # the mission and the world also go into the bag's own metadata (custom_data)
        metadata_key = {topics.MISSION: "uuv/mission", topics.WORLD: "uuv/world"}.get(topic)

        def write(data: bytes) -> None:
            t_ns = self.node.get_clock().now().nanoseconds
            with self._lock:
                if self._closed:
                    return
                self._writer.write(conn, t_ns, data)
                self.counts[topic] += 1
                if metadata_key is not None:
                    self._keep_in_metadata(metadata_key, data)
            if self.live_view is not None:
                self.live_view.forward(self.resolved[topic], data, t_ns)

        return write

    def _keep_in_metadata(self, key: str, data: bytes) -> None:
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import String

        try:
            self._writer.set_custom_data(key, deserialize_message(data, String).data)
        except Exception as exc:  # noqa: BLE001 - a bad message is recorded anyway, just not as metadata
            self.node.get_logger().warning(f"{key} not kept in the bag's metadata: {exc!r}")

    def unmatched(self, expected) -> list[str]:
        """The topics of ``expected`` with no publisher matched yet (unknown topics count as unmatched)."""
        return [t for t in expected if t not in self._subscriptions or self._subscriptions[t].get_publisher_count() < 1]

    def flush(self) -> None:
        """Close the pending chunk and push it to disk (bounded loss on a hard kill).

        rosbags has no public flush: this uses its MCAP storage's ``chunk.bio``, ``close_chunk()``
        and ``bio`` (rosbags pinned in requirements.txt; ``tests/test_nodes.py`` checks them)."""
        with self._lock:
            storage = getattr(self._writer, "storage", None)
            if self._closed or storage is None:
                return
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write metadata.yaml. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.close()
            name_the_distro(self.path / "metadata.yaml")
        try:
            self._flush_timer.cancel()
        except Exception:  # noqa: BLE001 - the node may already be gone
            pass


def _msg_class(msgtype: str):
    import importlib

    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _to_rosbags_qos(profile):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    never = QosTime(0, 0)
    return Qos(
        QosHistory(int(profile.history)), int(profile.depth), QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)), never, never, QosLiveliness(int(profile.liveliness)), never, False,
    )


# -- reading -------------------------------------------------------------------------------
@dataclass
class Run:
    """A recorded run as typed arrays (times in simulated seconds).

    ``states``/``truth``: ``(T, 12)`` measured and true states at ``state_t``/``truth_t``;
    ``commands``: ``(C, 4)`` at ``command_t``; ``plans``: list of Plan; ``planner``,
    ``sim``, ``feedback``: lists of ``(t, values dict)`` diagnostics; ``missions``: each
    leg's mission in its dictionary form (:func:`uuv_sim.mission.mission_from_dict`
    reads it), in order; ``world``: the simulator's truth (true model and obstacles).
    Both are JSON objects as recorded: a forged one is in the list too, and the
    scorer (:mod:`uuv_planner.evaluation.score`) keeps the ones their decoders accept.
    """

    state_t: np.ndarray
    states: np.ndarray
    truth_t: np.ndarray
    truth: np.ndarray
    command_t: np.ndarray
    commands: np.ndarray
    command_modes: list
    plans: list
    planner: list
    sim: list
    feedback: list
    missions: list
    world: dict
    counts: dict = field(default_factory=dict)
    raw_states: list = field(default_factory=list)
    rejected: dict = field(default_factory=dict)  # topic -> messages skipped (corrupt, or refused by their decoder)
    source: str = "rosbags"  # or the mcap fallback for a bag whose recorder was killed
    worlds: list = field(default_factory=list)  # every /uuv/sim/world document, in order (``world`` is the last)
    # the feedback's integral F_I (N, 4) [N] with which it answered the state at each of integral_t
    integral_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    integrals: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    # ``(t_s, plan_t0_s)``: from the state at t_s on, the feedback flew the plan that starts at plan_t0_s
    plan_takeovers: list = field(default_factory=list)

    @property
    def mission(self) -> dict:
        """The last leg's mission (``{}`` if the bag has none)."""
        return self.missions[-1] if self.missions else {}


def bag_names(names) -> dict[str, str]:
    """The bag's topic names -> the graph's (relative) ones: the namespace is the mission topic's
    (or, in a bag without one, the state topic's)."""
    names = set(names)
    namespace = topics.NAMESPACE
    for anchor in (topics.MISSION, topics.STATE):
        found = sorted(n for n in names if n.endswith("/" + anchor))
        if found:
            namespace = found[0][: -len("/" + anchor)] or "/"
            break
    return {topics.resolve(t, namespace): t for t in topics.TOPIC_TYPES if topics.resolve(t, namespace) in names}


def _bag_messages(path: Path):
    """``(topic name, msgtype, raw CDR, log time [ns])`` of every message, and where they came from.

    A closed bag is read with rosbags; one whose recorder was killed (no
    metadata.yaml) falls back to the chunks the ``mcap`` library recovers.
    """
    from rosbags.highlevel import AnyReader

    if path.is_dir() and not (path / "metadata.yaml").exists():
        if not any(path.glob("*.mcap")):
            raise ValueError(f"{path} holds neither metadata.yaml nor an .mcap file: not a bag")
        messages = list(read_mcap_messages(path))
        known = bag_names(topic for topic, _t, _d in messages)
        names = {name: topics.TOPIC_TYPES[topic] for name, topic in known.items()}
        return "mcap (recorder killed: no metadata.yaml)", [(t, names.get(t), d, log) for t, log, d in messages]
    with AnyReader([path], default_typestore=typestore()) as reader:
        return "rosbags", [(conn.topic, conn.msgtype, bytes(raw), t) for conn, t, raw in reader.messages()]


def bag_messages(path: str | Path):
    """:func:`_bag_messages` of the bag at ``path``, or one ``ValueError`` / ``FileNotFoundError``
    saying why it cannot be read (a zero-byte or truncated file, a folder without a bag)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no bag at {path}")
    # a FIFO or a device named like a bag file would block the reader for good: only regular files are read
    files = [path] if not path.is_dir() else [p for p in path.iterdir() if p.suffix in (".mcap", ".yaml")
                                               or p.name.endswith(".mcap.partial")]
    special = [p.name for p in files if p.exists() and not p.is_file()]
    if special:
        raise ValueError(f"bag {path} holds {', '.join(sorted(special))}, which is not a regular file: not read")
    try:
        return _bag_messages(path)
    except Exception as exc:  # noqa: BLE001 - rosbags and mcap raise their own kinds for a broken file
        raise ValueError(f"bag {path} cannot be read: {exc}") from None


def read_run(path: str | Path) -> Run:
    """Read a bag into a :class:`Run`; a message that cannot be used is skipped and counted.

    rosbags' messages have the fields of the ROS ones, so the one set of
    conversions (:mod:`uuv_msgs_py.convert`, validation included) reads them.
    A message that does not decode or that the conversion refuses (a NaN
    state, a malformed plan) goes to ``Run.rejected`` (per topic) instead of
    failing the whole bag. A bag without metadata.yaml (a killed recorder)
    is read from what the MCAP chunks hold (``Run.source`` says which).
    """
    from . import convert
    from .layout import N_STATE

    path = Path(path)
    store = typestore()
    out = {"state": [], "truth": [], "command": [], "integral": [], "plans": [], "planner": [], "sim": [],
           "feedback": []}
    diagnostics = {topics.PLANNER_STATUS: "planner", topics.SIM_STATUS: "sim", topics.FEEDBACK_STATUS: "feedback"}
    missions, worlds = [], []
    counts, rejected = {}, {}
    raw_states = []
    source, messages = bag_messages(path)
    names = bag_names(name for name, _type, _raw, _t in messages)
    for name, msgtype, raw, _t in messages:
        counts[name] = counts.get(name, 0) + 1
        topic = names.get(name)
        if topic is None or msgtype is None:
            continue
        try:
            msg = store.deserialize_cdr(raw, msgtype)
            if topic in (topics.STATE, topics.GROUND_TRUTH):
                key = "state" if topic == topics.STATE else "truth"
                out[key].append(convert.msg_to_state(msg))
                if key == "state":
                    raw_states.append(raw)
            elif topic == topics.COMMAND:
                out["command"].append(convert.msg_to_command(msg))
            elif topic == topics.FEEDBACK_INTEGRAL:
                out["integral"].append(convert.msg_to_integral(msg))
            elif topic == topics.PLAN:
                out["plans"].append(convert.msg_to_plan(msg))
            elif topic in diagnostics:
                t = convert.from_stamp(msg.header.stamp)
                out[diagnostics[topic]] += [(t, message, values)
                                            for _name, _level, message, values in convert.msg_to_diagnostics(msg)]
            elif topic == topics.MISSION:
                missions.append(convert.msg_to_json(msg, "mission"))
            elif topic == topics.WORLD:
                worlds.append(convert.msg_to_json(msg, "world"))
        except Exception:  # noqa: BLE001 - a bad message (corrupt CDR, refused by its decoder) is skipped, counted
            rejected[name] = rejected.get(name, 0) + 1

    def stack(rows, n):
        if not rows:
            return np.zeros(0), np.zeros((0, n))
        return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])

    st, sx = stack(out["state"], N_STATE)
    tt, tx = stack(out["truth"], N_STATE)
    ct, cu = stack(out["command"], 4)
    it, iv = stack(out["integral"], 4)
    # the mode of each command: the last change the feedback (or method node) announced at or before it
    changes = sorted((t, values.get("mode", "")) for t, message, values in out["feedback"]
                     if message == convert.MODE_MESSAGE)
    takeovers = sorted((float(values["t_s"]), float(values["plan_t0_s"])) for _t, message, values in out["feedback"]
                       if message == convert.PLAN_TAKEN_MESSAGE and "t_s" in values and "plan_t0_s" in values)
    return Run(st, sx, tt, tx, ct, cu, convert.modes_at(ct, changes), out["plans"], out["planner"], out["sim"],
               out["feedback"], missions, worlds[-1] if worlds else {}, counts, raw_states, rejected, source, worlds,
               it, iv, takeovers)


def read_custom_metadata(path: str | Path) -> dict[str, str]:
    """The ``custom_data`` of a closed bag's metadata.yaml (``uuv/mission``, ``uuv/world``: JSON)."""
    import yaml

    info = yaml.safe_load((Path(path) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return dict(info.get("custom_data") or {})


def recover(path: str | Path) -> int:
    """Close a bag whose recorder was killed: rewrite what its MCAP chunks hold as a closed bag in place.

    The recovered messages (everything up to the last flushed chunk) go into
    a new MCAP with metadata.yaml, written beside the bag and then swapped
    in; the original file is kept in the bag folder as ``<name>.mcap.partial``
    (rosbag2 readers skip it). A bag that is already closed is left as it is.
    Returns the number of messages recovered.
    """
    import json
    import os
    import shutil

    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    if (path / "metadata.yaml").exists():
        return 0
    messages = list(read_mcap_messages(path))
    names = bag_names(topic for topic, _t, _d in messages)
    staging_root = path.with_name(f".{path.name}.recovering")  # the new file gets the bag's own name
    if staging_root.exists():
        shutil.rmtree(staging_root)
    staging_root.mkdir()
    staging = staging_root / path.name
    writer = Writer(staging, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    store = typestore()
    connections = {}
    for name, topic in names.items():
        connections[name] = writer.add_connection(name, topics.TOPIC_TYPES[topic], typestore=store,
                                                  offered_qos_profiles=[_to_rosbags_qos(topics.qos_for(topic))])
    written = 0
    for name, t_ns, data in messages:
        if name in connections:
            writer.write(connections[name], t_ns, data)
            written += 1
            if names[name] in (topics.MISSION, topics.WORLD):
                try:
                    text = store.deserialize_cdr(data, "std_msgs/msg/String").data
                    json.loads(text)
                except Exception:  # noqa: BLE001 - a bad message is recovered, just not as metadata
                    continue
                writer.set_custom_data("uuv/mission" if names[name] == topics.MISSION else "uuv/world", text)
    writer.close()
    for original in sorted(path.glob("*.mcap")):
        os.replace(original, staging / (original.name + ".partial"))
    for leftover in path.iterdir():
        os.replace(leftover, staging / leftover.name)
    path.rmdir()
    os.replace(staging, path)
    staging_root.rmdir()
    return written


def read_mcap_messages(path: str | Path):
    """Yield ``(topic, log_time_ns, cdr_bytes)`` from the .mcap file of a bag, even one never closed.

    Walks the records with ``mcap``'s stream reader (chunks decompressed as
    met) and stops quietly at a truncated tail: everything before it is read.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    path = Path(path)
    files = [path] if path.suffix == ".mcap" else sorted(path.glob("*.mcap"))
    for f in files:
        channels: dict[int, str] = {}
        with open(f, "rb") as stream:
            try:
                for record in StreamReader(stream, skip_magic=False).records:
                    if isinstance(record, Channel):
                        channels[record.id] = record.topic
                    elif isinstance(record, Message):
                        yield channels.get(record.channel_id, "?"), record.log_time, record.data
            except (McapError, EOFError, ValueError):
                continue  # truncated tail of a killed recorder


class Player:
    """Republish a bag's messages on ``node`` with ``/clock``, ``rate`` x faster than recorded."""

    def __init__(self, node, path: str | Path, rate: float = 1.0):
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"rate must be a positive number, got {rate}")
        self.node = node
        self.rate = rate
        _source, messages = bag_messages(path)  # a closed bag, or one whose recorder was killed
        self.messages = sorted(((t, topic, msgtype, raw) for topic, msgtype, raw, t in messages if msgtype),
                               key=lambda m: m[0])
        self._pubs = {}
        for _t, topic, msgtype, _raw in self.messages:
            if topic not in self._pubs and topic != topics.CLOCK:
                self._pubs[topic] = topics.publisher(node, _msg_class(msgtype), topic)
        from rosgraph_msgs.msg import Clock

        self._clock_cls = Clock
        self._clock_pub = topics.publisher(node, Clock, topics.CLOCK)

    def play(self, stop: threading.Event | None = None) -> int:
        """Publish everything, pacing by wall clock; returns the number of messages sent."""
        from rclpy.serialization import deserialize_message

        from .convert import to_stamp

        if not self.messages:
            return 0
        t_first = self.messages[0][0]
        start = time.monotonic()
        sent = 0
        for t_ns, topic, msgtype, raw in self.messages:
            if stop is not None and stop.is_set():
                break
            due = (t_ns - t_first) * 1e-9 / self.rate
            delay = due - (time.monotonic() - start)
            if delay > 0:
                time.sleep(delay)
            self._clock_pub.publish(self._clock_cls(clock=to_stamp(t_ns * 1e-9)))
            if topic in self._pubs:
                self._pubs[topic].publish(deserialize_message(raw, _msg_class(msgtype)))
                sent += 1
        return sent
