"""The experiment report: HTML page, Markdown summary, CSV and JSON from an `Analysis`.

`build_report` computes the `Analysis` of a
results file and writes

* ``report.html``: the page, styled by ``report.css`` and showing the PNG files of
  ``figures/`` (all three next to each other: keep the folder together),
* ``report.md``: a Markdown summary (figures linked from ``figures/``),
* ``results.jsonl`` (the raw rows, copied if they live elsewhere) and ``results.csv``
  (one flat line per well-formed episode, vocabulary column names, no time series),
* ``analysis.json``: the analysis as JSON (with ``schema_version``).

Every claim the results can test is scored under each controller mode side by side; the
claims without any matching cell (a custom sweep of other objects) are named in one line, not
tabulated as ``untested``. A run too small to decide any cell (fewer episodes per cell than a
cell needs to clear the 95 % bounds) gets a banner saying so. The page says how many lines of
the results file were unreadable and how many rows were malformed (both are skipped), and
which versions of the package, planner, scenario and MuJoCo wrote the rows.
"""

from __future__ import annotations

import csv
import datetime as _dt
import html
import math
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._json import SCHEMA_VERSION, dumps, plain
from .._result import ResultMixin
from ..config import EPISODE_DEFAULTS
from .analysis import Analysis, EpsRow, analyze
from .claims import FAILURE_RATE, SUCCESS_RATE, Cell, ClaimVerdict, Verdict, wilson_interval
from .figures import draw_figures, label_for
from .rows import as_mapping, display_name, eps_text, fmt, valid_episodes
from .sweep import ResultSet, load_results

__all__ = ["Report", "build_report", "analyze", "verdict_lines", "counts_text", "success_text",
           "CSV_COLUMNS"]

#: columns of ``results.csv`` (project vocabulary)
CSV_COLUMNS = ("key", "status", "label", "shape_spec", "planar_mode", "controller",
               "robot_count", "period", "noise", "seed", "outcome", "success", "escape_kind",
               "max_formation_error", "mean_formation_error", "eps_star", "sim_seconds",
               "wall_seconds", "error")

#: the page's one stylesheet (written as ``report.css``); verdict colours are Okabe-Ito
#: (colour-blind safe) and every badge also says its verdict in words
STYLESHEET = """\
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 1150px;
       margin: auto; padding: 1em 1.5em; line-height: 1.45; color: #1a1a1a; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.8em;
     border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.6em 0; }
td, th { border: 1px solid #bbb; padding: 3px 7px; font-size: 13px; vertical-align: top; }
th { background: #eee; }
small { color: #333; }
.v { font-weight: bold; padding: 2px 6px; border-radius: 3px; white-space: nowrap; }
.v-confirmed { background: #0072B2; color: white; }
.v-refuted { background: #D55E00; color: white; }
.v-consistent { background: #56B4E9; color: black; }
.v-not-enough-data { background: #F0E442; color: black; }
.v-untested { background: #7F7F7F; color: white; }
.banner { background: #FFF4D6; border-left: 6px solid #E69F00; padding: 0.6em 1em;
          margin: 1em 0; }
.note { background: #EAF4FB; border-left: 6px solid #56B4E9; padding: 0.6em 1em; }
figure { margin: 1em 0; } img { max-width: 100%; height: auto; }
figcaption { font-size: 13px; color: #444; }
"""


@dataclass(frozen=True)
class Report(ResultMixin):
    """Files written by `build_report` and the analysis behind them."""

    html_path: str
    markdown_path: str
    results_path: str
    csv_path: str
    figures: tuple[str, ...]
    analysis: Analysis

    def __repr__(self) -> str:
        return f"Report({self.html_path!r}, {len(self.figures)} figures)"

    def to_json(self) -> dict[str, Any]:
        """Paths and the analysis, with ``schema_version``."""
        return {"schema_version": SCHEMA_VERSION, "html": self.html_path,
                "markdown": self.markdown_path, "results": self.results_path,
                "csv": self.csv_path, "figures": list(self.figures),
                "analysis": self.analysis.to_json()}

    def plot(self, ax: Any = None, **kw: Any) -> Any:
        """Draw the success-rate figure of the analysis."""
        return self.analysis.plot(ax=ax, **kw)


