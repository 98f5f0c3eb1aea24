"""A campaign's statistics and figures: ``summary.csv``, ``pairwise.csv``, ``report.md``,
``figures/``.

Per scenario, condition (one value of every factor) and observer, over the seeds: the number of
flights, how many completed and diverged, and for each headline metric the mean, the standard
deviation (ddof 1) and a 95 % confidence interval of the mean (:func:`scipy.stats.bootstrap`,
percentile method, 9999 resamples, a fixed generator seed so the report is reproducible). A metric
is summarised over the flights where it is a finite number (a diverged flight usually still has
one; a failed one has none).

Pairwise, per scenario, condition and metric: each observer against each other, paired by seed
(:func:`scipy.stats.wilcoxon`, two-sided, exact for small samples), with the median difference
and the p-value, so a ranking says whether it is significant. With fewer than 6 seeds no
difference can reach p < 0.05 (the smallest exact two-sided p-value with 5 pairs is 0.0625).

Cells may have flown different numbers of seeds (a sequential SPEC stops a cell once its numbers
are known, ``sequential.py``; an interrupted campaign stops wherever it was): each cell's
statistics are over its own flights (``flights``, ``n`` in the summary), a comparison pairs the
seeds both cells flew (``pairs``), and the side-by-side tables give each cell's seed count when
the cells of a table differ in it.

Figures: box plots of each metric per observer (and condition, when there are few); for a grid
of one factor, the metric against the factor (mean and confidence interval per observer), for
two, a heat map per observer; with the divergence boundary marked (the first value, or the
cells, where at least half the seeds diverged).
"""
from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

__all__ = ["summarise", "pairwise", "side_by_side", "missing_values", "write_report",
           "BOOTSTRAP_RESAMPLES", "BOOTSTRAP_SEED", "CONFIDENCE"]

BOOTSTRAP_RESAMPLES = 9999
BOOTSTRAP_SEED = 0
CONFIDENCE = 0.95


def _condition_columns(frame, spec) -> list[str]:
    return [f.name for f in spec.factors if f.name in frame.columns]


def _finite(values) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    return x[np.isfinite(x)]


