"""The validation report: one self-contained HTML file with a scorecard, plots and tables.

Runners describe figures as data (:class:`CaseResult.figures`), never as pixels:

* ``{"kind": "maps", "title", "truth", "estimate", "unit"}`` — ground truth, estimate and
  error maps side by side (NaN shown blank);
* ``{"kind": "curves", "title", "x", "xlabel", "ylabel", "series": [{"label", "y", "yerr"?, "style"?}]}``;
* ``{"kind": "image", "title", "image"}`` — a preview (grey or RGB array in [0, 1]).
* ``{"kind": "histogram", "title", "xlabel", "bins", "series": [{"label", "values"}]}`` — distributions
  (e.g. per-pixel normal errors), one outline per series.

Maps and images take an optional ``"rot90"``: quarter turns counter-clockwise for display
(e.g. so that world up is up on a rolled camera); the data are not changed.

Plots are drawn with matplotlib (Agg) and embedded as base64 PNG, so the report is one
file a person can open anywhere.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any

import numpy as np

from pyrosynth.scenes.atomic_write import atomic_path

__all__ = ["write_report", "figure_png"]


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=96, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _crop_to_finite(truth: np.ndarray, est: np.ndarray, margin: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Both maps cut to the bounding box of the truth's finite pixels (plus ``margin``): the region scored."""
    rows, cols = np.nonzero(np.isfinite(truth))
    if rows.size == 0:
        return truth, est
    r0, r1 = max(rows.min() - margin, 0), min(rows.max() + margin + 1, truth.shape[0])
    c0, c1 = max(cols.min() - margin, 0), min(cols.max() + margin + 1, truth.shape[1])
    return truth[r0:r1, c0:c1], est[r0:r1, c0:c1]


#: Tables longer than this many rows are folded (``<details>``) and placed after the figures.
LONG_TABLE_ROWS = 15


def _alt(name: str, fig: dict[str, Any]) -> str:
    """Alt text of a figure: its title and what it shows."""
    what = {"maps": "ground truth, recovered and error maps", "curves": "curves", "image": "preview image"}.get(
        fig.get("kind", ""), "figure"
    )
    detail = ""
    if fig.get("kind") == "curves":
        detail = f": {fig.get('ylabel', '')} against {fig.get('xlabel', '')}; " + ", ".join(
            s["label"] for s in fig.get("series", [])
        )
    return html.escape(f"{fig.get('title', name)} ({what}){detail}", quote=True)


def _section_table(title: str, rows: list[dict[str, Any]]) -> str:
    """A titled table, folded when long."""
    if len(rows) > LONG_TABLE_ROWS:
        return f"<details><summary>{html.escape(title)} ({len(rows)} rows)</summary>" + _table(rows) + "</details>"
    return f"<h3>{html.escape(title)}</h3>" + _table(rows)


