"""EM-Fall-Home-sim: make → load round trip, determinism, MCAP copies, stats and errors."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from emfall.config import EmfallConfig
from emfall.errors import DatasetError
from emfall.io.replay import open_source
from emfall.io.replay_mcap import mcap_topic_counts, read_truth
from emfall.sim.scenes.dataset import DATASET_FORMAT, OBJECT_DTYPE, SimDataset, load
from emfall.sim.scenes.dataset_stats import dataset_stats, format_stats
from emfall.sim.scenes.generate import make_dataset, sequence_specs
from emfall.sim.scenes.scenarios import SCENARIO_TYPES
from emfall.sim.scenes.scene import SceneSimulator
from emfall.sim.scenes.sequences import EVENT_WINDOW_S, build_sequence
from emfall.sim.scenes.truth import FALL_PHASES, LABEL_DTYPE
from emfall.types import POINT_DTYPE

ENTRY_FIELDS = {
    "seq_id",
    "file",
    "label",
    "activity",
    "scenario_type",
    "scene",
    "subject_id",
    "room_id",
    "n_frames",
    "frame_period_s",
    "event_window_s",
    "seed",
    "robot_motion",
}


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Seed 0, one fall and one non-fall per scenario type, with MCAP copies."""
    root = tmp_path_factory.mktemp("ds") / "seed0"
    result = make_dataset(root, seed=0, per_class=1, workers=1, formats=("npz", "mcap"))
    assert result.num_sequences == 6
    return root


@pytest.fixture(scope="module")
def data(made: Path) -> SimDataset:
    return load(made)


def test_manifest_describes_six_sequences(made: Path, data: SimDataset) -> None:
    manifest = json.loads((made / "manifest.json").read_text())
    assert manifest["format"] == DATASET_FORMAT
    assert manifest["generator"]["seed"] == 0
    assert manifest["generator"]["per_class"] == 1
    assert manifest["generator"]["formats"] == ["npz", "mcap"]
    assert manifest["vocab"]["fall_phase"] == list(FALL_PHASES)
    assert (made / "DATASET.md").read_text().startswith("# EM-Fall-Home-sim")
    assert len(data) == 6
    pairs = sorted((s.scenario_type, s.label) for s in data.sequences)
    assert pairs == sorted((t, lab) for t in SCENARIO_TYPES for lab in ("fall", "non_fall"))
    assert len({s.seq_id for s in data.sequences}) == 6
    assert sorted(data.select(label="fall")) == [
        i for i, s in enumerate(data.sequences) if s.is_fall
    ]
    for entry in manifest["sequences"]:
        assert set(entry) >= ENTRY_FIELDS
        assert (made / entry["file"]).is_file()
        t0, t1 = entry["event_window_s"]
        assert t1 - t0 == pytest.approx(EVENT_WINDOW_S, abs=1e-3)
        assert t0 >= 0.0
        assert t1 <= entry["n_frames"] * entry["frame_period_s"]
        assert re.fullmatch(r"P\d\d", entry["subject_id"])
        assert re.fullmatch(rf"{entry['scene']}-r\d", entry["room_id"])
        if entry["label"] == "fall":
            assert entry["fall"]["kind"] == entry["activity"]
    # Every activity code in every file is in the manifest's vocabulary.
    for seq in data:
        assert set(seq.arrays["activity_vocab"]) <= set(data.activity_vocab)


def test_arrays_have_the_documented_shapes_and_dtypes(data: SimDataset) -> None:
    for seq in data:
        a = seq.arrays
        n = seq.info.n_frames
        assert len(seq) == n
        assert a["points"].dtype == POINT_DTYPE
        assert a["labels"].dtype == LABEL_DTYPE
        assert a["objects"].dtype == OBJECT_DTYPE
        assert a["labels"].shape == a["points"].shape
        off = a["frame_offsets"]
        assert off.shape == (n + 1,)
        assert off[0] == 0
        assert off[-1] == a["points"].shape[0]
        assert np.all(np.diff(off) >= 0)
        assert np.all(np.diff(off) <= 750)
        for key in ("T_WR", "T_WR_odom", "T_WS"):
            assert a[key].shape == (n, 4, 4)
            assert np.allclose(a[key][:, 3], [0.0, 0.0, 0.0, 1.0])
        assert a["twist"].shape == (n, 3)
        for key in ("timestamp_s", "frame_number", "camera_visible", "fall_phase", "drop"):
            assert a[key].shape == (n,)
        assert np.allclose(np.diff(a["timestamp_s"]), seq.info.frame_period_s)
        assert np.array_equal(a["frame_number"], np.arange(n))
        # One row per frame and object; the main subject (id 0) in every frame.
        main = a["objects"][a["objects"]["object_id"] == 0]
        assert np.array_equal(main["frame"], np.arange(n))
        assert not a["points"].flags.writeable