def bootstrap_ci(x: np.ndarray) -> tuple[float, float]:
    """95 % bootstrap confidence interval of the mean of ``x`` (NaN for fewer than 2 values, and
    the value itself for values all equal)."""
    from scipy.stats import bootstrap
    if len(x) < 2:
        return math.nan, math.nan
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    res = bootstrap((x,), np.mean, confidence_level=CONFIDENCE, n_resamples=BOOTSTRAP_RESAMPLES,
                    method="percentile", rng=np.random.default_rng(BOOTSTRAP_SEED))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(frame, spec):
    """Per scenario, condition, observer and metric: n, mean, std, CI (a DataFrame)."""
    import pandas as pd
    cond = _condition_columns(frame, spec)
    keys = ["scenario", *cond, "observer"]
    out = []
    for key, group in frame.groupby(keys, sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        base = dict(zip(keys, key))
        base["flights"] = len(group)
        base["completed"] = int(group["completed"].fillna(False).astype(bool).sum())
        base["diverged"] = int(group["diverged"].fillna(False).astype(bool).sum())
        for metric in spec.metrics:
            x = _finite(group[metric]) if metric in group else np.array([])
            lo, hi = bootstrap_ci(x)
            out.append({**base, "metric": metric, "n": len(x),
                        "mean": float(np.mean(x)) if len(x) else math.nan,
                        "std": float(np.std(x, ddof=1)) if len(x) > 1 else math.nan,
                        "ci_low": lo, "ci_high": hi})
    return pd.DataFrame(out)


def pairwise(frame, spec):
    """Each observer against each other per scenario, condition and metric, paired by seed."""
    import pandas as pd
    from scipy.stats import wilcoxon
    cond = _condition_columns(frame, spec)
    keys = ["scenario", *cond]
    out = []
    for key, group in frame.groupby(keys, sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        base = dict(zip(keys, key))
        observers = list(dict.fromkeys(group["observer"]))
        for metric in spec.metrics:
            if metric not in group:
                continue
            table = group.pivot_table(index="seed", columns="observer", values=metric,
                                      aggfunc="first")
            for a, b in itertools.combinations(observers, 2):
                if a not in table or b not in table:
                    continue
                pair = table[[a, b]].astype(float).dropna()
                d = (pair[a] - pair[b]).to_numpy()
                row = {**base, "metric": metric, "a": a, "b": b, "pairs": len(d),
                       "median_a_minus_b": float(np.median(d)) if len(d) else math.nan,
                       "wilcoxon_w": math.nan, "p_value": math.nan}
                if len(d) and np.any(d != 0):
                    res = wilcoxon(pair[a], pair[b])
                    row["wilcoxon_w"], row["p_value"] = float(res.statistic), float(res.pvalue)
                elif len(d):
                    row["p_value"] = 1.0          # identical in every pair
                row["lower"] = a if row["median_a_minus_b"] < 0 else \
                    b if row["median_a_minus_b"] > 0 else "tie"
                out.append(row)
    return pd.DataFrame(out)


def side_by_side(summary, metric: str, rows: list[str]) -> str:
    """One metric of :func:`summarise`'s table with the observers as columns, a Markdown table.

    A row per value of ``rows`` (columns of the summary: ``scenario`` and factors), a cell per
    observer: the mean over seeds, its 95 % interval in brackets when there are two seeds or
    more, ``(k seeds)`` when the cells of the table flew different numbers of seeds, and ``(k/n
    diverged)`` when any flight of the cell diverged (else ``(k/n not completed)`` when any did
    not finish its mission, e.g. did not land); ``-`` where no flight gave a finite value.
    """
    part = summary[summary["metric"] == metric]
    uneven = part["flights"].nunique() > 1
    observers = list(dict.fromkeys(part["observer"]))
    lines = ["| " + " | ".join([*rows, *observers]) + " |", "|" + "---|" * (len(rows) + len(observers))]
    for key, group in part.groupby(rows, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        cells = []
        for obs in observers:
            cell = group[group["observer"] == obs]
            if cell.empty:
                cells.append("")
                continue
            c = cell.iloc[0]
            text = _fmt(float(c["mean"]))
            if c["n"] > 1 and math.isfinite(c["ci_low"]):
                text += f" [{_fmt(float(c['ci_low']))}, {_fmt(float(c['ci_high']))}]"
            if uneven:
                text += f" ({int(c['flights'])} seeds)"
            if c["diverged"]:
                text += f" ({int(c['diverged'])}/{int(c['flights'])} diverged)"
            elif c["completed"] < c["flights"]:
                text += f" ({int(c['flights'] - c['completed'])}/{int(c['flights'])} not completed)"
            cells.append(text)
        lines.append("| " + " | ".join([*(_fmt(k) for k in key), *cells]) + " |")
    return "\n".join(lines)


def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _markdown(frame, columns) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for _, row in frame.iterrows():
        lines.append("| " + " | ".join(_fmt(row[c]) for c in columns) + " |")
    return "\n".join(lines)


def missing_values(frame, spec):
    """Why headline metrics have no value: per scenario, condition, observer, metric and reason,
    how many flights (a DataFrame).

    The reasons are the flights' ``missing.<metric>`` columns (``flight_metrics``' ``missing``,
    flattened); a metric of a sub-key (``rms_position_error_m.norm``) takes its metric's reason.
    """
    import pandas as pd
    keys = ["scenario", *_condition_columns(frame, spec), "observer"]
    out = []
    for metric in spec.metrics:
        column = next((c for c in (f"missing.{metric}", f"missing.{metric.split('.')[0]}")
                       if c in frame), None)
        if column is None:
            continue
        part = frame[frame[column].notna() & (frame[column] != "")]
        for key, group in part.groupby([*keys, column], sort=False, dropna=False):
            out.append({**dict(zip([*keys, "reason"], key)), "metric": metric,
                        "flights": len(group)})
    return pd.DataFrame(out, columns=[*keys, "metric", "flights", "reason"])


def _seed_counts(summary, spec) -> list[str]:
    """The report's lines on seeds per cell: the sequential rule, and how many cells flew how
    many seeds when they differ (none when every cell flew the same)."""
    lines = []
    rule = spec.sequential
    if rule is not None:
        lines += [f"Sequential (`docs/campaigns.md`, \"Seeds where the seed matters\"): a cell "
                  f"stopped at {rule.min_seeds} seeds or more once its flights had one outcome "
                  f"and the {CONFIDENCE:.0%} t interval of {', '.join(rule.metrics)} was within "
                  f"{rule.rel_half_width:.1%} of the mean, else went on to {len(spec.seeds)}.", ""]
    if not len(summary):
        return lines
    per_cell = summary.drop_duplicates([c for c in summary.columns if c not in (
        "metric", "n", "mean", "std", "ci_low", "ci_high")])["flights"]
    if per_cell.nunique() > 1:
        counts = per_cell.value_counts().sort_index()
        lines += [f"Cells by seeds flown ({len(per_cell)} cells): " + ", ".join(
            f"{int(k)} at {int(n)}" for n, k in counts.items()) + ".", ""]
    return lines


def write_report(frame, spec, out_dir) -> Path:
    """Write ``summary.csv``, ``pairwise.csv``, the figures and ``report.md``; returns its path."""
    out = Path(out_dir)
    summary = summarise(frame, spec)
    pairs = pairwise(frame, spec)
    summary.to_csv(out / "summary.csv", index=False, float_format="%.17g")
    pairs.to_csv(out / "pairwise.csv", index=False, float_format="%.17g")
    figures = _figures(frame, summary, spec, out / "figures")
    cond = _condition_columns(frame, spec)
    failed = frame[frame["failed"].fillna(False).astype(bool)] if "failed" in frame else frame[:0]
    text = [f"# Campaign {spec.name}", "",
            f"{len(frame)} flights: scenarios {', '.join(dict.fromkeys(frame['scenario']))}; "
            f"observers {', '.join(spec.observers)}; seeds {', '.join(map(str, spec.seeds))}; "
            f"factors {', '.join(cond) or 'none'} ({spec.design}). "
            f"{int(frame['completed'].fillna(False).astype(bool).sum())} completed, "
            f"{int(frame['diverged'].fillna(False).astype(bool).sum())} diverged, "
            f"{len(failed)} failed. The table: `results.parquet` / `results.csv`.", "",
            *_seed_counts(summary, spec),
            "## Per observer and condition", "",
            f"Mean, standard deviation and {CONFIDENCE:.0%} bootstrap confidence interval of the "
            "mean over seeds (percentile method, "
            f"{BOOTSTRAP_RESAMPLES} resamples); n: flights with a finite value.", ""]
    text += ["## Observers side by side", "",
             "Mean over seeds [95 % interval] per observer; `(k/n diverged)` where flights "
             "diverged, `(k/n not completed)` where flights did not finish (e.g. did not land).",
             ""]
    for metric in spec.metrics:
        text += [f"### {metric}", "", side_by_side(summary, metric, ["scenario", *cond]), ""]
    text += ["## Every statistic", ""]
    for metric in spec.metrics:
        part = summary[summary["metric"] == metric]
        text += [f"### {metric}", "",
                 _markdown(part, ["scenario", *cond, "observer", "flights", "completed",
                                  "diverged", "n", "mean", "std", "ci_low", "ci_high"]), ""]
    text += ["## Pairwise comparisons (Wilcoxon signed-rank, paired by seed)", "",
             "median a-b < 0: a has the lower value; pairs: the seeds both cells flew. With fewer "
             "than 6 pairs no p-value can be below 0.05.", ""]
    if len(pairs):
        text += [_markdown(pairs, ["scenario", *cond, "metric", "a", "b", "pairs",
                                   "median_a_minus_b", "p_value", "lower"]), ""]
    else:
        text += ["(one observer only: nothing to compare)", ""]
    missing = missing_values(frame, spec)
    if len(missing):
        text += ["## Missing values", "",
                 "Flights where a metric has no value (`-` in the tables above where no flight of "
                 "a cell has one), and why.", "",
                 _markdown(missing, list(missing.columns)), ""]
    if len(failed):
        text += ["## Failed flights", "",
                 _markdown(failed, ["scenario", *cond, "observer", "seed", "reason"]), ""]
    if figures:
        text += ["## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figures] + [""]
    path = out / "report.md"
    path.write_text("\n".join(text))
    return path


def _figures(frame, summary, spec, folder: Path) -> list[Path]:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:       # pragma: no cover - matplotlib is a test dependency
        return []
    from pandas.api.types import is_numeric_dtype
    folder.mkdir(parents=True, exist_ok=True)
    cond = _condition_columns(frame, spec)
    paths = []
    for scenario, part in frame.groupby("scenario", sort=False):
        for metric in spec.metrics:
            if metric not in part:
                continue
            paths.append(_box(plt, part, metric, cond, folder / f"box-{scenario}-{_safe(metric)}.png"))
            grid = spec.design == "grid"
            if grid and len(cond) == 1 and is_numeric_dtype(part[cond[0]]):   # not a choice
                paths.append(_line(plt, part, metric, cond[0],
                                   folder / f"line-{scenario}-{_safe(metric)}.png"))
            elif grid and len(cond) == 2:
                paths.append(_heat(plt, part, metric, cond,
                                   folder / f"heat-{scenario}-{_safe(metric)}.png"))
    return paths


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def _box(plt, part, metric, cond, path):
    labels, data = [], []
    groups = ["observer", *cond] if cond and part.groupby(cond).ngroups * \
        part["observer"].nunique() <= 24 else ["observer"]
    for key, g in part.groupby(groups, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        labels.append("\n".join(_fmt(k) for k in key))
        data.append(_finite(g[metric]))
    fig, ax = plt.subplots(figsize=(max(6, 0.8 * len(labels)), 4))
    ax.boxplot([d if len(d) else [np.nan] for d in data])
    ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=7)
    ax.set_ylabel(metric)
    ax.set_title(f"{part['scenario'].iloc[0]}: {metric} per {' x '.join(groups)}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _boundary(g, factor):
    """The first factor value (ascending) where at least half the seeds diverged, or None."""
    frac = g.groupby(factor)["diverged"].apply(lambda s: s.fillna(False).astype(bool).mean())
    over = frac[frac >= 0.5]
    return None if over.empty else over.index.min()


def _line(plt, part, metric, factor, path):
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (observer, g) in enumerate(part.groupby("observer", sort=False)):
        color = f"C{i}"
        stats = g.groupby(factor)[metric].apply(lambda s: _finite(s))
        xs = np.array(stats.index, dtype=float)
        means = np.array([np.mean(v) if len(v) else np.nan for v in stats])
        ax.plot(xs, means, "o-", color=color, label=observer)
        div = g[g["diverged"].fillna(False).astype(bool)]
        if len(div):
            ax.plot(div[factor].astype(float), div[metric].astype(float), "x", color=color)
        edge = _boundary(g, factor)
        if edge is not None:
            ax.axvline(float(edge), color=color, ls="--", lw=1)
    ax.set_xlabel(factor)
    ax.set_ylabel(f"{metric} (mean over seeds)")
    ax.set_title(f"{part['scenario'].iloc[0]}: x diverged, dashed: divergence boundary",
                 fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _heat(plt, part, metric, cond, path):
    observers = list(dict.fromkeys(part["observer"]))
    fig, axes = plt.subplots(1, len(observers), figsize=(3.5 * len(observers), 3.2), squeeze=False)
    fx, fy = cond
    for ax, observer in zip(axes[0], observers):
        g = part[part["observer"] == observer]
        mean = g.pivot_table(index=fy, columns=fx, values=metric, aggfunc="mean")
        div = g.assign(d=g["diverged"].fillna(False).astype(float)).pivot_table(
            index=fy, columns=fx, values="d", aggfunc="mean")
        im = ax.imshow(mean.to_numpy(dtype=float), origin="lower", aspect="auto")
        for (iy, ix), value in np.ndenumerate(div.reindex_like(mean).to_numpy(dtype=float)):
            if value >= 0.5:
                ax.text(ix, iy, "X", ha="center", va="center", color="red")
        ax.set_xticks(range(mean.shape[1]), [_fmt(v) for v in mean.columns], fontsize=7)
        ax.set_yticks(range(mean.shape[0]), [_fmt(v) for v in mean.index], fontsize=7)
        ax.set_xlabel(fx)
        ax.set_ylabel(fy)
        ax.set_title(observer, fontsize=9)
        fig.colorbar(im, ax=ax)
    fig.suptitle(f"{metric}; X: at least half the seeds diverged", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
