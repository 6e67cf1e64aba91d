"""The mission on the wire: ``/uuv/mission``, a latched ``std_msgs/String`` holding
the JSON of :meth:`uuv_sim.mission.Mission.to_dict`.

Every node that builds from the mission subscribes through :func:`subscribe`:
a message that is not a valid mission is logged with its reason and
ignored, so the node keeps the mission it has (or, before the first, waits).
"""
from __future__ import annotations

from collections.abc import Callable

from std_msgs.msg import String
from uuv_msgs_py import convert, topics

from .mission import Mission, mission_from_dict


def mission_to_msg(mission: Mission) -> String:
    return convert.json_msg(mission.to_dict())


def msg_to_mission(msg: String) -> Mission:
    """The mission in ``msg``; a :class:`uuv_msgs_py.convert.MessageError` says why it is not one."""
    data = convert.msg_to_json(msg, "mission")
    try:
        return mission_from_dict(data)
    except ValueError as exc:
        raise convert.MessageError(f"mission: {exc}") from None


def subscribe(node, on_mission: Callable[[Mission], None], callback_group=None):
    """Call ``on_mission(mission)`` for each valid mission on the topic; log and skip the others."""
    def callback(msg: String) -> None:
        try:
            mission = msg_to_mission(msg)
        except convert.MessageError as exc:
            node.get_logger().error(f"ignored a mission message: {exc}")
            return
        on_mission(mission)

    return topics.subscription(node, String, topics.MISSION, callback, callback_group)