def test_drop_labels_only_in_falls_and_inside_the_window(data: SimDataset) -> None:
    drop_code = FALL_PHASES.index("drop")
    for seq in data:
        drop = seq.drop
        assert np.array_equal(drop, seq.arrays["fall_phase"] == drop_code)
        if seq.info.is_fall:
            assert drop.sum() >= 3
            t0, t1 = seq.info.event_window_s
            assert np.all((seq.timestamp_s[drop] >= t0) & (seq.timestamp_s[drop] <= t1))
        else:
            assert not drop.any()
            assert not np.isin(seq.arrays["fall_phase"], [drop_code]).any()
        visible = seq.arrays["camera_visible"]
        assert np.all(visible == (seq.info.scenario_type != "low_visibility"))


def test_radar_frames_and_truth_rebuild(data: SimDataset) -> None:
    seq = data[0]
    frames = list(seq.radar_frames())
    assert len(frames) == len(seq)
    off = seq.arrays["frame_offsets"]
    for i, f in enumerate(frames):
        assert f.frame_number == i
        assert f.frame_period_s == seq.info.frame_period_s
        assert f.points.tobytes() == seq.arrays["points"][off[i] : off[i + 1]].tobytes()
    sims = list(seq.sim_frames())
    assert len(sims) == len(seq)
    phases = [s.truth.objects[0].fall_phase for s in sims]
    assert [FALL_PHASES.index(p) for p in phases] == seq.arrays["fall_phase"].tolist()
    assert all(s.labels.shape == s.frame.points.shape for s in sims)
    odom = list(seq.robot_states())
    assert np.array_equal(odom[-1].T_WR, seq.arrays["T_WR_odom"][-1])


def test_a_sequence_file_equals_a_fresh_simulation_of_its_spec(data: SimDataset) -> None:
    """Rebuild one sequence from its spec: the archive holds exactly what was simulated."""
    spec = next(s for s in sequence_specs(0, 1) if s.label == "fall")
    seq = data[data.select(seq_id=spec.seq_id)[0]]
    scene, meta = build_sequence(spec, EmfallConfig())
    run = SceneSimulator(scene, seed=spec.seed).run()
    assert list(meta["event_window_s"]) == list(seq.info.event_window_s)
    rebuilt = list(seq.sim_frames())
    assert len(rebuilt) == len(run.frames)
    for got, want in zip(rebuilt, run.frames, strict=True):
        assert got.frame.points.tobytes() == want.frame.points.tobytes()
        assert np.array_equal(got.labels, want.labels)
        g, w = got.truth.objects[0], want.truth.objects[0]
        assert (g.activity, g.fall_phase) == (w.activity, w.fall_phase)
        assert g.centre == pytest.approx(w.centre, abs=1e-5)  # stored as float32
        assert g.top_z == pytest.approx(w.top_z, abs=1e-5)
        assert np.asarray(got.truth.robot.T_WR) == pytest.approx(np.asarray(want.truth.robot.T_WR))


def _all_arrays(root: Path) -> dict[str, dict[str, bytes]]:
    out = {}
    for path in sorted((root / "sequences").glob("*.npz")):
        with np.load(path) as npz:
            out[path.name] = {k: npz[k].tobytes() for k in npz.files}
    return out


def test_same_seed_same_files_and_another_seed_differs(made: Path, tmp_path: Path) -> None:
    again = tmp_path / "again"
    make_dataset(again, seed=0, per_class=1, workers=1)  # npz only: same arrays
    first, second = _all_arrays(made), _all_arrays(again)
    assert first.keys() == second.keys()
    assert first == second
    m_first = json.loads((made / "manifest.json").read_text())
    m_again = json.loads((again / "manifest.json").read_text())
    assert m_first["sequences"] == m_again["sequences"]
    assert m_first["vocab"] == m_again["vocab"]
    other = tmp_path / "other"
    make_dataset(other, seed=1, per_class=1, workers=1)
    third = _all_arrays(other)
    common = first.keys() & third.keys()
    assert len(common) == 6  # per_class=1 names the same six sequences for any seed
    assert all(first[k] != third[k] for k in common)
    m0 = json.loads((made / "manifest.json").read_text())["sequences"]
    m1 = json.loads((other / "manifest.json").read_text())["sequences"]
    assert [e["seed"] for e in m0] != [e["seed"] for e in m1]