def build_report(results: ResultSet | str | os.PathLike, out_dir: str | os.PathLike | None = None,
                 *, figures: bool = True, success_rate: float = SUCCESS_RATE,
                 failure_rate: float = FAILURE_RATE) -> Report:
    """Write the HTML page, the Markdown summary and the raw results to ``out_dir``.

    Parameters
    ----------
    results : ResultSet or path
    out_dir : path, optional
        Default: the folder of the results file.
    figures : bool
        Draw the figures (off: tables and verdicts only, much faster).
    success_rate, failure_rate : float
        Bounds the 95 % Wilson interval of a cell must clear to succeed / fail.

    Returns
    -------
    Report
    """
    rs = results if isinstance(results, ResultSet) else load_results(results)
    out = Path(out_dir) if out_dir is not None else Path(rs.path).parent
    out.mkdir(parents=True, exist_ok=True)
    a = analyze(rs, success_rate, failure_rate)
    cfg = as_mapping(rs.config)
    defaults = as_mapping(cfg.get("defaults"))
    mode = EPISODE_DEFAULTS.get(defaults, "planar_mode")
    height = float(EPISODE_DEFAULTS.get(defaults, "robot_height"))

    res_copy = out / "results.jsonl"
    if Path(rs.path).resolve() != res_copy.resolve():
        shutil.copyfile(rs.path, res_copy)
    csv_path = out / "results.csv"
    flat, _ = valid_episodes(rs.episodes)
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
        w.writeheader()
        w.writerows(plain(f) for f in flat)
    (out / "analysis.json").write_text(dumps(a.to_json(), indent=1) + "\n", encoding="utf-8")

    figs = draw_figures(rs, a, a.robot_radius, mode, height) if figures else []
    fig_paths = []
    if figs:
        (out / "figures").mkdir(exist_ok=True)
        for _, _, png, name in figs:
            (out / "figures" / name).write_bytes(png)
            fig_paths.append(os.fspath(out / "figures" / name))
    (out / "report.css").write_text(STYLESHEET, encoding="utf-8")
    html_path = out / "report.html"
    html_path.write_text(_html(a, rs, figs, defaults), encoding="utf-8")
    md_path = out / "report.md"
    md_path.write_text(_markdown(a, rs, figs, defaults), encoding="utf-8")
    return Report(html_path=os.fspath(html_path), markdown_path=os.fspath(md_path),
                  results_path=os.fspath(res_copy), csv_path=os.fspath(csv_path),
                  figures=tuple(fig_paths), analysis=a)


# --------------------------------------------------------------------------- shared text


def _esc(v: Any) -> str:
    return html.escape(v if isinstance(v, str) else fmt(v))


def success_text(c: Cell | None) -> str:
    """``"9/10 (90%; 95% CI 60%-98%)"``; ``"-"`` without data."""
    if c is None:
        return "-"
    if c.n == 0:
        return f"errors {c.errors}" if c.errors else "-"
    lo, hi = c.interval
    extra = f", {c.errors} err" if c.errors else ""
    esc = ""
    if c.escape_kinds:
        esc = "; escapes " + ", ".join(f"{n} {k}" for k, n in c.escape_kinds)
    return f"{c.successes}/{c.n} ({c.successes / c.n:.0%}; 95% CI {lo:.0%}-{hi:.0%}{extra}{esc})"


def counts_text(a: Analysis, source: str) -> str:
    """Write the first sentence of the report: what the file holds, what was skipped."""
    c = a.counts
    text = (f"From {source}: {c['episodes']} episodes ({c['ok']} finished, {c['errors']} "
            f"error rows), {c['plans']} plans. Skipped: {c['skipped_lines']} unreadable "
            f"line(s) (truncated or not JSON), {c['skipped_rows']} malformed row(s)"
            + (f" and {c['duplicate_rows']} duplicate row(s)" if c.get("duplicate_rows")
               else "") + ".")
    versions = "; ".join(f"{v} ({n} rows)" for v, n in a.versions.items())
    return text + (f" Versions in the file: {versions}." if versions else "")


