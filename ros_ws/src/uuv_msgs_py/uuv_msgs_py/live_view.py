"""The live view: the graph's topics served to Foxglove over its WebSocket protocol (foxglove-sdk).

The recorder already receives every topic as raw CDR; with a port
(``uuv_recorder -p foxglove_port:=8765``, ``mission.py --foxglove``) it
forwards the same bytes to a Foxglove WebSocket server, one channel per
topic with its ``ros2msg`` schema (generated from the typestore, as in the
bag). So watching costs the running graph no subscription of its own.
Open Foxglove, connect to ``ws://localhost:8765`` and import the layout
``uuv_bringup/config/foxglove_layout.json``.

The server speaks the ``foxglove.sdk.v1`` subprotocol only (foxglove-sdk's);
clients that offer only the older ``foxglove.websocket.v1`` fail the handshake.
It advertises ``clientPublish`` for one channel: a client's ``PointStamped`` or
``PoseStamped`` on the goal topic (Foxglove's "publish point" and "publish
pose") becomes a goal (:class:`ClientGoals`), which the recorder publishes on
the graph's goal topic, where the mission node validates it like any other.
Every other channel a client advertises is refused.
"""
from __future__ import annotations

import json
import math
from typing import Callable

from foxglove.websocket import ServerListener

from .convert import SECTION_FRAME, section_to_world

#: what a client may publish on the goal channel
GOAL_SCHEMAS = ("geometry_msgs/msg/PointStamped", "geometry_msgs/msg/PoseStamped")
CLIENT_ENCODINGS = ("cdr", "json")
#: a client message longer than this is refused unread [bytes]
MAX_CLIENT_MESSAGE_BYTES = 4096
# Foxglove's publish tools click on the z = 0 plane of the 3D panel's display frame; in SECTION_FRAME
# (world turned +90 degrees about x: its y is world's z) that plane is the planar model's x-z plane


def decode_client_goal(schema_name: str, encoding: str, data: bytes) -> tuple[str, tuple[float, float, float]]:
    """``(frame_id, (x, y, z))`` of a client's point or pose; a ``ValueError`` saying why not."""
    if len(data) > MAX_CLIENT_MESSAGE_BYTES:
        raise ValueError(f"{len(data)} bytes, more than {MAX_CLIENT_MESSAGE_BYTES}")
    try:
        if encoding == "cdr":
            from .bag import typestore

            msg = typestore().deserialize_cdr(bytes(data), schema_name)
            frame = msg.header.frame_id
            p = msg.point if schema_name.endswith("PointStamped") else msg.pose.position
            point = (p.x, p.y, p.z)
        else:
            doc = json.loads(bytes(data).decode("utf-8"))
            frame = doc.get("header", {}).get("frame_id", "")
            p = doc["point"] if schema_name.endswith("PointStamped") else doc["pose"]["position"]
            point = (p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0))
        point = tuple(float(v) for v in point)
    except Exception as exc:  # noqa: BLE001  (any payload: a decoded goal or this one error)
        raise ValueError(f"not a {schema_name} in {encoding}: {type(exc).__name__}: {exc}") from None
    if not isinstance(frame, str) or not all(math.isfinite(v) for v in point):
        raise ValueError(f"frame {frame!r}, point {point}: expected a frame name and a finite point")
    return frame, point


class ClientGoals(ServerListener):
    """The server's listener: accepts the goal channel only, and hands each decoded goal to
    ``on_goal(frame_id, (x, y, z))`` in ``world`` (a point in :data:`SECTION_FRAME` is turned into
    it); everything refused goes to ``log`` with the reason."""

    def __init__(self, goal_topic: str, on_goal: Callable[[str, tuple], None], log: Callable[[str], None]):
        self.goal_topic, self._on_goal, self._log = goal_topic, on_goal, log
        self._channels: dict[tuple[int, int], tuple[str, str]] = {}

    def on_client_advertise(self, client, channel) -> None:
        if channel.topic != self.goal_topic or channel.schema_name not in GOAL_SCHEMAS \
                or channel.encoding not in CLIENT_ENCODINGS:
            self._log(f"live view: refused a client channel {channel.topic!r} ({channel.schema_name}, "
                      f"{channel.encoding}): clients may publish only {' or '.join(GOAL_SCHEMAS)} on "
                      f"{self.goal_topic} in {' or '.join(CLIENT_ENCODINGS)}")
            return
        self._channels[(client.id, channel.id)] = (channel.schema_name, channel.encoding)

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        spec = self._channels.get((client.id, client_channel_id))
        if spec is None:
            return
        try:
            frame, point = decode_client_goal(*spec, data)
        except ValueError as exc:
            self._log(f"live view: refused a client goal: {exc}")
            return
        if frame == SECTION_FRAME:
            frame, point = "world", section_to_world(point)
        self._on_goal(frame, point)


class LiveView:
    """A Foxglove WebSocket server on ``host:port`` with a channel per topic of ``topic_types``;
    with ``goals`` (a :class:`ClientGoals`) it also takes clients' goals."""

    def __init__(self, topic_types: dict[str, str], port: int, host: str = "127.0.0.1", name: str = "uuv",
                 goals: ClientGoals | None = None):
        import foxglove
        from foxglove.websocket import Capability

        from .bag import typestore

        store = typestore()
        self._context = foxglove.Context()
        self._channels = {}
        for topic, msgtype in topic_types.items():
            definition, _digest = store.generate_msgdef(msgtype)
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=definition.encode())
            self._channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                                     context=self._context)
        extra = {} if goals is None else {"capabilities": [Capability.ClientPublish], "server_listener": goals,
                                          "supported_encodings": list(CLIENT_ENCODINGS)}
        self.server = foxglove.start_server(name=name, host=host, port=port, context=self._context, **extra)

    @property
    def port(self) -> int:
        return int(self.server.port)

    def forward(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        """Send one message (its serialized CDR, as received) to every client subscribed to ``topic``."""
        channel = self._channels.get(topic)
        if channel is not None:
            channel.log(cdr, log_time=max(int(log_time_ns), 0))

    def close(self) -> None:
        self.server.stop()
        for channel in self._channels.values():
            channel.close()