def test_mcap_copies_replay_the_same_frames(made: Path, data: SimDataset) -> None:
    files = sorted((made / "mcap").glob("*.mcap"))
    assert [f.stem for f in files] == sorted(s.seq_id for s in data.sequences)
    for i in (0, 3):
        seq = data[i]
        path = made / "mcap" / f"{seq.info.seq_id}.mcap"
        frames = list(open_source(path))
        assert len(frames) == len(seq)
        assert [f.num_points for f in frames] == np.diff(seq.arrays["frame_offsets"]).tolist()
        got = np.concatenate([f.points for f in frames])
        assert np.allclose(got["x"], seq.arrays["points"]["x"])
        assert np.allclose(got["doppler"], seq.arrays["points"]["doppler"])
        counts = mcap_topic_counts(path)
        assert counts["/truth/objects"] == counts["/robot/odom"] == len(seq)
        phases = [v["objects"][0]["fall_phase"] for _, v in read_truth(path)]
        assert phases == [FALL_PHASES[p] for p in seq.arrays["fall_phase"]]


def test_stats_count_classes_scenarios_subjects_and_rooms(made: Path, data: SimDataset) -> None:
    stats = dataset_stats(made)
    assert stats["sequences"] == 6
    assert stats["frames"] == sum(s.n_frames for s in data.sequences)
    assert stats["by_scenario_and_class"] == {t: {"fall": 1, "non_fall": 1} for t in SCENARIO_TYPES}
    assert sum(stats["by_activity"].values()) == 6
    assert all(k.split(":")[0] in ("fall", "non_fall") for k in stats["by_activity"])
    assert stats["subjects"] == sorted({s.subject_id for s in data.sequences})
    assert stats["rooms"] == sorted({s.room_id for s in data.sequences})
    assert sum(stats["by_scene"].values()) == 6
    assert sum(stats["robot_motion"].values()) == 6
    assert sum(stats["fall_outcomes"].values()) == 3
    text = format_stats(stats)
    assert "6 sequences" in text
    assert re.search(r"^occlusion\s+1\s+1$", text, flags=re.M)


# ------------------------------------------------------------------------------- errors


def test_load_errors_name_the_problem(made: Path, tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"dataset directory .*nowhere not found"):
        load(tmp_path / "nowhere")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DatasetError, match=r"manifest.json not found; expected a directory"):
        load(empty)
    bad_json = tmp_path / "bad_json"
    bad_json.mkdir()
    (bad_json / "manifest.json").write_text("{not json")
    with pytest.raises(DatasetError, match=r"manifest.json is not valid JSON"):
        load(bad_json)
    other = tmp_path / "other_format"
    other.mkdir()
    (other / "manifest.json").write_text(json.dumps({"format": "something/9", "sequences": []}))
    with pytest.raises(
        DatasetError, match=r"has format 'something/9'; expected 'emfall-home-sim/1'"
    ):
        load(other)


def test_missing_or_broken_sequence_files(made: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    copy.mkdir()
    manifest = json.loads((made / "manifest.json").read_text())
    (copy / "manifest.json").write_text(json.dumps(manifest))
    data = load(copy)  # the manifest alone loads; sequences load lazily
    with pytest.raises(
        DatasetError, match=r"sequence file .*\.npz listed in the manifest is missing"
    ):
        data[0]
    (copy / "sequences").mkdir()
    first = manifest["sequences"][0]
    (copy / first["file"]).write_bytes(b"not an archive")
    with pytest.raises(DatasetError, match=r"is not a NumPy archive"):
        data[0]
    np.savez(copy / first["file"], points=np.zeros(0, POINT_DTYPE))
    with pytest.raises(DatasetError, match=r"lacks arrays labels, frame_offsets"):
        data[0]
    longer = next(e for e in manifest["sequences"] if e["n_frames"] != first["n_frames"])
    shutil.copy(made / longer["file"], copy / first["file"])
    with pytest.raises(
        DatasetError,
        match=rf"holds {longer['n_frames']} frames; the manifest says {first['n_frames']}",
    ):
        data[0]
    del manifest["sequences"][0]["room_id"]
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatasetError, match=r"manifest entry .* lacks 'room_id'"):
        load(copy)


def test_make_refuses_a_foreign_directory_and_deletes_nothing(tmp_path: Path) -> None:
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "holiday.jpg").write_bytes(b"\xff\xd8")
    with pytest.raises(DatasetError, match=r"exists and is not an EM-Fall-Home-sim dataset"):
        make_dataset(foreign, seed=0, per_class=1, workers=1)
    assert [p.name for p in foreign.iterdir()] == ["holiday.jpg"]