def verdict_lines(a: Analysis) -> list[str]:
    """One text line per claim: its verdict under each controller side by side.

    Examples
    --------
    ``"box-all-periods: virtual confirmed | leader consistent -- The box (a) ..."``
    """
    lines = []
    for cid, by in _by_claim(a):
        v0 = next(iter(by.values()))
        modes = " | ".join(f"{c or 'plans'} {v.verdict}" for c, v in by.items())
        lines.append(f"{cid}: {modes} -- {v0.claim.text}")
    return lines


def _by_claim(a: Analysis, tested: bool | None = True
              ) -> list[tuple[str, dict[str | None, ClaimVerdict]]]:
    """Claims in order, each with its verdict per controller (``None``: plan claims).

    ``tested=True``: only the claims with data under some controller; ``False``: only those
    without any; ``None``: all.
    """
    order: dict[str, dict[str | None, ClaimVerdict]] = {}
    for v in a.verdicts:
        order.setdefault(v.claim.id, {})[v.controller] = v
    if tested is None:
        return list(order.items())
    return [(cid, by) for cid, by in order.items()
            if any(v.verdict != Verdict.UNTESTED for v in by.values()) == tested]


def untested_text(a: Analysis) -> str:
    """One sentence naming the claims the results have no cell for ("" if none)."""
    ids = [cid for cid, _ in _by_claim(a, tested=False)]
    if not ids:
        return ""
    return (f"Not tested by these results (no matching object, robot count, period and noise): "
            f"{len(ids)} claim(s), {', '.join(ids)}.")


def seeds_needed(success_rate: float = SUCCESS_RATE) -> int:
    """Least episodes a cell needs, all delivered, for its 95% Wilson bound to clear ``success_rate``.

    Examples
    --------
    >>> seeds_needed(0.6)
    6
    """
    n = 1
    while wilson_interval(n, n)[0] < success_rate and n < 10_000:
        n += 1
    return n


def reduced_text(a: Analysis) -> str:
    """Return the banner of a run too small to decide any cell ("" for a run that can)."""
    if not a.table:
        return ""
    most = max(c.n for c in a.table)
    need = seeds_needed(a.thresholds[0])
    if most >= need:
        return ""
    return (f"Reduced run: at most {most} episode(s) per cell. A cell needs {need} delivered "
            f"out of {need} for its 95% Wilson lower bound to reach {a.thresholds[0]:g}, so no "
            "episode claim of this run can be confirmed or refuted: the verdicts only say which "
            "way the data lean. The full experiment is `robocage experiment paper --seeds 10`.")


def _evidence_text(e: Mapping[str, Any]) -> str:
    if "expectation" in e:
        paper = "succeeds" if e["expect"] == "success" else "fails"
        here = ", ".join(f"k={c['robot_count']} {c['successes']}/{c['n']} (CI "
                         f"{c['interval95'][0]:.0%}-{c['interval95'][1]:.0%})"
                         for c in e["cells"]) or "no data"
        return f"{e['expectation']}: paper {paper}; here {here} -> {e['status']}"
    if "slope" in e:
        ci = e["slope_ci95"]
        ci_t = f" (95% CI {ci[0] * 1000:.3g} to {ci[1] * 1000:.3g})" if ci else ""
        slope = "-" if e["slope"] is None else f"{e['slope'] * 1000:.3g}"
        return (f"{e['shape_spec']} k={e['robot_count']}: slope {slope} mm/s{ci_t} over "
                f"{e['n']} episodes -> {e['status']}")
    if "paper" in e:
        return f"{e['shape_spec']}: paper {e['paper']}, certified {fmt(e['certified'])} ({e['status']})"
    return (f"{e['shape_spec']}: tau_max rule k={fmt(e['paper_rule_k'])}, certified "
            f"k={fmt(e['certified_k'])} ({e['status']})")


def _table_keys(a: Analysis) -> tuple[list[float], list[tuple], dict[tuple, Cell]]:
    periods = sorted({c.period for c in a.table})
    keys = sorted({(c.shape_spec, c.robot_count, c.noise, c.controller) for c in a.table})
    by = {(c.shape_spec, c.robot_count, c.noise, c.controller, c.period): c for c in a.table}
    return periods, keys, by


