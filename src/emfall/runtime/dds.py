"""ROS 2 topics of ``emfall run`` over DDS (the ``cyclonedds`` binding, no rclpy).

Published per frame, with the type names ROS 2 uses on the wire (``pkg::msg::dds_::Type_``)
so a ROS 2 system on Cyclone DDS (``RMW_IMPLEMENTATION=rmw_cyclonedds_cpp``, same domain)
sees them:

==================  ================================  ===========================================
``/emfall/points``  ``sensor_msgs/msg/PointCloud2``   the radar's points, frame ``radar`` (REP-103
                                                      axes; fields as ``/radar/points``)
``/emfall/tracks``  ``radar_msgs/msg/RadarTracks``    perception's tracks, frame ``world``
                                                      (uuid = track id in its first 4 bytes,
                                                      classification 1 = human, 0 = other)
``/emfall/events``  ``std_msgs/msg/String``           fall / long-lie events as JSON
``/emfall/alerts``  ``std_msgs/msg/String``           alert payloads (``emfall.alert/1``) as JSON
==================  ================================  ===========================================

``/odom`` in and ``/cmd_vel`` out are :class:`emfall.control.ros2_dds.Ros2DdsRobot`
(``--robot dds``). QoS: ROS 2's default (reliable, keep last 10, volatile). The network is
set through ``CYCLONEDDS_URI`` (the tests use loopback only, multicast off).
"""

# No ``from __future__ import annotations``: the binding reads the annotations at class
# creation to build the IDL types.

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, sequence, uint8, uint16, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.topic import Topic

from emfall.config import EmfallConfig
from emfall.control.ros2_dds import Header, Point, Time, Vector3, _ros_qos, dds_topic
from emfall.io.ros2_msgs import pointcloud2_message
from emfall.runtime.sources import SourceItem
from emfall.types import StepResult

__all__ = [
    "TOPICS",
    "DdsPublisher",
    "PointCloud2",
    "PointField",
    "RadarTrack",
    "RadarTracks",
    "String",
]

TOPICS = ("/emfall/points", "/emfall/tracks", "/emfall/events", "/emfall/alerts")


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str = ""
    offset: uint32 = 0
    datatype: uint8 = 0
    count: uint32 = 1


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header = field(default_factory=Header)
    height: uint32 = 1
    width: uint32 = 0
    fields: sequence[PointField] = field(default_factory=list)  # type: ignore[type-arg, assignment]
    is_bigendian: bool = False
    point_step: uint32 = 0
    row_step: uint32 = 0
    data: sequence[uint8] = field(default_factory=list)  # type: ignore[type-arg, assignment]
    is_dense: bool = True


@dataclass
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: array[uint8, 16] = field(  # type: ignore[type-arg, valid-type, assignment]
        default_factory=lambda: [0] * 16
    )


@dataclass
class RadarTrack(IdlStruct, typename="radar_msgs::msg::dds_::RadarTrack_"):
    uuid: UUID = field(default_factory=UUID)
    position: Point = field(default_factory=Point)
    velocity: Vector3 = field(default_factory=Vector3)
    acceleration: Vector3 = field(default_factory=Vector3)
    size: Vector3 = field(default_factory=Vector3)
    classification: uint16 = 0
    position_covariance: array[float32, 6] = field(  # type: ignore[type-arg, valid-type, assignment]
        default_factory=lambda: [0.0] * 6
    )
    velocity_covariance: array[float32, 6] = field(  # type: ignore[type-arg, valid-type, assignment]
        default_factory=lambda: [0.0] * 6
    )
    acceleration_covariance: array[float32, 6] = field(  # type: ignore[type-arg, valid-type, assignment]
        default_factory=lambda: [0.0] * 6
    )
    size_covariance: array[float32, 6] = field(  # type: ignore[type-arg, valid-type, assignment]
        default_factory=lambda: [0.0] * 6
    )


@dataclass
class RadarTracks(IdlStruct, typename="radar_msgs::msg::dds_::RadarTracks_"):
    header: Header = field(default_factory=Header)
    tracks: sequence[RadarTrack] = field(default_factory=list)  # type: ignore[type-arg, assignment]


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


