"""The comparison part of the evaluation report: every method, the ablations, generalisation,
hard negatives, and the figures (ROC and precision-recall curves per scenario type, the
latency histogram, the confusion matrices).

:func:`comparison_markdown` returns the markdown sections (appended to ``report.md``);
:func:`write_figures` writes the PNGs (matplotlib, Agg backend) and returns their paths;
:func:`comparison_json` the numbers for ``results.json``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from emfall.eval.comparison import EMFALL, METHOD_NAMES, PAPER_ABLATIONS, PAPER_BASELINES
from emfall.eval.generalisation import bootstrap_ci, classification_metrics
from emfall.eval.protocol import (
    METRIC_TITLES,
    METRICS,
    PAPER_TABLE,
    SCENARIO_TITLES,
    SequenceOutcome,
    SplitResult,
)

__all__ = [
    "HARD_NEGATIVES",
    "comparison_json",
    "comparison_markdown",
    "pooled_arrays",
    "write_figures",
]

#: Non-fall activities that look like falls (reported on their own): name → what it is.
HARD_NEGATIVES: dict[str, str] = {
    "lie_floor": "lying down on the floor on purpose",
    "sit_sofa_fast": "dropping onto a sofa",
    "bend": "bending to the floor",
    "lie_bed": "lying down on a bed",
    "squat": "squatting",
}


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%" if math.isfinite(x) else "n/a"


def _mean_std(results: Sequence[SplitResult], metric: str) -> tuple[float, float]:
    vals = np.array([r.test[metric] for r in results], dtype=float)
    if not np.any(np.isfinite(vals)):
        return float("nan"), float("nan")
    return float(np.nanmean(vals)), float(np.nanstd(vals))


def pooled_arrays(
    outcomes: Sequence[SequenceOutcome],
) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """``(y, predicted, score)`` arrays of ``outcomes``."""
    y = np.array([o.is_fall for o in outcomes], dtype=bool)
    p = np.array([o.predicted for o in outcomes], dtype=bool)
    s = np.array([o.score for o in outcomes], dtype=float)
    return y, p, s


def _table_rows(
    by_method: Mapping[str, Sequence[SplitResult]], stype: str
) -> list[tuple[str, dict[str, tuple[float, float]]]]:
    rows = []
    for method, results in by_method.items():
        rs = [r for r in results if r.scenario_type == stype]
        if rs:
            rows.append((method, {m: _mean_std(rs, m) for m in METRICS}))
    return rows


def best_baseline(by_method: Mapping[str, Sequence[SplitResult]], stype: str) -> str | None:
    """The baseline with the highest mean MCC (then F1) on ``stype``."""
    best: tuple[float, float, str] | None = None
    for method, (stats) in _table_rows(by_method, stype):
        if method == EMFALL:
            continue
        key = (np.nan_to_num(stats["mcc"][0], nan=-1.0), np.nan_to_num(stats["f1"][0]), method)
        if best is None or key[:2] > best[:2]:
            best = (float(key[0]), float(key[1]), method)
    return None if best is None else best[2]


def comparison_markdown(
    by_method: Mapping[str, Sequence[SplitResult]],
    fit_times: Mapping[str, Sequence[float]],
    ablations: Mapping[str, Mapping[str, Sequence[SplitResult]]] | None,
    groups: Mapping[str, Mapping[str, Sequence[SequenceOutcome]]] | None,
    activity_of: Mapping[str, str],
    has_pet: Mapping[str, bool],
    figures: Sequence[Path],
    *,
    rng: np.random.Generator,
    n_boot: int = 500,
    pet_jump: Mapping[str, bool] | None = None,
) -> str:
    """The report's comparison sections (module docstring)."""
    out: list[str] = ["", "# Comparison with the paper's baselines (Table II)", ""]
    out.append(
        "Every method is trained and tested on the same splits (mean ± std over splits). "
        "The baselines see the points of the person perception tracks inside the 3 s event "
        'window; EM-Fall runs online over the whole sequence. "paper" rows are the '
        'published numbers on the real EM-Fall-Home data; "sim" rows are ours on '
        "EM-Fall-Home-sim."
    )
    out += ["", "| Scenario | Method | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " |"]
    out.append("|---|---|" + "---|" * len(METRICS))
    stypes = list(dict.fromkeys(r.scenario_type for rs in by_method.values() for r in rs))
    for stype in stypes:
        name = SCENARIO_TITLES.get(stype, stype)
        for method, stats in _table_rows(by_method, stype):
            paper = (
                PAPER_TABLE.get(stype)
                if method == EMFALL
                else PAPER_BASELINES.get(method, {}).get(stype)
            )
            label = METHOD_NAMES.get(method, method)
            if paper:
                cells = " | ".join(f"{paper[m]:.1f}%" for m in METRICS)
                out.append(f"| {name} | {label}, paper | {cells} |")
            cells = " | ".join(
                f"{_pct(mu)} ± {100 * sd:.1f}" if math.isfinite(mu) else "n/a"
                for mu, sd in (stats[m] for m in METRICS)
            )
            out.append(f"| {name} | {label}, sim | {cells} |")
    out += ["", "## Our row and the best baseline per scenario type", ""]
    for stype in stypes:
        best = best_baseline(by_method, stype)
        rows = dict(_table_rows(by_method, stype))
        parts = []
        for method in (EMFALL, best or ""):
            if method not in rows:
                continue
            s = rows[method]
            parts.append(
                f"{METHOD_NAMES.get(method, method)}: "
                + ", ".join(f"{METRIC_TITLES[m]} {_pct(s[m][0])}" for m in METRICS)
            )
        out.append(f"- {SCENARIO_TITLES.get(stype, stype)}: " + "; ".join(parts))
    out += ["", "## Training time per method", "", "| Method | fits | mean (s) | total (s) |"]
    out.append("|---|---|---|---|")
    for method, times in fit_times.items():
        t = np.asarray(times, dtype=float)
        if t.size:
            label = METHOD_NAMES.get(method, method)
            out.append(f"| {label} | {t.size} | {t.mean():.2f} | {t.sum():.1f} |")
    if ablations:
        out += _ablation_sections(ablations)
    out += _hard_negative_section(by_method, activity_of, has_pet, pet_jump or {})
    if groups:
        out += _group_sections(groups, rng=rng, n_boot=n_boot)
    if figures:
        out += ["", "## Figures", ""]
        out += [f"![{p.stem}]({p.name})" for p in figures]
    out.append("")
    return "\n".join(out)


def _ablation_sections(ablations: Mapping[str, Mapping[str, Sequence[SplitResult]]]) -> list[str]:
    out = ["", "# Ablations of EM-Fall (Tables IV-VI)", ""]
    out.append(
        "Each setting runs the whole protocol again; numbers are over all scenario types "
        "(mean ± std over every split), the paper's beside them."
    )
    titles = {
        "temporal analysis": "Temporal analysis (Table IV)",
        "MLP depth": "MLP depth (Table V)",
        "temporal window": "Temporal window (Table VI)",
    }
    for table, rows in ablations.items():
        paper_rows = PAPER_ABLATIONS.get(table, {})
        cols = ["f1", "auroc", "auprc", "mcc"]
        out += ["", f"## {titles.get(table, table)}", ""]
        out.append(
            "| Setting | " + " | ".join(f"{METRIC_TITLES[c]} sim | paper" for c in cols) + " |"
        )
        out.append("|---|" + "---|---|" * len(cols))
        for setting, results in rows.items():
            cells = []
            for c in cols:
                mu, sd = _mean_std(results, c)
                paper = paper_rows.get(setting, {}).get(c)
                cells.append(
                    (f"{_pct(mu)} ± {100 * sd:.1f}" if math.isfinite(mu) else "n/a")
                    + " | "
                    + (f"{paper:.1f}%" if paper is not None else "—")
                )
            out.append(f"| {setting} | " + " | ".join(cells) + " |")
    return out


def _hard_negative_section(
    by_method: Mapping[str, Sequence[SplitResult]],
    activity_of: Mapping[str, str],
    has_pet: Mapping[str, bool],
    pet_jump: Mapping[str, bool],
) -> list[str]:
    out = ["", "## Hard negatives", ""]
    out.append(
        "False-alarm rate on the fall-like non-fall activities (pooled over every test set "
        "of the protocol: a sequence drawn into several test sets counts each time), on the "
        "non-fall sequences in which a pet jumps off furniture (the simulator's truth; "
        "EM-Fall watches the whole sequence, the baselines the 3 s event window, which "
        "holds about half of these jumps), and on every non-fall sequence with a pet."
    )
    methods = list(by_method)
    out += ["", "| Activity | sequences tested | " + " | ".join(
        METHOD_NAMES.get(m, m) for m in methods) + " |"]  # fmt: skip
    out.append("|---|---|" + "---|" * len(methods))
    keys = [(k, HARD_NEGATIVES[k]) for k in HARD_NEGATIVES]
    keys += [("__jump__", "a pet jumping off furniture"), ("__pet__", "with a pet (any)")]

    def selected(key: str, seq_id: str, activity: str) -> bool:
        if key == "__pet__":
            return has_pet.get(seq_id, False)
        if key == "__jump__":
            return pet_jump.get(seq_id, False)
        return activity_of.get(seq_id, activity) == key

    for key, title in keys:
        cells = []
        n_seen = 0
        for m in methods:
            outs = [
                o
                for r in by_method[m]
                for o in r.outcomes
                if not o.is_fall and selected(key, o.seq_id, o.activity)
            ]
            n_seen = max(n_seen, len(outs))
            cells.append(_pct(float(np.mean([o.predicted for o in outs]))) if outs else "—")
        if n_seen:
            out.append(f"| {title} | {n_seen} | " + " | ".join(cells) + " |")
    return out


def _group_sections(
    groups: Mapping[str, Mapping[str, Sequence[SequenceOutcome]]],
    *,
    rng: np.random.Generator,
    n_boot: int,
) -> list[str]:
    out = ["", "# Beyond the paper's splits: unseen subjects and rooms", ""]
    out.append(
        "Leave-group-out over all scenario types pooled, in folds of whole groups: each "
        "sequence is tested once, by a model trained without its subject (or room). The "
        "pooled test set is every sequence; 95 % percentile bootstrap intervals "
        f"({n_boot} resamples of sequences). Rooms are the simulator's `room_id` (scene "
        "family + room variant, e.g. S3-r1). The simulator samples materials and furniture "
        "shifts per sequence, so a `room_id` is a label and not one fixed geometry, and the "
        "other variants of the same family share the held-out room's layout. This makes "
        "leave-room-out a weaker test than a genuinely unseen house."
    )
    for grouping, by_method in groups.items():
        out += ["", f"## {grouping}", ""]
        out.append("| Method | tested | " + " | ".join(METRIC_TITLES[m] for m in METRICS) + " |")
        out.append("|---|---|" + "---|" * len(METRICS))
        for method, outcomes in by_method.items():
            if not outcomes:
                continue
            y, p, s = pooled_arrays(outcomes)
            ci = bootstrap_ci(y, p, s, classification_metrics, n_boot=n_boot, rng=rng)
            cells = " | ".join(
                f"{_pct(ci[m][0])} [{_pct(ci[m][1])}, {_pct(ci[m][2])}]" for m in METRICS
            )
            out.append(f"| {METHOD_NAMES.get(method, method)} | {y.size} | {cells} |")
    return out


def comparison_json(
    by_method: Mapping[str, Sequence[SplitResult]],
    fit_times: Mapping[str, Sequence[float]],
    ablations: Mapping[str, Mapping[str, Sequence[SplitResult]]] | None,
    groups: Mapping[str, Mapping[str, Sequence[SequenceOutcome]]] | None,
) -> dict[str, Any]:
    """Every number of the comparison sections, for ``results.json``."""
    stypes = list(dict.fromkeys(r.scenario_type for rs in by_method.values() for r in rs))
    table = {
        method: {
            st: {m: dict(zip(("mean", "std"), _mean_std(
                [r for r in rs if r.scenario_type == st], m), strict=True)) for m in METRICS}
            for st in stypes
        }
        for method, rs in by_method.items()
    }  # fmt: skip
    out: dict[str, Any] = {
        "methods": {m: METHOD_NAMES.get(m, m) for m in by_method},
        "table": table,
        "paper_baselines": PAPER_BASELINES,
        "best_baseline": {st: best_baseline(by_method, st) for st in stypes},
        "fit_time_s": {m: list(map(float, t)) for m, t in fit_times.items()},
        "splits": {
            m: [
                {
                    "scenario_type": r.scenario_type,
                    "split": r.split,
                    "test": r.test,
                    "test_ids": [o.seq_id for o in r.outcomes],
                }
                for r in rs
            ]
            for m, rs in by_method.items()
        },
    }
    if ablations:
        out["ablations"] = {
            t: {s: {m: dict(zip(("mean", "std"), _mean_std(rs, m), strict=True))
                    for m in METRICS} for s, rs in rows.items()}
            for t, rows in ablations.items()
        }  # fmt: skip
        out["paper_ablations"] = PAPER_ABLATIONS
    if groups:
        out["groups"] = {
            g: {m: classification_metrics(*pooled_arrays(o)) for m, o in bm.items() if o}
            for g, bm in groups.items()
        }
    return out


def write_figures(
    out_dir: Path,
    by_method: Mapping[str, Sequence[SplitResult]],
) -> list[Path]:
    """ROC and PR curves per scenario type, EM-Fall's latency histogram, confusion matrices."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: list[Path] = []
    stypes = list(dict.fromkeys(r.scenario_type for rs in by_method.values() for r in rs))
    fig, axes = plt.subplots(2, max(1, len(stypes)), figsize=(4.2 * max(1, len(stypes)), 8),
                             squeeze=False)  # fmt: skip
    for k, stype in enumerate(stypes):
        roc_ax, pr_ax = axes[0, k], axes[1, k]
        for method, results in by_method.items():
            outs = [o for r in results if r.scenario_type == stype for o in r.outcomes]
            y, _, s = pooled_arrays(outs)
            if not (y.any() and (~y).any()):
                continue
            fpr, tpr, prec, rec = _curves(y, s)
            label = METHOD_NAMES.get(method, method)
            width = 2.2 if method == EMFALL else 1.2
            roc_ax.plot(fpr, tpr, label=label, linewidth=width)
            pr_ax.plot(rec, prec, label=label, linewidth=width)
        roc_ax.set(title=f"ROC — {SCENARIO_TITLES.get(stype, stype)}", xlabel="FPR", ylabel="TPR",
                   xlim=(0, 1), ylim=(0, 1.02))  # fmt: skip
        pr_ax.set(title=f"Precision-recall — {SCENARIO_TITLES.get(stype, stype)}",
                  xlabel="recall", ylabel="precision", xlim=(0, 1), ylim=(0, 1.02))  # fmt: skip
        roc_ax.plot([0, 1], [0, 1], color="0.8", linewidth=0.8)
        roc_ax.legend(fontsize=7, loc="lower right")
        pr_ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "roc_pr.png", plt))

    ours = [o for r in by_method.get(EMFALL, ()) for o in r.outcomes]
    lat = np.array([o.latency_s for o in ours if o.is_fall and o.predicted], dtype=float)
    lat = lat[np.isfinite(lat)]
    fig, ax = plt.subplots(figsize=(5, 3.2))
    if lat.size:
        ax.hist(lat, bins=20, color="tab:blue")
        ax.axvline(float(np.median(lat)), color="k", linestyle="--", label="median")
        ax.legend()
    ax.set(title="EM-Fall detection latency (fall event − impact)", xlabel="s",
           ylabel="detected falls")  # fmt: skip
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "latency_hist.png", plt))

    methods = list(by_method)
    fig, axes = plt.subplots(1, len(methods), figsize=(2.6 * len(methods), 2.8), squeeze=False)
    for ax, method in zip(axes[0], methods, strict=True):
        outs = [o for r in by_method[method] for o in r.outcomes]
        y, p, _ = pooled_arrays(outs)
        cm = np.array([[np.sum(~y & ~p), np.sum(~y & p)], [np.sum(y & ~p), np.sum(y & p)]])
        ax.imshow(cm, cmap="Blues")
        for (i, j), v in np.ndenumerate(cm):
            ax.text(j, i, str(int(v)), ha="center", va="center",
                    color="white" if v > cm.max() / 2 else "black")  # fmt: skip
        ax.set(xticks=[0, 1], yticks=[0, 1], xticklabels=["no fall", "fall"],
               yticklabels=["no fall", "fall"], xlabel="predicted", ylabel="true",
               title=METHOD_NAMES.get(method, method))  # fmt: skip
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "confusion.png", plt))
    return paths


def _curves(y: np.ndarray[Any, Any], s: np.ndarray[Any, Any]) -> tuple[np.ndarray[Any, Any], ...]:
    order = np.argsort(-s, kind="stable")
    ys, ss = y[order], s[order]
    last = np.r_[np.flatnonzero(np.diff(ss)), ss.size - 1]
    tp = np.cumsum(ys)[last]
    fp = (last + 1) - tp
    n_pos, n_neg = max(1, int(y.sum())), max(1, int((~y).sum()))
    fpr = np.r_[0.0, fp / n_neg]
    tpr = np.r_[0.0, tp / n_pos]
    prec = np.r_[1.0, tp / (tp + fp)]
    rec = np.r_[0.0, tp / n_pos]
    return fpr, tpr, prec, rec


def _save(fig: Any, path: Path, plt: Any) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