def _eps_of(a: Analysis, obj: str, k: int) -> str:
    for p in a.plans:
        if (p.get("shape_spec"), p.get("robot_count")) == (obj, k) and p.get("status") == "ok":
            return eps_text(p["eps_star"], p["eps_star_capped"], a.robot_radius)
    return "-"


def _eps_conclusion(a: Analysis) -> str:
    rows = [e for e in a.eps if e.eps_star is not None]
    if not rows:
        return "No plan tolerance in the results."
    within = sum(e.failed_within_eps for e in rows)
    proj = [e for e in rows if _is_projection(e.shape_spec)]
    own = [e for e in rows if not _is_projection(e.shape_spec)]
    planar = sum(e.planar_within_eps for e in own)
    keys = [k for e in own for k in e.failed_within_eps_keys]
    text = (f"{within} of {sum(e.failed for e in rows)} failed episode(s) stayed within eps*"
            + _projection_text(proj, within) +
            (f" Of the other failures, {sum(e.failed_within_eps for e in own)} stayed within "
             f"eps*{' (' + ', '.join(keys[:10]) + ')' if keys else ''}." if proj else
             (f" ({', '.join(keys[:10])})." if keys else "."))
            + f" {sum(e.delivered_beyond_eps for e in rows)} of "
            f"{sum(e.delivered for e in rows)} delivered episode(s) exceeded eps* (eps* is a "
            "sufficient bound: exceeding it need not break the cage). Only planar escapes "
            "(through a gap between robots) are what eps* is about: "
            f"{planar} of them stayed within eps*"
            + (" in the plans of the shape the robots touch" if proj else "")
            + (" (a finding to investigate: eps* is meant to be sufficient)" if planar else "")
            + "; other failures are listed by kind in the success table.")
    capped = sorted({f"{e.shape_spec} k={e.robot_count}" for e in rows if e.eps_star_capped})
    if capped:
        text += (f" eps* is >= {a.robot_radius:g} m (cap of the test) for {', '.join(capped)}: "
                 "the shrunk-radius test cannot go beyond the robot radius; it is not a "
                 "measured limit.")
    return text


def _is_projection(label: str) -> bool:
    return label.rstrip().endswith("[projection]")


def _projection_text(proj: Sequence[EpsRow], within: int) -> str:
    """Why the failures of plans made in projection mode do not test eps*."""
    n = sum(e.failed_within_eps for e in proj)
    if not proj or not n:
        return ""
    objs = sorted({e.shape_spec for e in proj})
    ball = any(o.startswith("paper:c") for o in objs)
    why = (" For the ball (radius 0.5 m) the projection is a 0.5 m disk, while robots 0.28 m "
           "tall touch it at their top rim, where its section has radius "
           "sqrt(0.5^2 - 0.22^2) = 0.449 m: the plan's robots stand up to 5 cm too far out "
           "from what they can touch, by design of the paper's method. This is why the paper "
           "found the ball hardest; the band plans of the same ball are the test of eps*."
           if ball else "")
    share = f"all {n}" if n == within else f"{n} of these {within}"
    return (f"; {share} are plans made in projection mode ({', '.join(objs)}):"
            " their eps* certifies the cage of the whole ground projection, which is larger "
            "than the section the robots can touch, so eps* does not bound those episodes and "
            "their failures are expected, not a finding." + why)


_EPS_COLS = ("shape_spec", "controller", "robot_count", "eps_star", "delivered", "failed",
             "escaped", "escaped_planar", "delivered_max_error", "failed_min_error",
             "failed_within_eps", "planar_within_eps", "delivered_beyond_eps", "best_threshold")
_EPS_HEAD = ("object", "controller", "k", "eps* (m)", "delivered", "failed", "escaped",
             "planar escapes", "max err delivered (m)", "min err failed (m)",
             "failed within eps*", "planar escapes within eps*", "delivered beyond eps*",
             "measured breaking point (m)")


def _eps_cells(e: EpsRow, radius: float) -> list[str]:
    d = e.to_json()
    d["eps_star"] = eps_text(e.eps_star, e.eps_star_capped, radius)
    return [d[c] if isinstance(d[c], str) else fmt(d[c]) for c in _EPS_COLS]