def _stamp(t_s: float) -> Time:
    sec = int(np.floor(t_s))
    return Time(sec=sec, nanosec=round((t_s - sec) * 1e9) % 1_000_000_000)


def _upper_triangle(cov: Any) -> list[float]:
    """ROS's 6-value covariance (xx, xy, xz, yy, yz, zz) of a 3x3 block; non-finite → 0."""
    c = np.nan_to_num(np.asarray(cov, dtype=np.float64)[:3, :3])
    return [
        float(c[0, 0]),
        float(c[0, 1]),
        float(c[0, 2]),
        float(c[1, 1]),
        float(c[1, 2]),
        float(c[2, 2]),
    ]


class DdsPublisher:
    """Publishes the four ``/emfall/*`` topics (a runtime observer)."""

    def __init__(self, config: EmfallConfig, *, domain_id: int = 0) -> None:
        self.config = config
        dp = DomainParticipant(domain_id)
        qos = _ros_qos()

        def writer(name: str, tp: Any) -> DataWriter[Any]:
            return DataWriter(dp, Topic(dp, dds_topic(name), tp), qos=qos)

        self._points = writer("/emfall/points", PointCloud2)
        self._tracks = writer("/emfall/tracks", RadarTracks)
        self._events = writer("/emfall/events", String)
        self._alerts = writer("/emfall/alerts", String)
        self._participant: DomainParticipant | None = dp
        #: Messages written per topic.
        self.written = dict.fromkeys(TOPICS, 0)

    def on_step(self, item: SourceItem, result: StepResult) -> None:
        if self._participant is None:
            return
        frame = item.frame
        t = float(frame.timestamp_s)
        cloud = pointcloud2_message(frame.points, timestamp_s=t)
        self._points.write(
            PointCloud2(
                header=Header(stamp=_stamp(t), frame_id="radar"),
                height=1,
                width=cloud["width"],
                fields=[PointField(**f) for f in cloud["fields"]],  # type: ignore[arg-type]
                is_bigendian=False,
                point_step=cloud["point_step"],
                row_step=cloud["row_step"],
                data=list(cloud["data"]),  # type: ignore[arg-type]
                is_dense=cloud["is_dense"],
            )
        )
        tracks = []
        for tr in result.tracks:
            s = np.nan_to_num(np.asarray(tr.state, dtype=np.float64))
            uid = [0] * 16
            uid[:4] = list(int(tr.track_id).to_bytes(4, "little", signed=False))
            tracks.append(
                RadarTrack(
                    uuid=UUID(uuid=uid),  # type: ignore[arg-type]
                    position=Point(x=float(s[0]), y=float(s[1]), z=float(s[2])),
                    velocity=Vector3(x=float(s[3]), y=float(s[4]), z=float(s[5])),
                    classification=1 if tr.is_human else 0,
                    position_covariance=_upper_triangle(tr.covariance),  # type: ignore[arg-type]
                    velocity_covariance=_upper_triangle(  # type: ignore[arg-type]
                        np.asarray(tr.covariance)[3:, 3:]
                    ),
                )
            )
        self._tracks.write(
            RadarTracks(header=Header(stamp=_stamp(t), frame_id="world"), tracks=tracks)  # type: ignore[arg-type]
        )
        self.written["/emfall/points"] += 1
        self.written["/emfall/tracks"] += 1
        for ev in result.events:
            msg = {
                "type": ev.kind,
                "track_id": ev.track_id,
                "t_drop_s": ev.t_drop_s,
                "t_confirmed_s": ev.t_confirmed_s,
                "score": ev.score,
            }
            self._events.write(String(data=json.dumps(msg, allow_nan=True)))
            self.written["/emfall/events"] += 1

    def on_alert(self, payload: dict[str, Any]) -> None:
        if self._participant is None:
            return
        self._alerts.write(String(data=json.dumps(payload, sort_keys=True)))
        self.written["/emfall/alerts"] += 1

    def close(self) -> None:
        self._participant = None  # the binding deletes the entities with their objects
