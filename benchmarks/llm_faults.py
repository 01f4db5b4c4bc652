"""An LLM decision backend that hangs, answers garbage or says "no fall": step latency, alert.

One simulated scene (family ``--family``, fixed radar, one scripted fall) is simulated once
and its frames are run through the real ``Pipeline`` five times: the rule policy, and the
``llm`` policy with a backend that never answers (blocks until the run ends), one that
answers garbage, one that says nobody fell, and one that raises. For each: ``Pipeline.step``
wall time p50 / p99 / max over all frames and over the frames from the first fall event on,
the alerts raised (kind, policy), and whether each fall's rule alert came out in the very
step that produced the fall event. JSON on stdout.

    python benchmarks/llm_faults.py [--family S1] [--seed 3]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import threading
import time
from typing import Any

import numpy as np

from emfall.config import EmfallConfig, config_to_dict, load_config_dict
from emfall.decision import DecisionStage, LLMAdvisor, LLMPolicy
from emfall.pipeline import Pipeline
from emfall.types import RadarFrame


class Hang:
    name = "hang"

    def __init__(self) -> None:
        self.release = threading.Event()

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        self.release.wait(600.0)
        return "{}"


class Garbage:
    name = "garbage"

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        return "Sure! Here is the JSON you asked for: {decision: alert"


class NoFall:
    name = "no fall"

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        return json.dumps({"decision": "idle", "message": "No fall. Everything is fine."})


class Crash:
    name = "crash"

    def complete(self, system: str, user: str, schema: dict[str, Any], timeout_s: float) -> str:
        raise ConnectionResetError("model server went away")


def _frames(family: str, seed: int, config: EmfallConfig) -> list[RadarFrame]:
    from emfall.sim.scenes.free_scene import build_free_scene
    from emfall.sim.scenes.scene import SceneSimulator

    scene = build_free_scene(
        family, duration_s=90.0, seed=seed, config=config, fixed_radar=True, fall_probability=1.0
    )
    return [f.frame for f, _o, _p in SceneSimulator(scene, seed=seed).steps()]


def _run(frames: list[RadarFrame], config: EmfallConfig, backend: Any | None) -> dict[str, Any]:
    pipe = Pipeline.from_config(config)
    if backend is not None:
        cfg = config.decision
        pipe.decision = DecisionStage(
            cfg, advisor=LLMAdvisor(LLMPolicy(backend, cfg), cfg.llm.queue_size)
        )
    step_ms: list[float] = []
    first_event = None
    alerts: list[dict[str, Any]] = []
    same_step = []
    for k, f in enumerate(frames):
        t0 = time.perf_counter()
        res = pipe.step(f, None)
        step_ms.append((time.perf_counter() - t0) * 1e3)
        falls = [e for e in res.events if e.kind == "fall"]
        if falls and first_event is None:
            first_event = k
        rule_alerts = [a for a in res.decisions if a.kind == "alert" and a.policy == "rule"]
        for _e in falls:
            same_step.append(bool(rule_alerts))
        for a in res.decisions:
            if a.kind in ("alert", "escalate"):
                alerts.append(
                    {"kind": a.kind, "policy": a.policy, "annotates": a.annotates, "frame": k}
                )
    if isinstance(backend, Hang):
        backend.release.set()
    after = step_ms[first_event:] if first_event is not None else []
    q = lambda xs, p: round(float(np.percentile(xs, p)), 3) if xs else None  # noqa: E731
    return {
        "frames": len(frames),
        "step_ms_p50": q(step_ms, 50),
        "step_ms_p99": q(step_ms, 99),
        "step_ms_max": round(max(step_ms), 3),
        "step_ms_p99_from_the_fall_on": q(after, 99),
        "step_ms_max_from_the_fall_on": round(max(after), 3) if after else None,
        "fall_events": len(same_step),
        "rule_alert_in_the_fall_events_step": sum(same_step),
        "alerts": [a for a in alerts if a["annotates"] is None],
        "llm_annotations": len([a for a in alerts if a["annotates"] is not None]),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="S1")
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    logging.getLogger("emfall").setLevel(logging.CRITICAL)
    rule_cfg = EmfallConfig()
    data = config_to_dict(rule_cfg)
    data["decision"]["policy"] = "llm"
    llm_cfg = load_config_dict(data)
    frames = _frames(args.family, args.seed, rule_cfg)
    out: dict[str, Any] = {
        "family": args.family,
        "llm_timeout_s": llm_cfg.decision.llm.timeout_s,
        "rule policy": _run(frames, rule_cfg, None),
    }
    for backend in (Hang(), Garbage(), NoFall(), Crash()):
        out[f"llm backend: {backend.name}"] = _run(frames, llm_cfg, backend)
    out["load_average_1min"] = round(os.getloadavg()[0], 2)
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