def _fig12_rows(a: Analysis) -> list[list[str]]:
    out = []
    for r in a.fig12:
        per = "; ".join(f"{p['period'] * 1000:.0f} ms: {p['max_error_mean'] * 1000:.1f}"
                        + (f"/{p['mean_error_mean'] * 1000:.1f}" if p["mean_error_mean"]
                           is not None else "") + f" mm (n={p['n']})" for p in r["periods"])
        ci = r["slope_ci95"]
        slope = ("-" if r["slope"] is None else f"{r['slope'] * 1000:.3g}"
                 + (f" [{ci[0] * 1000:.3g}, {ci[1] * 1000:.3g}]" if ci else ""))
        out.append([display_name(r["shape_spec"]), r["controller"], str(r["robot_count"]),
                    per, slope])
    return out


_FIG12_HEAD = ("object", "controller", "k", "max/mean formation error per period",
               "slope of max error (mm/s) [95% CI]")


# --------------------------------------------------------------------------- HTML


_TIP_HEAD = ["object", "prediction (quasi-static)", "critical slope, middle push (rad)",
             "critical slope, worst push (rad)", "tipped in the simulation", "agreement"]


def _slope_text(v: Any) -> str:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return "-"
    return "never" if v >= 0.5 * math.pi - 1e-12 else f"{v:.3f}"


def _tipping_rows(a: Analysis) -> list[list[str]]:
    return [[display_name(str(t["shape_spec"])), fmt(t["prediction"]), _slope_text(t["critical_slope"]),
             _slope_text(t["critical_slope_worst"]), f"{t['tipped']}/{t['episodes']}",
             str(t["agreement"])] for t in a.tipping]


def _tipping_findings(a: Analysis) -> list[str]:
    """One finding per object whose prediction the simulation contradicts (else one line)."""
    out = [f"Finding: {display_name(str(t['shape_spec']))}: {t['finding']}."
           for t in a.tipping if t.get("finding")]
    if out:
        return out
    checked = sum(1 for t in a.tipping if t["agreement"] in ("agrees", "consistent"))
    return [f"The tipping prediction agrees with the simulation for {checked} of "
            f"{len(a.tipping)} objects (``may tip`` is consistent with either outcome)."]


def _html_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    return ("<table><tr>" + "".join(f"<th>{_esc(h)}</th>" for h in head) + "</tr>"
            + "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>"
                      for r in rows) + "</table>")


def _badge(v: ClaimVerdict | None) -> str:
    if v is None:
        return "-"
    items = "<br>".join(_esc(_evidence_text(e)) for e in v.evidence)
    cls = "v-" + str(v.verdict).replace(" ", "-")
    return (f"<span class='v {cls}'>{v.verdict}</span><br><small>{items}<br>{_esc(v.note)}"
            "</small>")


