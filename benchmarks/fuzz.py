"""Fuzz every input emfall reads; prints one JSON object with the figures of issue 15 §1.

Targets (each mutant built from a real-format input by ``tests/fuzz/mutators.py``: bit flips,
random bytes, insertions, deletions, truncations, length / count fields set to 0, huge or off
by one; streams interleave valid frames with garbage and are fed in chunks of 1 B-64 KiB):

- ``decode_frame``: mutated frames of the four layouts (SDK out-of-box, 3D People Tracking,
  xWR1443, legacy). Allowed: ``FrameDecodeError``.
- ``FrameStream``: mutated streams. Allowed: nothing. Also counted: intact frames in the
  streams and how many came out, the most bytes ever buffered.
- ``cfg``: mutated ``.cfg`` texts through ``parse_ti_cfg``. Allowed: ``RadarConfigError``.
- ``mcap``: mutated MCAP recordings through ``replay``'s reader. Allowed: ``FileFormatError``.
- ``dataset``: a mutated manifest or sequence archive of an EM-Fall-Home-sim dataset through
  ``emfall.sim.scenes.dataset.load`` and every sequence's frames. Allowed: ``DatasetError``.

Per target: ``<t>_inputs``, ``<t>_escaped`` (exceptions outside the allowed type) by type in
``<t>_escaped_types``, ``<t>_slowest_s`` (a hang shows here; ``hangs`` counts inputs over
``--hang-s``). ``peak_rss_mb`` is the process's peak resident memory. ``inputs_total`` sums
all targets.

Run: ``PYTHONPATH=src python benchmarks/fuzz.py [--seconds 600] [--seed 0]`` (about 60 %
of the time goes to the byte-level targets, which take most of the inputs). atheris:
``--atheris N`` adds N coverage-guided libFuzzer iterations over ``FrameStream`` +
``decode_frame`` (seeded with real-format frames) when atheris is installed
(``pip install -e '.[fuzz]'``; ``--seconds 0 --atheris N`` runs only those).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import resource
import shutil
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "fuzz"))
from mutators import DEMOS, chunks, mutate, mutate_text, pool, stream

from emfall.errors import (
    DatasetError,
    FileFormatError,
    FrameDecodeError,
    RadarConfigError,
)
from emfall.io.ti import FrameStream, decode_frame

MAX_FRAME_BYTES = 64 * 1024


class Tally:
    """Inputs, escapes by type and the slowest input of one target."""

    def __init__(self, hang_s: float) -> None:
        self.inputs = 0
        self.escaped: Counter[str] = Counter()
        self.slowest_s = 0.0
        self.hangs = 0
        self.hang_s = hang_s
        self.example: dict[str, str] = {}

    def run(self, fn: Callable[[], object], allowed: tuple[type[BaseException], ...]) -> None:
        self.inputs += 1
        t0 = time.perf_counter()
        try:
            fn()
        except allowed:
            pass
        except Exception as exc:  # counting what escapes is the point
            name = type(exc).__module__ + "." + type(exc).__name__
            self.escaped[name] += 1
            self.example.setdefault(name, str(exc)[:160])
        spent = time.perf_counter() - t0
        self.slowest_s = max(self.slowest_s, spent)
        self.hangs += spent > self.hang_s

    def figures(self, name: str) -> dict[str, Any]:
        return {
            f"{name}_inputs": self.inputs,
            f"{name}_escaped": sum(self.escaped.values()),
            f"{name}_escaped_types": dict(self.escaped),
            f"{name}_escaped_examples": self.example,
            f"{name}_slowest_s": round(self.slowest_s, 4),
        }


def fuzz_decode(
    rng: np.random.Generator, tally: Tally, deadline: float, pools: dict[str, list[bytes]]
) -> None:
    while time.perf_counter() < deadline:
        for _ in range(200):
            frames = pools[str(rng.choice(DEMOS))]
            data = mutate(rng, frames[int(rng.integers(0, len(frames)))])
            tally.run(lambda d=data: decode_frame(d), (FrameDecodeError,))


def fuzz_stream(
    rng: np.random.Generator,
    tally: Tally,
    deadline: float,
    counts: Counter[str],
    pools: dict[str, list[bytes]],
) -> None:
    while time.perf_counter() < deadline:
        demo = str(rng.choice(DEMOS))
        n = int(rng.integers(2, 40))
        data, valid, mutated = stream(rng, demo, n, frames=pools[demo])
        counts["stream_frames_mutated"] += mutated
        counts["stream_valid_frames"] += len(valid)
        pieces = list(chunks(rng, data))
        got: set[int] = set()

        def feed(pieces: list[bytes] = pieces, got: set[int] = got) -> None:
            fs = FrameStream(max_frame_bytes=MAX_FRAME_BYTES)
            for piece in pieces:
                got.update(f.frame_number for f in fs.feed(piece))
                counts["max_buffered_bytes"] = max(counts["max_buffered_bytes"], fs.buffered_bytes)
            got.update(f.frame_number for f in fs.flush())

        tally.run(feed, ())
        counts["stream_valid_frames_recovered"] += len(valid & got)


def fuzz_cfg(rng: np.random.Generator, tally: Tally, deadline: float) -> None:
    from emfall.io.ticfg import builtin_cfg_path, parse_ti_cfg

    texts = [builtin_cfg_path(n).read_text() for n in ("isk_wall", "isk_robot")]
    while time.perf_counter() < deadline:
        text = mutate_text(rng, texts[int(rng.integers(0, 2))])
        tally.run(lambda t=text: parse_ti_cfg(t, source="fuzz.cfg"), (RadarConfigError,))


def fuzz_mcap(rng: np.random.Generator, tally: Tally, deadline: float, work: Path) -> None:
    from emfall.io.recording import McapRecorder
    from emfall.io.replay import open_source
    from emfall.types import POINT_DTYPE, RadarFrame

    good = work / "good.mcap"
    with McapRecorder(good, chunk_size=700) as rec:
        for i in range(25):
            pts = np.zeros(int(rng.integers(0, 8)), POINT_DTYPE)
            rec.write_frame(RadarFrame(i, 0.05 * i, points=pts, presence=1))
    original = good.read_bytes()
    bad = work / "bad.mcap"
    while time.perf_counter() < deadline:
        bad.write_bytes(mutate(rng, original))
        tally.run(lambda: sum(1 for _ in open_source(bad)), (FileFormatError,))


def fuzz_dataset(rng: np.random.Generator, tally: Tally, deadline: float, work: Path) -> None:
    from emfall.sim.scenes.dataset import load
    from emfall.sim.scenes.generate import make_dataset

    made = work / "made"
    make_dataset(made, seed=0, per_class=1, workers=1)
    deadline = max(deadline, time.perf_counter() + 30.0)  # making it took part of the budget
    root = work / "ds"

    def load_all() -> int:
        n = 0
        for seq in load(root):
            n += sum(1 for _ in seq.radar_frames()) + len(seq.drop)
        return n

    while time.perf_counter() < deadline:
        shutil.rmtree(root, ignore_errors=True)
        shutil.copytree(made, root)
        if rng.random() < 0.5:
            path = root / "manifest.json"
            if rng.random() < 0.5:
                path.write_bytes(mutate(rng, path.read_bytes()))
            else:
                manifest = json.loads(path.read_text())
                entry = manifest["sequences"][int(rng.integers(0, len(manifest["sequences"])))]
                entry[str(rng.choice(sorted(entry)))] = [None, -1, 10**30, "x", [], {}][
                    int(rng.integers(0, 6))
                ]
                path.write_text(json.dumps(manifest))
        else:
            files = sorted((root / "sequences").glob("*.npz"))
            path = files[int(rng.integers(0, len(files)))]
            path.write_bytes(mutate(rng, path.read_bytes()))
        tally.run(load_all, (DatasetError,))


def _atheris_target(data: bytes) -> None:
    """One coverage-guided input: through ``FrameStream`` (whole and in two pieces) and
    ``decode_frame``; any exception but ``FrameDecodeError`` from the decoder is a crash."""
    for cut in (len(data), len(data) // 2):
        fs = FrameStream()
        fs.feed(data[:cut])
        fs.feed(data[cut:])
        fs.flush()
    with contextlib.suppress(FrameDecodeError):
        decode_frame(data)


def atheris_child(iterations: int, seed: int) -> None:
    """Run libFuzzer (atheris) in this process; it exits when done or on a crash."""
    import atheris  # type: ignore[import-not-found]

    corpus = Path(tempfile.mkdtemp())
    rng = np.random.default_rng(seed)
    for demo in DEMOS:  # real-format seeds for the corpus
        for k, frame in enumerate(pool(rng, demo, 5)):
            (corpus / f"{demo}{k}").write_bytes(frame)
    atheris.instrument_all()  # emfall.io.ti is imported already: instrument what is loaded
    atheris.Setup(
        ["fuzz", f"-runs={iterations}", f"-seed={seed + 1}", "-max_len=4096", str(corpus)],
        _atheris_target,
    )
    atheris.Fuzz()


def fuzz_atheris(iterations: int, seed: int) -> dict[str, Any]:
    """Coverage-guided runs in a child process (libFuzzer ends its process)."""
    import subprocess

    try:
        import atheris  # type: ignore[import-not-found]  # noqa: F401
    except ImportError as exc:
        return {"atheris": f"not available: {exc}"}
    t0 = time.perf_counter()
    child = subprocess.run(
        [sys.executable, __file__, "--atheris-child", str(iterations), "--seed", str(seed)],
        capture_output=True,
        text=True,
        check=False,
    )
    lines = [ln for ln in child.stderr.splitlines() if ln.startswith(("Done", "==", "#"))]
    return {
        "atheris_runs": iterations,
        "atheris_exit_code": child.returncode,  # 0: no crash
        "atheris_seconds": round(time.perf_counter() - t0, 1),
        "atheris_last_lines": lines[-2:],
    }


def run(seconds: float, seed: int, hang_s: float) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    share = {"decode_frame": 0.45, "framestream": 0.35, "cfg": 0.1, "mcap": 0.05, "dataset": 0.05}
    tallies = {name: Tally(hang_s) for name in share}
    counts: Counter[str] = Counter()
    t_start = time.perf_counter()
    pools = {demo: pool(rng, demo, 300) for demo in DEMOS}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, part in share.items():
            deadline = time.perf_counter() + seconds * part
            tally = tallies[name]
            if name == "decode_frame":
                fuzz_decode(rng, tally, deadline, pools)
            elif name == "framestream":
                fuzz_stream(rng, tally, deadline, counts, pools)
            elif name == "cfg":
                fuzz_cfg(rng, tally, deadline)
            elif name == "mcap":
                fuzz_mcap(rng, tally, deadline, work)
            else:
                fuzz_dataset(rng, tally, deadline, work)
    out: dict[str, Any] = {"seconds": round(time.perf_counter() - t_start, 1), "seed": seed}
    for name, tally in tallies.items():
        out.update(tally.figures(name))
    stream_inputs = counts["stream_frames_mutated"]
    out.update(
        {
            "framestream_frames_mutated": stream_inputs,
            "framestream_valid_frames": counts["stream_valid_frames"],
            "framestream_valid_frames_recovered": counts["stream_valid_frames_recovered"],
            "max_buffered_bytes": counts["max_buffered_bytes"],
            "max_frame_bytes": MAX_FRAME_BYTES,
            # mutated inputs: frames for the byte targets, files / texts for the others
            "inputs_total": tallies["decode_frame"].inputs
            + stream_inputs
            + sum(tallies[n].inputs for n in ("cfg", "mcap", "dataset")),
            "hangs": sum(t.hangs for t in tallies.values()),
            "hang_threshold_s": hang_s,
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        }
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="total time budget")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--hang-s", type=float, default=5.0, help="an input slower is a hang")
    parser.add_argument("--atheris", type=int, default=0, help="atheris iterations (0: skip)")
    parser.add_argument("--atheris-child", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.atheris_child:
        atheris_child(args.atheris_child, args.seed)
        return
    result = run(args.seconds, args.seed, args.hang_s) if args.seconds > 0 else {}
    if args.atheris:
        result.update(fuzz_atheris(args.atheris, args.seed))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
