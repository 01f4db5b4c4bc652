"""Bounded fuzzing of every input emfall reads (issue 15 §1); the long campaign with the
figures is ``benchmarks/fuzz.py``.

- ``FrameStream``: valid frames interleaved with garbage and mutated frames (bit flips,
  insertions, deletions, truncations, length and count fields 0 / huge / off by one), fed in
  random chunks of 1 B to 64 KiB: nothing escapes ``feed`` / ``flush``, memory stays bounded,
  every intact frame comes out.
- ``decode_frame``: only ``FrameDecodeError``.
- the ``.cfg`` parser: only ``RadarConfigError``, one line.
- the MCAP reader path of ``replay``: only ``FileFormatError``, one line naming the file.
- the dataset loader: only ``DatasetError``, one line.
"""

from __future__ import annotations

import gc
import json
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mutators import DEMOS, chunks, mutate, mutate_text, stream, valid_frame

from emfall.errors import DatasetError, FileFormatError, FrameDecodeError, RadarConfigError
from emfall.io.recording import McapRecorder
from emfall.io.replay import open_source
from emfall.io.ti import FrameStream, decode_frame
from emfall.io.ticfg import builtin_cfg_path, parse_ti_cfg
from emfall.types import POINT_DTYPE, RadarFrame

bounded = settings(
    max_examples=30,
    deadline=None,
    derandomize=True,  # the same examples every run: CI stays deterministic
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
MAX_FRAME_BYTES = 16 * 1024


@bounded
@given(seed=st.integers(0, 2**32 - 1), demo=st.sampled_from(DEMOS))
def test_framestream_survives_hostile_streams_in_any_chunking(seed: int, demo: str) -> None:
    rng = np.random.default_rng(seed)
    data, valid, _ = stream(rng, demo, int(rng.integers(5, 60)))
    fs = FrameStream(max_frame_bytes=MAX_FRAME_BYTES)
    got: list[int] = []
    for piece in chunks(rng, data):
        got += [f.frame_number for f in fs.feed(piece)]  # any exception fails the test
        assert fs.buffered_bytes <= MAX_FRAME_BYTES
    got += [f.frame_number for f in fs.flush()]
    assert valid <= set(got)


@pytest.mark.parametrize("demo", DEMOS)
def test_unmutated_frames_round_trip(demo: str) -> None:
    # the fuzz inputs start from frames the stream reads back whole, one by one, with no loss
    rng = np.random.default_rng(3)
    data = b"".join(valid_frame(rng, k, demo) for k in range(5))
    fs = FrameStream()
    frames = fs.feed(data) + fs.flush()
    assert [f.frame_number for f in frames] == list(range(5))
    assert fs.frames_bad == fs.bytes_dropped == 0


@bounded
@given(seed=st.integers(0, 2**32 - 1), demo=st.sampled_from(DEMOS))
def test_decode_frame_raises_only_frame_decode_error(seed: int, demo: str) -> None:
    rng = np.random.default_rng(seed)
    messages = []
    for _ in range(20):
        try:
            decode_frame(mutate(rng, valid_frame(rng, int(rng.integers(0, 1 << 32)), demo)))
        except FrameDecodeError as exc:  # anything else escapes and fails the test
            messages.append(str(exc))
    assert all("\n" not in m for m in messages)


@bounded
@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(["isk_wall", "isk_robot"]))
def test_cfg_parser_raises_only_radar_config_error(seed: int, name: str) -> None:
    rng = np.random.default_rng(seed)
    text = builtin_cfg_path(name).read_text()
    messages = []
    for _ in range(10):
        try:
            parse_ti_cfg(mutate_text(rng, text), source="fuzz.cfg")
        except RadarConfigError as exc:
            messages.append(str(exc))
    assert all("\n" not in m for m in messages)


@pytest.fixture(scope="module")
def small_mcap(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("mcap") / "good.mcap"
    rng = np.random.default_rng(0)
    with McapRecorder(path, chunk_size=700) as rec:
        for i in range(25):
            pts = np.zeros(int(rng.integers(0, 8)), POINT_DTYPE)
            pts["y"] = 2.0
            rec.write_frame(RadarFrame(i, 0.05 * i, points=pts, presence=1))
    return path.read_bytes()


@bounded
@given(seed=st.integers(0, 2**32 - 1))
def test_mcap_replay_raises_only_file_format_error(
    seed: int, small_mcap: bytes, tmp_path: Path
) -> None:
    rng = np.random.default_rng(seed)
    bad = tmp_path / f"bad{seed}.mcap"
    bad.write_bytes(mutate(rng, small_mcap))
    messages = []
    try:
        for frame in open_source(bad):
            assert frame.points.dtype == POINT_DTYPE
    except FileFormatError as exc:
        messages.append(str(exc))
    assert all("\n" not in m for m in messages)
    assert all(str(bad) in m for m in messages)


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from emfall.sim.scenes.generate import make_dataset

    root = tmp_path_factory.mktemp("ds") / "ds"
    make_dataset(root, seed=0, per_class=1, workers=1)
    return root


def _load_everything(root: Path) -> int:
    from emfall.sim.scenes.dataset import load

    frames = 0
    for seq in load(root):
        frames += sum(1 for _ in seq.radar_frames())
        frames += len(seq.drop)
    return frames


@bounded
@given(seed=st.integers(0, 2**32 - 1), target=st.sampled_from(["manifest", "sequence"]))
def test_dataset_loader_raises_only_dataset_error(
    seed: int, target: str, small_dataset: Path, tmp_path: Path
) -> None:
    rng = np.random.default_rng(seed)
    root = Path(tempfile.mkdtemp(dir=tmp_path)) / "ds"  # hypothesis may replay a seed
    shutil.copytree(small_dataset, root)
    if target == "manifest":
        path = root / "manifest.json"
        if rng.random() < 0.5:
            path.write_bytes(mutate(rng, path.read_bytes()))
        else:  # valid JSON, hostile values
            manifest = json.loads(path.read_text())
            entry = manifest["sequences"][int(rng.integers(0, len(manifest["sequences"])))]
            key = str(rng.choice(sorted(entry)))
            entry[key] = [None, -1, 10**30, "x", [], {}][int(rng.integers(0, 6))]
            path.write_text(json.dumps(manifest))
    else:
        files = sorted((root / "sequences").glob("*.npz"))
        path = files[int(rng.integers(0, len(files)))]
        path.write_bytes(mutate(rng, path.read_bytes()))
    messages = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResourceWarning)  # a damaged archive is closed too
        try:
            _load_everything(root)
        except DatasetError as exc:
            messages.append(str(exc))
        gc.collect()
    assert all("\n" not in m for m in messages)