def _html(a: Analysis, rs: ResultSet, figs: list, defaults: Mapping[str, Any]) -> str:
    ctls = list(a.controllers)
    now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    banner = reduced_text(a)
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             "<meta name='viewport' content='width=device-width, initial-scale=1'>"
             f"<title>{_esc(a.title)}</title><link rel='stylesheet' href='report.css'>"
             "</head><body>",
             f"<h1>{_esc(a.title)}</h1>",
             *([f"<p class='banner'><b>{_esc(banner.split(':', 1)[0])}:</b>"
                f"{_code(_esc(banner.split(':', 1)[1]))}</p>"] if banner else []),
             f"<p>Generated {now}. {_esc(counts_text(a, os.path.basename(rs.path)))}</p>",
             f"<p>Robots: radius {_esc(a.robot_radius)} m, height "
             f"{_esc(EPISODE_DEFAULTS.get(defaults, 'robot_height'))} m; planar mode "
             f"<b>{_esc(EPISODE_DEFAULTS.get(defaults, 'planar_mode'))}</b>; controller modes: "
             f"{_esc(', '.join(ctls))}. A cell <i>succeeds</i> when the 95% Wilson lower bound "
             f"of its success rate is &ge; {a.thresholds[0]:g} and <i>fails</i> when the upper "
             f"bound is &le; {a.thresholds[1]:g}; a claim is confirmed or refuted only then, "
             "otherwise it is consistent (the data lean the paper's way) or not enough data. "
             "eps* is the plan's certified tolerance (the cage holds with every robot radius "
             "shrunk by eps).</p>",
             "<h2>The paper's claims, per controller</h2><table><tr><th>claim</th>"
             "<th>source</th>" + "".join(f"<th>{_esc(c)}</th>" for c in ctls) + "</tr>"]
    for cid, by in _by_claim(a):
        v0 = next(iter(by.values()))
        if None in by:
            cols = f"<td colspan='{len(ctls)}'>{_badge(by[None])} (plans; no controller)</td>"
        else:
            cols = "".join(f"<td>{_badge(by.get(c))}</td>" for c in ctls)
        parts.append(f"<tr><td id='{_esc(cid)}'>{_esc(v0.claim.text)}</td>"
                     f"<td>{_esc(v0.claim.source)}</td>{cols}</tr>")
    parts.append("</table>")
    if untested_text(a):
        parts.append(f"<p>{_esc(untested_text(a))}</p>")
    periods, keys, by_cell = _table_keys(a)
    parts.append("<h2>Success rate (object x robots x controller x control period)</h2>")
    parts.append(_html_table(
        ["object", "robots", "noise (m)", "controller", "eps* (m)"]
        + [f"{p * 1000:.0f} ms" for p in periods],
        [[display_name(o), f"{k} ({label_for(o, k, a.least_k)})" if label_for(o, k, a.least_k)
          else str(k), fmt(nz), ctl, _eps_of(a, o, k)]
         + [success_text(by_cell.get((o, k, nz, ctl, p))) for p in periods]
         for o, k, nz, ctl in keys]) if keys else "<p>No finished episodes.</p>")
    parts += _fig_html(figs, "table")
    parts.append("<h2>Formation error against the control period (Fig. 12)</h2>")
    parts.append(_html_table(_FIG12_HEAD, _fig12_rows(a)) if a.fig12 else
                 "<p>No delivered episode with a formation error.</p>")
    parts += _fig_html(figs, "fig12")
    parts.append("<h2>Plans</h2>" + _html_table(
        ["object", "request", "k", "verdict", "tau_max (m)", "e_t (m)", "eps* (m)",
         "planning (s)", "error"],
        [[fmt(p["shape_spec"]), fmt(p["request"]), fmt(p["robot_count"]), fmt(p["verdict"]),
          fmt(p["tau_max"]), fmt(p["e_t"]),
          eps_text(p["eps_star"], p["eps_star_capped"], a.robot_radius),
          fmt(p["plan_seconds"]), fmt(p["error"])] for p in a.plans]))
    parts += _fig_html(figs, "plans")
    parts.append("<h2>Does eps* predict the breaking point?</h2>"
                 + _html_table(_EPS_HEAD, [_eps_cells(e, a.robot_radius) for e in a.eps])
                 + f"<p class='note'>{_esc(_eps_conclusion(a))}</p>")
    parts += _fig_html(figs, "eps")
    if a.tipping:
        parts.append("<h2>Tipping: prediction against the simulation</h2>"
                     + _html_table(_TIP_HEAD, _tipping_rows(a))
                     + "".join(f"<p class='note'>{_esc(t)}</p>" for t in _tipping_findings(a)))
        parts += _fig_html(figs, "tipping")
    parts.append("<h2>Inter-robot distances (like the paper's Figs. 10-14)</h2>")
    parts += _fig_html(figs, "distances") or ["<p>No time series in the results.</p>"]
    if a.heatmap:
        parts.append(f"<h2>Beyond the paper: success over period x noise for "
                     f"{_esc(a.heatmap['shape_spec'])}</h2>")
        parts += _fig_html(figs, "heatmap")
    if a.errors or a.skipped:
        parts.append(f"<h2>Error rows ({len(a.errors)}) and skipped rows "
                     f"({a.counts['skipped_rows']})</h2>" + _html_table(
                         ["row", "message"],
                         [[fmt(e["key"]), fmt(e["error"])] for e in a.errors[:200]]
                         + [[fmt(s["key"]), s["reason"]] for s in a.skipped]))
    parts.append("<h2>Raw results</h2><p><code>results.jsonl</code> (all rows), "
                 "<code>results.csv</code> (one line per episode), <code>analysis.json</code>"
                 " (every number of this page).</p></body></html>")
    return "\n".join(parts)


