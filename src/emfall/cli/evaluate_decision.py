"""``emfall evaluate decision``: the paper's decision-capacity experiment (Table "LLM-based
decision making"), see ``emfall.eval.decision_capacity``."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument, progress

EXAMPLE = """examples:
  emfall evaluate decision --quick
  emfall evaluate decision --json
  emfall evaluate decision --backend server http://127.0.0.1:11434/v1 --model llama3.1:8b
  emfall evaluate decision --backend rule --out out/decision

200 structured instances (100 fall, 100 move) from the simulator's closed loop; per policy
Decision Accuracy, Similarity (all-MiniLM-L6-v2, offline), Numerical Accuracy, latency and
fallback rate, beside the paper's Table (Llama 3.1 8B). Every fall instance is a different
simulated fall (one per scene). --backend local (default) is the shipped
SmolLM2-135M-Instruct GGUF through llama-cpp-python, loaded once; server URL is any
OpenAI-compatible endpoint (Ollama, llama.cpp server, vLLM); rule scores the rule policy only.
--quick: 20 + 20 instances. --out also saves instances.json, which --instances reuses.
"""


def add_subcommand(evaluate_parser: argparse.ArgumentParser) -> None:
    """Add ``decision`` under ``emfall evaluate`` (``emfall evaluate --dataset ...`` stays)."""
    sub = evaluate_parser.add_subparsers(
        dest="evaluate_what", metavar="[decision]", parser_class=type(evaluate_parser)
    )
    p = sub.add_parser(
        "decision",
        help="the decision-capacity experiment (rule and LLM policies)",
        description=(
            "The paper's decision-capacity experiment: structured instances from the "
            "simulator's pipeline outputs, scored per policy."
        ),
        epilog=EXAMPLE,
    )
    p.add_argument(
        "--backend",
        nargs="+",
        default=["local"],
        metavar="ARG",
        help="the LLM scored beside the rule policy: 'local' (default, the shipped GGUF), "
        "'server URL' (OpenAI-compatible, e.g. http://127.0.0.1:11434/v1) or 'rule' (none)",
    )
    p.add_argument("--model", default=None, help="model name sent to the server backend")
    p.add_argument(
        "--timeout", type=float, default=None, help="LLM deadline per decision (s; default 60)"
    )
    p.add_argument("--quick", action="store_true", help="20 + 20 instances")
    p.add_argument(
        "--per-case", type=int, default=None, help="instances per case (100; --quick: 20)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        help="processes simulating scenes while the policy judges the instances already "
        "out (1; 0 = in this process, before judging)",
    )
    p.add_argument(
        "--instances",
        type=Path,
        default=None,
        help="judge the instances saved in this file (instances.json of an earlier --out) "
        "instead of simulating them",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.add_argument("--seed", type=int, default=0, help="seed of the scenes (0)")
    p.add_argument("--out", type=Path, default=None, help="also write report.md, results.json")
    add_config_argument(p)
    p.set_defaults(func=run)


def _backend(args: argparse.Namespace) -> tuple[str, str | None]:
    from emfall.errors import ConfigError

    b = list(args.backend)
    if b == ["local"] or b == ["rule"]:
        return b[0], None
    if len(b) == 2 and b[0] == "server" and b[1].startswith(("http://", "https://")):
        return "server", b[1]
    raise ConfigError(
        f"argument --backend: expected 'local', 'rule' or 'server URL' (http://...); "
        f"got {' '.join(b)!r}"
    )


def _fmt(v: float) -> str:
    return f"{100 * v:.1f}"


def markdown_table(results: dict[str, Any], paper: dict[str, dict[str, float]]) -> str:
    """The paper's table layout, ours beside it, plus latency and fallbacks."""
    lines = [
        "| Policy | Case | Decision Accuracy | Similarity | Numerical Accuracy | n |",
        "|---|---|---|---|---|---|",
    ]
    for case in ("fall", "move"):
        p = paper[case]
        lines.append(
            f"| paper (Llama 3.1 8B) | {case.title()} | {_fmt(p['decision_accuracy'])} % | "
            f"{_fmt(p['similarity'])} % | {_fmt(p['numerical_accuracy'])} % | 100 |"
        )
    for name, res in results.items():
        for case in ("fall", "move"):
            if case not in res:
                continue
            c = res[case]
            lines.append(
                f"| {name} | {case.title()} | {_fmt(c['decision_accuracy'])} % | "
                f"{_fmt(c['similarity'])} % | {_fmt(c['numerical_accuracy'])} % | {int(c['n'])} |"
            )
    lines.append("")
    lines.append(
        "| Policy | reply | numbers checked | parsed | agrees with the rule | latency p50 | "
        "latency p95 | fallback rate |"
    )
    lines.append("|---|---|---|---|---|---|---|---|")
    for name, res in results.items():
        checked = ", ".join(res.get("numbers_checked", [])) or "all"
        lines.append(
            f"| {name} | {res.get('reply', 'full')} | {checked} | "
            f"{_fmt(res.get('parsed_rate', 1.0))} % | "
            f"{_fmt(res.get('agreement_with_rule', 1.0))} % | {res['latency_s_p50']:.4g} s | "
            f"{res['latency_s_p95']:.4g} s | {_fmt(res['fallback_rate'])} % |"
        )
    lines.append("")
    lines.append(
        "The paper's numbers are Llama 3.1 8B's (zero-shot). The shipped local model is "
        "SmolLM2-135M, 60 times smaller: it is asked for the compact reply (the state in one "
        "sentence; decision, id, position and a message), and its decisions count only where "
        "they agree with the rule policy (the rule's stand otherwise: the fallback rate). "
        "`--backend server URL` with an 8B model (Ollama `llama3.1:8b`, llama.cpp's server) "
        "is asked for the full reply (every number of the input) and is the paper's setting."
    )
    return "\n".join(lines)


