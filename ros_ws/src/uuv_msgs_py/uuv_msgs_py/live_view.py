"""The live view: the graph's topics served to Foxglove over its WebSocket protocol (foxglove-sdk).

The recorder already receives every topic as raw CDR; with a port
(``uuv_recorder -p foxglove_port:=8765``, ``mission.py --foxglove``) it
forwards the same bytes to a Foxglove WebSocket server, one channel per
topic with its ``ros2msg`` schema (generated from the Jazzy typestore, as in
the bag). So watching costs the running graph no subscription of its own.
Open Foxglove, connect to ``ws://localhost:8765`` and import the layout
``uuv_bringup/config/foxglove_layout.json``.
"""
from __future__ import annotations


class LiveView:
    """A Foxglove WebSocket server on ``host:port`` with a channel per topic of ``topic_types``."""

    def __init__(self, topic_types: dict[str, str], port: int, host: str = "127.0.0.1", name: str = "uuv"):
        import foxglove

        from .bag import typestore

        store = typestore()
        self._context = foxglove.Context()
        self._channels = {}
        for topic, msgtype in topic_types.items():
            definition, _digest = store.generate_msgdef(msgtype)
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=definition.encode())
            self._channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                                     context=self._context)
        self.server = foxglove.start_server(name=name, host=host, port=port, context=self._context)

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