def _code(escaped: str) -> str:
    """`` `text` `` -> ``<code>text</code>`` in already escaped HTML."""
    import re

    return re.sub(r"`([^`]+)`", r"<code>\1</code>", escaped)


def _fig_html(figs: list, section: str) -> list[str]:
    """``<figure>`` elements showing ``figures/NAME`` (written next to the page)."""
    return [f"<figure><img alt='{_esc(cap)}' src='figures/{_esc(name)}' loading='lazy'>"
            f"<figcaption>{_esc(cap)}</figcaption></figure>"
            for sec, cap, _png, name in figs if sec == section]


# --------------------------------------------------------------------------- Markdown


def _md_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def cell(x: str) -> str:
        return x.replace("|", "\\|")

    return (["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
            + ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows])


def _markdown(a: Analysis, rs: ResultSet, figs: list, defaults: Mapping[str, Any]) -> str:
    ctls = list(a.controllers)
    banner = reduced_text(a)
    lines = [f"# {a.title}", "", *([f"> **{banner.split(':', 1)[0]}:**{banner.split(':', 1)[1]}",
                                    ""] if banner else []),
             counts_text(a, f"`{os.path.basename(rs.path)}`"), "",
             f"Planar mode: {defaults.get('planar_mode', 'band')}. Controller modes: "
             f"{', '.join(ctls)}. A cell succeeds when the 95% Wilson lower bound of its "
             f"success rate is >= {a.thresholds[0]:g} and fails when the upper bound is <= "
             f"{a.thresholds[1]:g}; only then is a claim confirmed or refuted.", "",
             "## Claims", ""]
    rows = []
    for _, by in _by_claim(a):
        v0 = next(iter(by.values()))
        if None in by:
            cols = [f"**{by[None].verdict}** (plans)"] + [""] * (len(ctls) - 1)
        else:
            cols = [f"**{by[c].verdict}**" if c in by else "-" for c in ctls]
        ev = "; ".join(f"[{v.controller or 'plans'}] " + "; ".join(
            _evidence_text(e) for e in v.evidence) for v in by.values())
        rows.append([f"{v0.claim.text} ({v0.claim.source})", *cols, ev])
    lines += _md_table(["claim", *ctls, "evidence"], rows)
    if untested_text(a):
        lines += ["", untested_text(a)]
    periods, keys, by_cell = _table_keys(a)
    lines += ["", "## Success rate", ""]
    lines += _md_table(["object", "robots", "noise (m)", "controller", "eps* (m)"]
                       + [f"{p * 1000:.0f} ms" for p in periods],
                       [[display_name(o), str(k), fmt(nz), ctl, _eps_of(a, o, k)]
                        + [success_text(by_cell.get((o, k, nz, ctl, p))) for p in periods]
                        for o, k, nz, ctl in keys])
    lines += ["", "## Formation error against the control period (Fig. 12)", ""]
    lines += _md_table(_FIG12_HEAD, _fig12_rows(a))
    lines += ["", "## eps* against the measured max formation error", ""]
    lines += _md_table(_EPS_HEAD, [_eps_cells(e, a.robot_radius) for e in a.eps])
    lines += ["", _eps_conclusion(a), ""]
    if a.tipping:
        lines += ["## Tipping: prediction against the simulation", ""]
        lines += _md_table(_TIP_HEAD, _tipping_rows(a))
        lines += ["", *_tipping_findings(a), ""]
    if a.errors or a.skipped:
        lines += [f"## Error rows ({len(a.errors)}) and skipped rows "
                  f"({a.counts['skipped_rows']})", ""]
        lines += [f"- `{e['key']}`: {e['error']}" for e in a.errors[:50]]
        lines += [f"- `{s['key']}`: {s['reason']}" for s in a.skipped]
        lines.append("")
    if figs:
        lines += ["## Figures", ""] + [f"- [{cap}](figures/{name})" for _, cap, _, name in figs]
    lines += ["", "Raw results: `results.jsonl`, `results.csv`, `analysis.json`.", ""]
    return "\n".join(lines)
