"""Recorded datasets: labels, the NPZ and CSV layouts, TI captures and MCAP recordings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from emfall.errors import DatasetError, FileFormatError
from emfall.eval.recorded import load_recorded, parse_label
from emfall.eval.recorded_formats import read_csv_frames, read_npz_frames, write_csv, write_npz
from emfall.types import POINT_DTYPE, RadarFrame, RobotState


def frames(n: int = 5, t0: float = 100.0, period: float = 0.1) -> list[RadarFrame]:
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        k = 0 if i == 2 else i + 1  # frame 2 has no points
        p = np.zeros(k, dtype=POINT_DTYPE)
        for name in ("x", "y", "z", "doppler", "snr"):
            p[name] = rng.normal(size=k).astype(np.float32)
        p["noise"] = np.nan
        p["track_id"] = np.arange(k)
        out.append(RadarFrame(frame_number=10 + i, timestamp_s=t0 + period * i, points=p))
    return out


def same_frames(a: list[RadarFrame], b: list[RadarFrame]) -> None:
    assert [f.frame_number for f in a] == [f.frame_number for f in b]
    assert [f.timestamp_s for f in a] == pytest.approx([f.timestamp_s for f in b])
    for fa, fb in zip(a, b, strict=True):
        for name in ("x", "y", "z", "doppler", "snr", "track_id"):
            np.testing.assert_allclose(fa.points[name], fb.points[name], rtol=1e-6, atol=1e-6)


def label(path: Path, **entry: object) -> None:
    path.with_name(path.name + ".label.json").write_text(json.dumps(entry))


def test_npz_round_trip_with_poses(tmp_path: Path) -> None:
    fs = frames()
    poses = np.repeat(np.eye(4)[None], 5, axis=0)
    poses[:, 0, 3] = np.arange(5)
    write_npz(tmp_path / "a.npz", fs, poses)
    back, T = read_npz_frames(tmp_path / "a.npz")
    same_frames(fs, back)
    assert T is not None
    np.testing.assert_array_equal(T, poses)


def test_npz_with_plain_columns(tmp_path: Path) -> None:
    np.savez(
        tmp_path / "c.npz",
        timestamp_s=np.array([0.0, 0.05]),
        frame_offsets=np.array([0, 2, 3]),
        x=np.array([1.0, 2.0, 3.0]),
        y=np.zeros(3),
        z=np.ones(3),
        doppler=np.zeros(3),
        snr=np.full(3, 10.0),
    )
    back, T = read_npz_frames(tmp_path / "c.npz")
    assert T is None
    assert [f.num_points for f in back] == [2, 1]
    assert [f.frame_number for f in back] == [0, 1]
    assert back[1].points["x"].tolist() == [3.0]
    assert np.isnan(back[0].points["noise"]).all()
    assert (back[0].points["track_id"] == -1).all()


def test_npz_errors_name_what_is_wrong(tmp_path: Path) -> None:
    np.savez(tmp_path / "bad.npz", timestamp_s=np.zeros(2))
    with pytest.raises(FileFormatError, match="lacks arrays frame_offsets"):
        read_npz_frames(tmp_path / "bad.npz")
    np.savez(
        tmp_path / "off.npz", timestamp_s=np.zeros(2), frame_offsets=np.array([0, 3, 1]),
        x=np.zeros(1), y=np.zeros(1), z=np.zeros(1), doppler=np.zeros(1), snr=np.zeros(1),
    )  # fmt: skip
    with pytest.raises(FileFormatError, match="frame_offsets must rise"):
        read_npz_frames(tmp_path / "off.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(FileFormatError, match="not a NumPy archive"):
        read_npz_frames(tmp_path / "junk.npz")


def test_csv_round_trip_keeps_empty_frames(tmp_path: Path) -> None:
    fs = frames()
    write_csv(tmp_path / "a.csv", fs)
    back = read_csv_frames(tmp_path / "a.csv")
    same_frames(fs, back)
    assert back[2].num_points == 0


def test_csv_minimal_columns_and_errors(tmp_path: Path) -> None:
    p = tmp_path / "m.csv"
    p.write_text("frame,timestamp_s,x,y,z,doppler,snr\n1,0.0,1,2,3,0.5,12\n1,0.0,1,2,1,0.5,12\n")
    (f,) = read_csv_frames(p)
    assert f.points["z"].tolist() == [3.0, 1.0]
    assert np.isnan(f.points["noise"]).all()
    p.write_text("frame,time,x\n")
    with pytest.raises(FileFormatError, match="line 1: header must be"):
        read_csv_frames(p)
    p.write_text("frame,timestamp_s,x,y,z,doppler,snr\n1,0.0,1,2,abc,0.5,12\n")
    with pytest.raises(FileFormatError, match="line 2: z must be a number; got 'abc'"):
        read_csv_frames(p)
    p.write_text("frame,timestamp_s,x,y,z,doppler,snr\n1,0.0,1,2,3,0.5,12\n1,0.1,1,2,3,0.5,12\n")
    with pytest.raises(FileFormatError, match="line 3: frame 1 has two times"):
        read_csv_frames(p)
    p.write_text("frame,timestamp_s,x,y,z,doppler,snr\n1,1.0,1,2,3,0.5,12\n2,0.5,1,2,3,0.5,1\n")
    with pytest.raises(FileFormatError, match="timestamp_s decreases at frame index 1"):
        read_csv_frames(p)


def test_labels() -> None:
    lab = parse_label({"label": "fall", "fall_time_s": 2, "window_s": [1, 4]}, "x")
    assert lab.is_fall
    assert lab.activity == "fall"
    assert lab.window_s == (1.0, 4.0)
    with pytest.raises(DatasetError, match="x: label must be one of fall, non_fall; got 'yes'"):
        parse_label({"label": "yes"}, "x")
    with pytest.raises(DatasetError, match="fall_time_s must be a finite number"):
        parse_label({"label": "fall", "fall_time_s": "soon"}, "x")
    with pytest.raises(DatasetError, match="window_s must end after it starts"):
        parse_label({"label": "fall", "window_s": [3, 1]}, "x")


def test_dataset_from_sidecars_and_labels_csv(tmp_path: Path) -> None:
    write_npz(tmp_path / "fall1.npz", frames(40, t0=50.0))
    label(tmp_path / "fall1.npz", label="fall", activity="forward", fall_time_s=2.0,
          scenario_type="normal", subject_id="P1", room_id="kitchen")  # fmt: skip
    write_csv(tmp_path / "walk1.csv", frames(10))
    (tmp_path / "labels.csv").write_text(
        "file,label,activity,scenario_type,window_start_s,window_end_s\n"
        "walk1.csv,non_fall,walk,normal,0.2,0.6\n"
    )
    ds = load_recorded(tmp_path)
    assert len(ds) == 2
    assert [s.seq_id for s in ds.sequences] == ["fall1", "walk1"]
    assert ds.select(label="fall") == [0]
    fall = ds[0]
    assert len(fall) == 40
    assert fall.info.is_fall
    assert fall.info.subject_id == "P1"
    # times are on the recording's clock; label times count from its first frame
    assert fall.info.meta["fall"]["t_impact_s"] == pytest.approx(52.0)
    assert fall.info.event_window_s == pytest.approx((50.5, 53.5))
    assert fall.drop.sum() == 6  # frames at 51.5 .. 52.0 s
    states = list(fall.robot_states())
    assert len(states) == 40
    assert isinstance(states[0], RobotState)
    np.testing.assert_array_equal(states[0].T_WR, np.eye(4))
    walk = ds[1]
    assert walk.info.event_window_s == pytest.approx((100.2, 100.6))
    assert not walk.drop.any()
    same_frames(list(walk.radar_frames()), frames(10))


def test_whole_recording_is_the_window_without_fall_time(tmp_path: Path) -> None:
    write_npz(tmp_path / "sit.npz", frames(10, t0=5.0))
    label(tmp_path / "sit.npz", label="non_fall", activity="sit")
    seq = load_recorded(tmp_path)[0]
    assert seq.info.event_window_s == pytest.approx((5.0, 6.0))
    assert seq.info.frame_period_s == pytest.approx(0.1)


def test_dataset_errors(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="not found"):
        load_recorded(tmp_path / "nope")
    with pytest.raises(DatasetError, match="holds no recordings"):
        load_recorded(tmp_path)
    write_npz(tmp_path / "a.npz", frames())
    with pytest.raises(DatasetError, match=r"a\.npz has no label: add a\.npz\.label\.json"):
        load_recorded(tmp_path)
    (tmp_path / "a.npz.label.json").write_text("{broken")
    with pytest.raises(DatasetError, match="not readable JSON"):
        load_recorded(tmp_path)
    (tmp_path / "labels.csv").write_text("file,label\nb.npz,fall\n")
    with pytest.raises(DatasetError, match=r"lists b\.npz, which is not in"):
        load_recorded(tmp_path)
    (tmp_path / "labels.csv").write_text("file,label\na.npz,fall\n")
    (tmp_path / "b.bin").write_bytes(b"\x00" * 100)
    label(tmp_path / "b.bin", label="non_fall")
    ds = load_recorded(tmp_path)
    with pytest.raises(DatasetError, match=r"recording .*b\.bin: "):
        ds[1]


def test_ti_capture_with_a_label(tmp_path: Path) -> None:
    from emfall.io.ti import encode_frame

    fs = frames(6)
    (tmp_path / "cap.bin").write_bytes(b"".join(encode_frame(f, demo="3dpt") for f in fs))
    label(tmp_path / "cap.bin", label="fall", fall_time_s=0.3, frame_period_s=0.1)
    seq = load_recorded(tmp_path)[0]
    assert len(seq) == 6
    assert [f.num_points for f in seq.radar_frames()] == [f.num_points for f in fs]
    assert np.diff(seq.timestamp_s) == pytest.approx(np.full(5, 0.1))


def test_unlabelled_3dpt_capture_period_comes_from_the_config(tmp_path: Path) -> None:
    """A 3D People Tracking capture records no time and its label gives no period:
    ``emfall evaluate`` / ``train`` must time it with the config's ``radar.frame_period_s``
    (a 100 ms capture read at the replay's fixed 55 ms puts its fall 45 % too early)."""
    from emfall.config import EmfallConfig, load_config_dict
    from emfall.eval.data import load_dataset, load_sequence_tracks
    from emfall.io.ti import encode_frame

    fs = frames(6)
    (tmp_path / "cap.bin").write_bytes(b"".join(encode_frame(f, demo="3dpt") for f in fs))
    label(tmp_path / "cap.bin", label="non_fall")
    seq = load_dataset(tmp_path, default_period_s=0.1)[0]
    assert np.diff(seq.timestamp_s) == pytest.approx(np.full(5, 0.1))
    cfg = load_config_dict({"radar": {"frame_period_s": 0.1}})
    (tracks,) = load_sequence_tracks(tmp_path, cfg)
    assert np.diff(tracks.t) == pytest.approx(np.full(5, 0.1))
    (tracks,) = load_sequence_tracks(tmp_path, EmfallConfig())
    assert np.diff(tracks.t) == pytest.approx(np.full(5, EmfallConfig().radar.frame_period_s))


def test_mcap_recording_with_odometry(tmp_path: Path) -> None:
    from emfall.io.recording import McapRecorder

    fs = frames(4)
    with McapRecorder(tmp_path / "run.mcap") as rec:
        for i, f in enumerate(fs):
            T = np.eye(4)
            T[0, 3] = float(i)
            rec.write_odometry(RobotState(f.timestamp_s - 0.01, T, vx=0.5))
            rec.write_frame(f)
    label(tmp_path / "run.mcap", label="non_fall", activity="walk")
    seq = load_recorded(tmp_path)[0]
    assert [f.num_points for f in seq.radar_frames()] == [f.num_points for f in fs]
    xs = [s.T_WR[0, 3] for s in seq.robot_states()]
    assert xs == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert [s.timestamp_s for s in seq.robot_states()] == pytest.approx(seq.timestamp_s)