def figure_png(spec: dict[str, Any]) -> str:
    """Base64 PNG of one figure description."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kind = spec["kind"]
    turn = int(spec.get("rot90", 0))
    if kind == "maps":
        truth = np.rot90(np.asarray(spec["truth"], float), turn)
        est = np.rot90(np.asarray(spec["estimate"], float), turn)
        truth, est = _crop_to_finite(truth, est)
        err = est - truth
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
        finite = np.isfinite(truth) & np.isfinite(est)
        both = np.concatenate([truth[finite], est[finite]])
        lo, hi = np.percentile(both, [1, 99]) if both.size else (0.0, 1.0)
        if hi - lo <= 1e-9 * max(abs(hi), 1.0):  # a uniform field: a ±1 % scale around it
            lo, hi = lo - 0.01 * abs(lo) - 1e-9, hi + 0.01 * abs(hi) + 1e-9
        for ax, data, title in ((axes[0], truth, "ground truth"), (axes[1], est, "recovered")):
            im = ax.imshow(data, cmap="inferno", vmin=lo, vmax=hi)
            ax.set_title(f"{title} [{spec.get('unit', 'K')}]")
            ax.axis("off")
            fig.colorbar(im, ax=ax, fraction=0.046)
        lim = float(np.nanpercentile(np.abs(err[finite]), 99)) if finite.any() else 1.0
        im = axes[2].imshow(err, cmap="coolwarm", vmin=-lim, vmax=lim)
        axes[2].set_title(f"error (recovered − truth) [{spec.get('unit', 'K')}]")
        axes[2].axis("off")
        fig.colorbar(im, ax=axes[2], fraction=0.046)
        return _png(fig)  # the figure's title is the report's heading above it
    if kind == "curves":
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        x = np.asarray(spec["x"], float)
        for s in spec["series"]:
            y = np.asarray(s["y"], float)
            style = s.get("style", "o-")
            if s.get("yerr") is not None:
                ax.errorbar(x, y, yerr=np.asarray(s["yerr"], float), fmt=style, label=s["label"], capsize=3)
            else:
                ax.plot(x, y, style, label=s["label"])
        ax.set_xlabel(spec.get("xlabel", ""))
        ax.set_ylabel(spec.get("ylabel", ""))
        ax.grid(alpha=0.3)
        ax.legend()
        return _png(fig)
    if kind == "histogram":
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        bins = np.asarray(spec.get("bins", 40), float) if np.ndim(spec.get("bins", 40)) else int(spec.get("bins", 40))
        for s in spec["series"]:
            v = np.asarray(s["values"], float)
            v = v[np.isfinite(v)]
            ax.hist(
                v,
                bins=bins,
                histtype="step",
                linewidth=1.5,
                label=f"{s['label']} (n = {v.size}, median {np.median(v) if v.size else float('nan'):.3g})",
            )
        ax.set_xlabel(spec.get("xlabel", ""))
        ax.set_ylabel(spec.get("ylabel", "count"))
        ax.grid(alpha=0.3)
        ax.legend()
        return _png(fig)
    if kind == "image":
        fig, ax = plt.subplots(figsize=(6, 4.5))
        img = np.rot90(np.clip(np.asarray(spec["image"], float), 0, 1), turn)
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None)
        ax.axis("off")
        return _png(fig)
    raise ValueError(f"unknown figure kind {kind!r}")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if not np.isfinite(v):
            return "–"
        return f"{v:.4g}"
    return html.escape(str(v))


def _table(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return "<p>(empty)</p>"
    cols = list(rows[0])
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{_fmt(r.get(c))}</td>" for c in cols) + "</tr>" for r in rows)
    return f"<div class='tbl'><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"


def _knowledge_cell(v: Any) -> str:
    """A knowledge record's value as short text (numbers to 4 significant digits)."""
    if isinstance(v, dict):
        return ", ".join(f"{k} {_knowledge_cell(x)}" for k, x in v.items())
    if isinstance(v, list):
        return "[" + ", ".join(_knowledge_cell(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; max-width: 1300px; color: #222; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f3f3f3; }
td:first-child, th:first-child { text-align: left; }
.tbl td:first-child { white-space: nowrap; }
.pass { color: #126b12; font-weight: 600; } .fail { color: #b00020; font-weight: 600; }
img { max-width: 100%; height: auto; }
.tbl { overflow-x: auto; max-width: 100%; }
details { margin: 0.6em 0 1.2em; } summary { cursor: pointer; font-weight: 600; }
h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 1.8em; }
"""


def write_report(path: str | Path, *, title: str, scorecard: dict[str, Any], results: dict[str, Any]) -> Path:
    """Write ``report.html``.

    Parameters
    ----------
    path : path          Output file.
    title : str          Page title.
    scorecard : dict     The scorecard (see :func:`pyrosynth.validation.validate.run_suite`).
    results : dict       Case name → :class:`~pyrosynth.validation.case.CaseResult`.
    """
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>"
    ]
    rows = []
    for case in scorecard["cases"]:
        status = "<span class='pass'>pass</span>" if case["passed"] else "<span class='fail'>FAIL</span>"
        rows.append(
            f"<tr><td><a href='#{html.escape(case['name'])}'>{html.escape(case['name'])}</a></td>"
            f"<td>{html.escape(case['description'])}</td><td>{status}</td>"
            f"<td>{sum(bool(c['passed']) for c in case['checks'] if not c.get('informational'))}/"
            f"{sum(not c.get('informational') for c in case['checks'])}</td></tr>"
        )
    parts.append(
        "<h2>Scorecard</h2><table><thead><tr><th>case</th><th>what</th><th>result</th><th>checks</th>"
        "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>"
    )
    parts.append(f"<p>{html.escape(scorecard.get('summary', ''))}</p>")
    for case in scorecard["cases"]:
        res = results.get(case["name"])
        parts.append(
            f"<h2 id='{html.escape(case['name'])}'>{html.escape(case['name'])}</h2>"
            f"<p>{html.escape(case['description'])}</p>"
        )
        oracle = {(c["threshold"], str(c["group"])): c for c in case.get("oracle", {}).get("checks", [])}
        # a case whose one run had exact knowledge (knowledge = { oracle = true }) is an oracle run: labelled so
        run_label = "exact knowledge (oracle)" if case.get("knowledge", {}).get("oracle") else "lab knowledge"
        check_rows = []
        why = any(c.get("why") for c in case["checks"])  # a threshold without a value: the column that says why
        for c in case["checks"]:
            value = c["value"] if c["value"] is not None else float("nan")
            own = c.get("run") == "oracle"  # an oracle threshold: its value is the oracle run's
            row = {"check": c["threshold"], "group": c["group"], run_label: float("nan") if own else value}
            if oracle:
                o = value if own else oracle.get((c["threshold"], str(c["group"])), {}).get("value")
                row["oracle (exact knowledge)"] = o if o is not None else float("nan")
            row["result"] = "info" if c.get("informational") else ("pass" if c["passed"] else "FAIL")
            if why:
                row["why no value"] = c.get("why", "")
            check_rows.append(row)
        parts.append(_table(check_rows))
        exact = case.get("knowledge", {}).get("exact_inputs", [])
        if exact:  # a lab run given some inputs as the truth: not a lab result in those respects
            parts.append(
                "<p><b>Given as the truth in this run (oracle inputs):</b> " + html.escape(", ".join(exact)) + "</p>"
            )
        inputs = case.get("knowledge", {}).get("inputs", {})
        if inputs:
            parts.append(
                "<details><summary>What recon was given, against the truth "
                f"({len(inputs)} inputs)</summary>"
                + _table(
                    [
                        {
                            "input": k,
                            "given": _knowledge_cell(v["given"]),
                            "truth": _knowledge_cell(v["truth"]),
                            "deviation": _knowledge_cell(v["deviation"]),
                            "source": v["source"],
                        }
                        for k, v in inputs.items()
                    ]
                )
                + "</details>"
            )
        if res is None:
            parts.append(f"<p class='fail'>{html.escape(case.get('error', 'no result'))}</p>")
            continue
        for name, fig in res.figures.items():
            parts.append(
                f"<h3>{html.escape(fig.get('title', name))}</h3>"
                f"<img alt='{_alt(name, fig)}' src='data:image/png;base64,{figure_png(fig)}'>"
            )
        for name, rows_ in res.tables.items():
            parts.append(_section_table(name, rows_))
        metric_rows = [{"group": g, **{k: v for k, v in m.items()}} for g, m in res.metrics.items()]
        if metric_rows:
            parts.append(_section_table("Metrics", metric_rows))
        for note in res.notes:
            parts.append(f"<p>{html.escape(note)}</p>")
    parts.append("</body></html>")
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(parts), encoding="utf-8")
    return path