def _loadavg() -> float:
    import os

    try:
        return float(os.getloadavg()[0])
    except OSError:
        return float("nan")


def _load_instances(path: Path) -> list[Any]:
    from emfall.errors import DatasetError
    from emfall.eval.decision_capacity import instances_from_json

    try:
        rows = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DatasetError(f"--instances {path}: file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"--instances {path}: not a JSON instance file ({exc})") from None
    return instances_from_json(rows, str(path))


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import time

    from emfall.cli._common import load_cli_config
    from emfall.decision import LLMPolicy, RulePolicy, backend_from_config
    from emfall.errors import ConfigError
    from emfall.eval.decision_capacity import (
        PAPER_TABLE,
        CollectStats,
        Instance,
        evaluate_policy,
        instances_to_json,
        iter_instances,
        minilm_embedder,
    )

    kind, url = _backend(args)
    if args.timeout is not None and not 0.01 <= args.timeout <= 600:
        raise ConfigError(f"argument --timeout must be in [0.01, 600]; got {args.timeout}")
    config = load_cli_config(args.config)
    llm_cfg = config.decision.llm
    if kind != "rule":
        llm_cfg = dataclasses.replace(
            llm_cfg,
            backend="server" if kind == "server" else "local",
            server_url=url or llm_cfg.server_url,
            model=args.model if args.model is not None else llm_cfg.model,
            # the experiment scores the model, not the deadline: 60 s unless told otherwise
            timeout_s=args.timeout if args.timeout is not None else max(llm_cfg.timeout_s, 60.0),
            # a valid reply is ~65-95 tokens (the per-decision grammar ends it): a tight cap
            # stops a looping small model early instead of at the config's general limit
            max_tokens=min(llm_cfg.max_tokens, 120),
        )
    decision = dataclasses.replace(config.decision, enabled=True, llm=llm_cfg)
    config = dataclasses.replace(config, decision=decision)
    per_case = args.per_case if args.per_case is not None else (20 if args.quick else 100)
    if not 1 <= per_case <= 1000:
        raise ConfigError(f"argument --per-case must be in [1, 1000]; got {per_case}")
    if not 0 <= args.workers <= 8:
        raise ConfigError(f"argument --workers must be in [0, 8]; got {args.workers}")
    started = time.perf_counter()
    stats = CollectStats()
    loaded = _load_instances(args.instances) if args.instances is not None else None
    embed = minilm_embedder()
    if loaded is not None:
        source: Iterable[Instance] = loaded
    else:
        source = iter_instances(config, per_case=per_case, seed=args.seed,
                                workers=args.workers, stats=stats)  # fmt: skip
        if kind == "rule" or args.workers == 0:
            source = list(progress(source, total=2 * per_case, label="scenes"))
    collected: list[Instance] = []

    def stream() -> Iterator[Instance]:
        for x in source:
            collected.append(x)
            yield x

    results: dict[str, Any] = {}
    llm_json: dict[str, Any] | None = None
    samples: list[dict[str, Any]] = []
    t_load = 0.0
    if kind != "rule":
        backend = backend_from_config(llm_cfg)
        load = getattr(backend, "load", None)
        t_load = time.perf_counter()
        if load is not None:
            load()  # once; not counted in the per-decision latency
        t_load = time.perf_counter() - t_load
        policy = LLMPolicy(backend, decision)
        res = evaluate_policy(
            stream(),
            policy,
            embed,
            tolerance=llm_cfg.tolerance,
            progress=lambda it, n: progress(it, total=n, label="LLM decisions"),
            total=2 * per_case if loaded is None else len(loaded),
        )  # fmt: skip
        llm_json = res.as_json()
        llm_json["backend"] = kind
        llm_json["model"] = (
            str(getattr(backend, "model_path", "")) if kind == "local" else llm_cfg.model
        )
        llm_json["model_load_s"] = t_load
        samples = res.samples
    else:
        collected = list(source)
    instances = sorted(collected, key=lambda x: x.case != "fall")  # fall first, stable
    t_collect = time.perf_counter() - started
    rule = evaluate_policy(instances, RulePolicy(decision), embed, tolerance=llm_cfg.tolerance)
    results["rule"] = rule.as_json()
    if llm_json is not None:
        results[f"llm ({kind})"] = llm_json
    meta = stats.as_dict() if args.instances is None else {"from": str(args.instances)}
    head = llm_json if llm_json is not None else results["rule"]
    out: dict[str, Any] = {
        "fall": head.get("fall", {}),
        "move": head.get("move", {}),
        "fallback_rate": head["fallback_rate"],
        "latency_s_p50": head["latency_s_p50"],
        "policy": head["policy"],
        "rule": results["rule"],
        "paper": PAPER_TABLE,
        "instances": meta
        | {
            "per_case": per_case,
            "fall": sum(x.case == "fall" for x in instances),
            "move": sum(x.case == "move" for x in instances),
            "distinct_fall_scenes": len({x.scene for x in instances if x.case == "fall"}),
            "workers": args.workers,
            # collection and LLM decisions overlap when --workers > 0 and an LLM is judged
            "collect_and_decide_s": t_collect,
        },
        "load_average_1min": _loadavg(),
        "elapsed_s": time.perf_counter() - started,
    }
    if llm_json is not None:
        out["backend"] = llm_json["backend"]
        out["model"] = llm_json["model"]
        out["model_load_s"] = llm_json["model_load_s"]
        out["samples"] = samples
    table = markdown_table(results, PAPER_TABLE)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "results.json").write_text(json.dumps(out, indent=2) + "\n")
        (args.out / "instances.json").write_text(json.dumps(instances_to_json(instances)) + "\n")
        (args.out / "report.md").write_text(
            "# Decision capacity (paper Table: LLM-based decision making)\n\n" + table + "\n"
        )
    if args.json:
        print(json.dumps(out))
    else:
        print(table)
        origin = (
            f"from {args.instances}"
            if args.instances is not None
            else f"from {meta['scenes']} simulated scenes (each fall a different one)"
        )
        print(
            f"\n{len(instances)} instances {origin}; total {out['elapsed_s']:.0f} s "
            f"(load average {out['load_average_1min']:.1f})"
        )
    return 0