def test_every_sequence_records_its_radar_setup_from_the_default_mix(
    made: Path, data: SimDataset
) -> None:
    manifest = json.loads((made / "manifest.json").read_text())
    assert manifest["generator"]["setup_mix"]["profiles"] == ["3dpt", "minor_motion"]
    for entry, seq in zip(manifest["sequences"], data, strict=True):
        setup = entry["setup"]
        assert setup["platform"] in ("robot", "fixed")
        lo, hi = (0.8, 1.3) if setup["platform"] == "robot" else (1.4, 2.2)
        assert lo <= setup["height_m"] <= hi
        assert 0.0 <= setup["tilt_deg"] <= 15.0
        assert setup["profile"] in ("3dpt", "minor_motion")
        assert setup["module"] in ("isk", "aop")
        assert setup["frame_period_s"] == entry["frame_period_s"] in (0.055, 0.1)
        if setup["profile"] == "minor_motion":
            assert setup["frame_period_s"] == 0.1
        if setup["platform"] == "fixed":
            assert entry["robot_motion"] == "parked"
        # The frames are spaced by the set-up's period; the sensor sits at its height.
        assert np.diff(seq.timestamp_s) == pytest.approx(setup["frame_period_s"])
        assert seq.arrays["T_WS"][0, 2, 3] == pytest.approx(setup["height_m"], abs=0.05)


def test_dataset_options_land_in_the_manifest(tmp_path: Path) -> None:
    from emfall.sim.scenes.setups import SetupMix

    mix = SetupMix(
        platforms=("fixed",),
        fixed_height_m=(2.0, 2.0),
        tilt_deg=(12.0, 12.0),
        frame_periods_s=(0.1,),
        profiles=("minor_motion",),
        modules=("aop",),
    )
    root = tmp_path / "mix"
    make_dataset(root, seed=3, per_class=1, workers=1, setups=mix)
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["generator"]["setup_mix"]["fixed_height_m"] == [2.0, 2.0]
    setups = [e["setup"] for e in manifest["sequences"]]
    assert (
        setups
        == [
            {
                "platform": "fixed",
                "height_m": 2.0,
                "tilt_deg": 12.0,
                "frame_period_s": 0.1,
                "profile": "minor_motion",
                "module": "aop",
            }
        ]
        * 6
    )
    assert manifest["generator"]["setup_mix"]["modules"] == ["aop"]
    # No mix: every sequence has the config's radar.
    plain = tmp_path / "plain"
    make_dataset(plain, seed=3, per_class=1, workers=1, setups=None)
    entries = json.loads((plain / "manifest.json").read_text())["sequences"]
    mount = EmfallConfig().radar.mount
    for e in entries:
        assert e["setup"]["height_m"] == mount.height_m
        assert e["setup"]["tilt_deg"] == mount.elevation_tilt_deg
        assert e["setup"]["profile"] == "3dpt"
        assert e["setup"]["module"] == "isk"
        assert e["frame_period_s"] == EmfallConfig().radar.frame_period_s


def test_fall_styles_include_controlled_and_against_furniture() -> None:
    specs = [s for s in sequence_specs(0, 30) if s.label == "fall"]
    styles = [s.fall_style for s in specs]
    assert 0.1 <= styles.count("controlled") / len(styles) <= 0.35
    assert styles.count("against_furniture") >= 5
    against = next(s for s in specs if s.fall_style == "against_furniture")
    _scene, meta = build_sequence(against, EmfallConfig())
    assert meta["fall"]["style"] == "against_furniture"
    assert "ends_against" in meta or "substituted" in meta
    slow = next(s for s in specs if s.fall_style == "controlled")
    _scene, meta = build_sequence(slow, EmfallConfig())
    assert 1.5 <= meta["fall"]["t_impact_s"] - meta["fall"]["t_drop_start_s"] <= 2.0


def test_radar_module_sets_the_elevation_search() -> None:
    from emfall.errors import ConfigError
    from emfall.sim.scenes.setups import SetupMix, with_module

    radar = EmfallConfig().sim.radar
    assert with_module(radar, "isk") == radar
    aop = with_module(radar, "aop")
    assert aop.elevation_fov_deg > radar.elevation_fov_deg
    assert aop.elevation_noise_deg < radar.elevation_noise_deg
    with pytest.raises(ConfigError, match="radar module"):
        with_module(radar, "ods")
    with pytest.raises(ConfigError, match="modules"):
        SetupMix(modules=("ods",))
    draws = [SetupMix().draw(np.random.default_rng(i)).module for i in range(60)]
    assert 15 <= draws.count("aop") <= 45
