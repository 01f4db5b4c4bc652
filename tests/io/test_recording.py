"""McapRecorder: write, then read back with a plain mcap reader (no emfall code)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from emfall.errors import RecordingError
from emfall.geometry import se2_transform
from emfall.io.recording import McapRecorder, jsonable
from emfall.types import HEIGHT_DTYPE, POINT_DTYPE, TRACK_DTYPE, RadarFrame, RobotState


def _frame(number: int, t: float, n_points: int = 3, n_tracks: int = 1) -> RadarFrame:
    p = np.zeros(n_points, dtype=POINT_DTYPE)
    p["x"] = np.linspace(-1.0, 1.0, n_points)
    p["y"] = 2.5
    p["z"] = 0.75
    p["doppler"] = -0.5
    p["snr"] = 18.0
    p["noise"] = np.nan
    p["track_id"] = 7
    tr = np.zeros(n_tracks, dtype=TRACK_DTYPE)
    tr["tid"] = 7
    tr["x"] = 0.1
    tr["y"] = 2.5
    tr["confidence"] = 0.9
    h = np.array([(7, 1.7, 0.1)] * n_tracks, dtype=HEIGHT_DTYPE)
    return RadarFrame(
        frame_number=number,
        timestamp_s=t,
        points=p,
        tracks=tr,
        heights=h,
        presence=1,
        frame_period_s=0.055,
        platform=0xA6843,
        version=0x03050004,
        tlv_types=(1020, 1010, 1012),
    )


class _JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def _read_all(path: Path) -> tuple[object, list[tuple[object, object, object, object]]]:
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), _JsonDecoderFactory()])
        summary = reader.get_summary()
        rows = list(reader.iter_decoded_messages())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return (summary, metadata), rows


def test_frames_odometry_json_and_metadata_read_back(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    with McapRecorder(out) as rec:
        rec.write_metadata("config", {"source": "sim", "seed": 3, "radar": {"fps": 18}})
        rec.write_frame(_frame(41, 10.0), raw=b"\x02\x01\x04\x03\x06\x05\x08\x07rest")
        rec.write_frame(_frame(42, 10.055, n_points=0, n_tracks=0))
        rec.write_odometry(RobotState(10.0, se2_transform(1.0, 2.0, 0.5), vx=0.3, wz=0.1))
        rec.write_json("/emfall/events", 10.05, {"score": np.float32(0.5), "h": float("nan")})
        rec.write_json("/truth/objects", 10.0, {"objects": [{"id": 1, "centre": np.ones(3)}]})
    (summary, metadata), rows = _read_all(out)

    topics = {
        ch.topic: (ch.message_encoding, summary.schemas[ch.schema_id])
        for ch in summary.channels.values()
    }
    assert topics["/radar/points"][0] == "cdr"
    assert topics["/radar/points"][1].name == "sensor_msgs/msg/PointCloud2"
    assert topics["/radar/points"][1].encoding == "ros2msg"
    assert topics["/robot/odom"][1].name == "nav_msgs/msg/Odometry"
    assert topics["/radar/raw"][1].name == "std_msgs/msg/UInt8MultiArray"
    for t in ("/radar/tracks", "/emfall/events", "/truth/objects"):
        assert topics[t][0] == "json"
        assert topics[t][1].encoding == "jsonschema"
        json.loads(topics[t][1].data)  # the schema itself is valid JSON
    assert topics["/emfall/events"][1].name == "emfall.EmfallEvents"
    assert summary.statistics.message_count == 8

    by_topic: dict[str, list] = {}
    for _schema, channel, message, decoded in rows:
        by_topic.setdefault(channel.topic, []).append((message, decoded))
    assert [m.log_time for m, _ in by_topic["/radar/points"]] == [10_000_000_000, 10_055_000_000]
    assert [m.sequence for m, _ in by_topic["/radar/points"]] == [41, 42]
    assert all(m.publish_time == m.log_time for m, _ in by_topic["/radar/points"])

    cloud = by_topic["/radar/points"][0][1]
    assert cloud.header.frame_id == "radar"
    assert cloud.header.stamp.sec == 10
    assert cloud.point_step == 26
    assert [f.name for f in cloud.fields] == list(POINT_DTYPE.names)
    pts = np.frombuffer(cloud.data, dtype=POINT_DTYPE)
    np.testing.assert_array_equal(pts["x"], np.linspace(-1.0, 1.0, 3).astype(np.float32))
    assert pts["track_id"].tolist() == [7, 7, 7]
    assert np.isnan(pts["noise"]).all()
    assert by_topic["/radar/points"][1][1].width == 0

    assert bytes(by_topic["/radar/raw"][0][1].data).startswith(b"\x02\x01\x04\x03")
    assert len(by_topic["/radar/raw"]) == 1  # the second frame had no raw bytes

    tracks = by_topic["/radar/tracks"][0][1]
    assert tracks["frame_number"] == 41
    assert tracks["tracks"][0]["tid"] == 7
    assert tracks["tracks"][0]["confidence"] == pytest.approx(0.9)
    assert tracks["heights"] == [
        {"tid": 7, "max_z": pytest.approx(1.7), "min_z": pytest.approx(0.1)}
    ]
    assert tracks["presence"] == 1
    assert tracks["tlv_types"] == [1020, 1010, 1012]
    assert by_topic["/radar/tracks"][1][1]["tracks"] == []

    odom = by_topic["/robot/odom"][0][1]
    assert odom.header.frame_id == "odom"
    assert odom.child_frame_id == "base_link"
    assert odom.pose.pose.position.x == 1.0
    assert odom.pose.pose.orientation.z == pytest.approx(np.sin(0.25))
    assert odom.twist.twist.linear.x == 0.3

    assert by_topic["/emfall/events"][0][1] == {"score": 0.5, "h": None}
    assert by_topic["/truth/objects"][0][1]["objects"][0]["centre"] == [1.0] * 3

    assert metadata["config"] == {"source": "sim", "seed": "3", "radar": '{"fps": 18}'}


def test_failure_mid_recording_leaves_readable_file(tmp_path: Path) -> None:
    out = tmp_path / "crash.mcap"

    def record_then_fail() -> None:
        with McapRecorder(out) as rec:
            for i in range(5):
                rec.write_frame(_frame(i, float(i)))
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        record_then_fail()
    (summary, _), rows = _read_all(out)
    assert summary.statistics.message_count == 10
    assert len(rows) == 10


def test_nothing_opened_in_init(tmp_path: Path) -> None:
    out = tmp_path / "lazy.mcap"
    rec = McapRecorder(out)
    assert not out.exists()
    assert not rec.is_open
    with pytest.raises(RecordingError, match="not open yet"):
        rec.write_frame(_frame(0, 0.0))
    rec.open()
    rec.close()
    rec.close()  # twice is fine
    with pytest.raises(RecordingError, match="is closed"):
        rec.write_json("/emfall/events", 0.0, {})
    assert out.stat().st_size > 0


def test_missing_folder_is_one_line_error_naming_the_path(tmp_path: Path) -> None:
    out = tmp_path / "no" / "such" / "dir.mcap"
    with pytest.raises(
        RecordingError, match=r"cannot create recording .*dir\.mcap: No such file"
    ) as info:
        McapRecorder(out).open()
    assert "\n" not in str(info.value)
    assert isinstance(info.value, OSError)


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores file permissions")
def test_permission_denied(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir(mode=0o500)
    with pytest.raises(RecordingError, match="Permission denied"):
        McapRecorder(folder / "x.mcap").open()


def test_disk_full_during_write(tmp_path: Path) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("/dev/full not available")

    def record() -> None:
        with McapRecorder("/dev/full", chunk_size=64) as rec:
            for i in range(100):
                rec.write_frame(_frame(i, float(i)))

    with pytest.raises(RecordingError, match=r"/dev/full: No space left"):
        record()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="compression must be one of"):
        McapRecorder("x.mcap", compression="gzip")
    with pytest.raises(ValueError, match="topic must start with '/'"):
        McapRecorder("x.mcap").write_json("events", 0.0, {})
    with pytest.raises(TypeError, match="cannot write object as JSON"):
        jsonable(object())
