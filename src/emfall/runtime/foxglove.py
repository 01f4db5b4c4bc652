"""Foxglove live view of ``emfall run`` (``foxglove-sdk`` WebSocket server).

Open Foxglove, *Open connection* → ``ws://127.0.0.1:8766`` (``--foxglove-port 8766``) and
add a 3D panel. Channels (Foxglove schemas):

=====================  =================================  ==================================
``/emfall/points``     ``foxglove.PointCloud``            the radar's points in ``base_link``
                                                          (x y z, intensity = SNR dB,
                                                          velocity = radial Doppler)
``/emfall/tracks``     ``foxglove.SceneUpdate``           one sphere + label per track in
                                                          ``world`` (green human, grey other,
                                                          red after a fall alert)
``/tf``                ``foxglove.FrameTransforms``       ``world`` → ``base_link`` (the
                                                          robot's odometry; identity for a
                                                          fixed radar)
``/emfall/events``     ``foxglove.Log``                   fall / long-lie events and alerts
=====================  =================================  ==================================

The Foxglove WebSocket protocol has no authentication, so the server only binds a loopback
address; reach it from elsewhere through an SSH tunnel (``ssh -L 8766:127.0.0.1:8766``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from emfall.config import EmfallConfig
from emfall.errors import ConfigError
from emfall.geometry import points_to_robot, rotation_to_quaternion
from emfall.runtime.sources import SourceItem
from emfall.runtime.web import is_loopback
from emfall.types import StepResult

__all__ = ["FoxgloveView"]


class FoxgloveView:
    """A runtime observer streaming to a Foxglove WebSocket server on ``host:port``.

    Raises
    ------
    ConfigError
        A non-loopback ``host`` (the protocol has no authentication), or the port is taken.
    """

    def __init__(self, config: EmfallConfig, *, host: str = "127.0.0.1", port: int = 8766) -> None:
        if not is_loopback(host):
            raise ConfigError(
                f"foxglove server on {host}: the Foxglove WebSocket protocol has no "
                "authentication; bind 127.0.0.1 and use an SSH tunnel"
            )
        import foxglove
        from foxglove import channels

        from emfall.perception.stage import mount_of

        self._mount = mount_of(config)
        self._ctx = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name="emfall", host=host, port=port, context=self._ctx
            )
        except Exception as exc:  # the SDK raises its own error types for a taken port
            raise ConfigError(f"foxglove server cannot listen on {host}:{port}: {exc}") from None
        self.port = int(self._server.port)
        self.host = host
        self._points = channels.PointCloudChannel("/emfall/points", context=self._ctx)
        self._tracks = channels.SceneUpdateChannel("/emfall/tracks", context=self._ctx)
        self._tf = channels.FrameTransformsChannel("/tf", context=self._ctx)
        self._log = channels.LogChannel("/emfall/events", context=self._ctx)
        self._alerted: set[int] = set()
        self._epoch = time.time() - time.monotonic()
        #: Frames streamed.
        self.frames = 0

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _ts(self, t_s: float) -> Any:
        from foxglove.messages import Timestamp

        sec = int(np.floor(t_s))
        return Timestamp(sec, round((t_s - sec) * 1e9) % 1_000_000_000)

    def on_step(self, item: SourceItem, result: StepResult) -> None:
        from foxglove.messages import (
            Color,
            FrameTransform,
            FrameTransforms,
            PackedElementField,
            PackedElementFieldNumericType,
            PointCloud,
            Pose,
            Quaternion,
            SceneEntity,
            SceneUpdate,
            SpherePrimitive,
            TextPrimitive,
            Vector3,
        )

        frame = item.frame
        ts = self._ts(float(frame.timestamp_s))
        pts = points_to_robot(frame.points, self._mount)
        packed = np.empty(pts.shape[0], dtype=[(n, "<f4") for n in ("x", "y", "z", "i", "v")])
        packed["x"], packed["y"], packed["z"] = pts["x"], pts["y"], pts["z"]
        packed["i"], packed["v"] = pts["snr"], pts["doppler"]
        f32 = PackedElementFieldNumericType.Float32
        fields = [
            PackedElementField(name=n, offset=4 * k, type=f32)
            for k, n in enumerate(("x", "y", "z", "intensity", "velocity"))
        ]
        self._points.log(
            PointCloud(
                timestamp=ts,
                frame_id="base_link",
                point_stride=20,
                fields=fields,
                data=packed.tobytes(),
            )
        )
        T = np.eye(4) if item.robot_state is None else np.asarray(item.robot_state.T_WR)
        q = rotation_to_quaternion(T[:3, :3])
        self._tf.log(
            FrameTransforms(
                transforms=[
                    FrameTransform(
                        timestamp=ts,
                        parent_frame_id="world",
                        child_frame_id="base_link",
                        translation=Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                        rotation=Quaternion(
                            x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0])
                        ),
                    )
                ]
            )
        )
        for ev in result.events:
            self._alerted.add(int(ev.track_id))
        entities = []
        for tr in result.tracks:
            s = np.nan_to_num(np.asarray(tr.state, dtype=np.float64))
            if int(tr.track_id) in self._alerted:
                color = Color(r=0.9, g=0.1, b=0.1, a=0.9)
            elif tr.is_human:
                color = Color(r=0.1, g=0.8, b=0.2, a=0.8)
            else:
                color = Color(r=0.6, g=0.6, b=0.6, a=0.6)
            pose = Pose(
                position=Vector3(x=float(s[0]), y=float(s[1]), z=float(s[2])),
                orientation=Quaternion(w=1.0),
            )
            label = Pose(
                position=Vector3(x=float(s[0]), y=float(s[1]), z=float(s[2]) + 0.6),
                orientation=Quaternion(w=1.0),
            )
            entities.append(
                SceneEntity(
                    timestamp=ts,
                    frame_id="world",
                    id=f"track-{tr.track_id}",
                    spheres=[
                        SpherePrimitive(pose=pose, size=Vector3(x=0.5, y=0.5, z=0.5), color=color)
                    ],
                    texts=[
                        TextPrimitive(
                            pose=label,
                            billboard=True,
                            font_size=14.0,
                            scale_invariant=True,
                            color=color,
                            text=f"{tr.track_id} {tr.status}",
                        )
                    ],
                )
            )
        self._tracks.log(SceneUpdate(entities=entities))
        for ev in result.events:
            self._message(float(frame.timestamp_s), f"{ev.kind} of track {ev.track_id}", True)
        self.frames += 1

    def _message(self, t_s: float, text: str, warn: bool) -> None:
        from foxglove.messages import Log, LogLevel

        level = LogLevel.Warning if warn else LogLevel.Info
        self._log.log(Log(timestamp=self._ts(t_s), level=level, message=text, name="emfall"))

    def on_alert(self, payload: dict[str, Any]) -> None:
        self._message(
            float(payload.get("t_source_s", 0.0)),
            f"ALERT {payload.get('kind')}: {payload.get('message')}",
            True,
        )

    def close(self) -> None:
        self._server.stop()
