"""Tables (Markdown, CSV) and the self-contained HTML report of an imaging result, as text.

Rendering only: :mod:`palpate.app.image` writes them to disk.

Table I follows the paper's layout: one row per quantity, one column per scenario,
cells ``MSTD (Err, %)`` with Err against the tip sensor (T). Further tables give the
means, the errors against the ground truth (which the paper could not have) and the
two-run ``k*`` / surface estimates per scenario pair.
"""

from __future__ import annotations

import base64
import html
import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..imaging import ImagingCore, TableRow

if TYPE_CHECKING:  # pragma: no cover
    from ..imaging.result import ImagingResult

__all__ = ["table1_markdown", "table1_csv", "pairs_csv", "render_report", "placeholder_html",
           "failure_html", "fmt"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;
max-width:1200px;color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}
.warn{background:#fff4e5;border-left:4px solid #f0a020;padding:.5em 1em}
.ok{color:#15803d}.bad{color:#b91c1c}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#555}
code,pre{background:#f6f6f6;padding:.1em .3em}
.answer{font-size:1.15em;background:#f1f5f9;border-left:4px solid #64748b;padding:.6em 1em}
.answer.ok{border-left-color:#15803d;color:#222}
"""


def fmt(v: float | None, unit: str = "", digits: int = 3) -> str:
    """Format a value with its unit (m shown as mm); NaN/None as an en dash."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if unit == "m":
        v, unit = v * 1e3, "mm"
    s = f"{v:.{digits}g}"
    return f"{s} {unit}".strip()


def _display_unit(unit: str) -> str:
    return "mm" if unit == "m" else unit


def _scenarios(rows: list[TableRow]) -> list[str]:
    return list(dict.fromkeys(r.scenario for r in rows))


def _grid(rows: list[TableRow], cell) -> tuple[list[str], list[list[str]]]:
    scen = _scenarios(rows)
    quants = list(dict.fromkeys((r.group, r.quantity, r.unit) for r in rows))
    body = []
    for g, q, u in quants:
        line = [g, f"{q} [{_display_unit(u)}]"]
        for sc in scen:
            r = next((r for r in rows if r.quantity == q and r.scenario == sc), None)
            line.append(cell(r) if r is not None else "–")
        body.append(line)
    return ["", "quantity"] + scen, body


def _cell_mstd(r: TableRow) -> str:
    st = r.stat
    s = fmt(st.MSTD, r.unit).rsplit(" ", 1)[0] if math.isfinite(st.MSTD) else "–"
    if math.isfinite(st.err_T):
        s += f" ({fmt(st.err_T, r.unit).rsplit(' ', 1)[0]}, {st.pct_T:.1f} %)"
    return s


def _cell_mean(r: TableRow) -> str:
    return fmt(r.stat.M, r.unit).rsplit(" ", 1)[0] if math.isfinite(r.stat.M) else "–"


def _cell_truth(r: TableRow) -> str:
    st = r.stat
    if not math.isfinite(st.err_true):
        return "–"
    return f"{fmt(st.err_true, r.unit).rsplit(' ', 1)[0]} ({st.pct_true:.1f} %)"


def _cell_pair(r: TableRow) -> str:
    st = r.stat
    u = r.unit
    num = lambda v: fmt(v, u).rsplit(" ", 1)[0]  # noqa: E731
    s = f"{num(st.M)} ± {num(st.MSTD)}"
    if math.isfinite(st.err_T):
        s += f" (T: {num(st.err_T)}, {st.pct_T:.1f} %)"
    if math.isfinite(st.err_true):
        s += f" [true: {num(st.err_true)}, {st.pct_true:.1f} %]"
    return s


def _md(header: list[str], body: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(out)


def table1_markdown(core: ImagingCore) -> str:
    """Table I and its companions as Markdown (values with units)."""
    parts = ["# Table I — stiffness imaging statistics", "",
             "MSTD: std over repeated runs at each y_t, then mean over y_t. Err: mean |B − T| "
             "over y_t; % = Err / mean |T| (docs/model.md §9). Lengths in mm.", "",
             "## MSTD (Err vs tip sensor T, %)", "", _md(*_grid(core.table, _cell_mstd)), "",
             "## Mean M", "", _md(*_grid(core.table, _cell_mean)), ""]
    if any(math.isfinite(r.stat.err_true) for r in core.table):
        parts += ["## Error against the ground truth: Err (%)", "",
                  _md(*_grid(core.table, _cell_truth)), ""]
    if core.pair_table:
        parts += ["## Two-run estimates k*, e per scenario pair: M ± MSTD (Err vs T) "
                  "[Err vs truth]", "", _md(*_grid(core.pair_table, _cell_pair)), ""]
    return "\n".join(parts)


def _rows_csv(rows: list[TableRow]) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["group", "quantity", "unit", "scenario", "M", "MSTD", "Err_vs_T", "pct_vs_T",
                "Err_vs_truth", "pct_vs_truth", "n_runs", "n_points"])
    for r in rows:
        st = r.stat
        vals = [st.M, st.MSTD, st.err_T, st.pct_T, st.err_true, st.pct_true]
        w.writerow([r.group, r.quantity, r.unit, r.scenario]
                   + ["" if not math.isfinite(v) else f"{v:.6g}" for v in vals]
                   + [st.n_runs, st.n_points])
    return buf.getvalue()


def table1_csv(rows: list[TableRow]) -> str:
    """Table I in long form, SI units (column ``unit``)."""
    return _rows_csv(rows)


def pairs_csv(rows: list[TableRow]) -> str:
    """The k*, e table in long form, SI units."""
    return _rows_csv(rows)


# ----------------------------------------------------------------------------------
# HTML


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head>"
            f"<body>{body}</body></html>\n")


def placeholder_html(manifest: str) -> str:
    """The report written first: it says that the imaging has not finished."""
    return _page("palpate imaging — INCOMPLETE", (
        "<h1>palpate imaging — INCOMPLETE</h1><p class='warn'>The imaging of "
        f"<code>{html.escape(manifest)}</code> started at {time.strftime('%Y-%m-%d %H:%M:%S')} "
        "and has not finished (or was interrupted). This page is replaced by the full report "
        "when it completes; files in this directory may be partial.</p>"))


def failure_html(manifest: str, err: BaseException) -> str:
    """The report written when the imaging fails: the error, nothing that looks finished."""
    return _page("palpate imaging — FAILED", (
        "<h1>palpate imaging — FAILED</h1><p class='warn'>The imaging of "
        f"<code>{html.escape(manifest)}</code> failed at {time.strftime('%Y-%m-%d %H:%M:%S')}:"
        f"</p><pre>{html.escape(type(err).__name__)}: {html.escape(str(err))}</pre>"
        "<p>Files in this directory may be partial or from an earlier run.</p>"))


def _html_table(header: list[str], body: list[list[str]]) -> str:
    th = "".join(f"<th class='l'>{html.escape(h)}</th>" if i < 2 else f"<th>{html.escape(h)}</th>"
                 for i, h in enumerate(header))
    rows = "".join("<tr>" + "".join(
        f"<td class='l'>{html.escape(c)}</td>" if i < 2 else f"<td>{html.escape(c)}</td>"
        for i, c in enumerate(r)) + "</tr>" for r in body)
    return f"<table><tr>{th}</tr>{rows}</table>"


def _kv(rows: list[tuple[str, str]]) -> str:
    return "<table>" + "".join(f"<tr><th class='l'>{html.escape(k)}</th><td class='l'>"
                               f"{html.escape(v)}</td></tr>" for k, v in rows) + "</table>"


_CAPTIONS = {
    "fig4_raw_run": "Fig. 4 counterpart: a raw run — pressures, base and tip readings; the "
                    "detected contact onset and transient are shaded.",
    "fig6_tip_force": "Fig. 6 counterpart: tip force estimated from the base readings (B) vs "
                      "the tip sensor (T) and the truth, and the errors.",
    "fig7_stiffness": "Fig. 7 counterpart: flat-surface stiffness k_y, k_z from B and T, and "
                      "their difference.",
    "fig8_error_analysis": "Fig. 8 counterpart: indentation, k_z per scenario; k* and the "
                           "surface e per pair with ±MSTD bands; the rigid probe.",
    "fig9_surface_3d": "Fig. 9 counterpart: the estimated 3D surface coloured by stiffness, one "
                       "ribbon per pass lane, continuum probe (B, T) vs rigid probe (R). Grey floor: "
                       "no k* or e there (over the nodule the scenarios' tips are pushed apart in "
                       "x_t, so no two runs touched the same point); the legend gives the shares.",
    "fig_coef_map": "The hump-proof channel: the Hertz contact coefficient C and surface e fitted "
                    "across the scenarios' depths in every map cell, and the matched filter's "
                    "residual Z with its candidates and the decision (docs/imaging.md).",
    "fig_maps": "Maps over (x_t, y_t): k_z, k_y and the surface e of the continuum probe (base "
                "sensor B, tip sensor T), the rigid probe and the simulator's truth, each row "
                "on one colour scale; detected nodule (magenta cross, extent box) and true "
                "nodule (red ring).",
}


def _figure_html(name: str, paths: list[Path], out_dir: Path, embed: bool) -> str:
    png = next((p for p in paths if p.suffix == ".png"), None)
    links = " ".join(f"<a href='{html.escape(str(p.relative_to(out_dir)))}'>{p.suffix[1:]}</a>"
                     for p in paths)
    if png is None:
        img = ""
    elif embed:
        data = base64.b64encode(png.read_bytes()).decode("ascii")
        img = f"<img alt='{html.escape(name)}' src='data:image/png;base64,{data}'>"
    else:
        img = f"<img alt='{html.escape(name)}' src='{html.escape(str(png.relative_to(out_dir)))}'>"
    cap = html.escape(_CAPTIONS.get(name, name))
    return f"<figure>{img}<figcaption>{cap} ({links})</figcaption></figure>"


def _headline(res: ImagingResult) -> str:
    m = res.core.metrics.to_dict()
    rows = []
    for sc, d in (m.get("tip_force_error_pct") or {}).items():
        rows.append((f"tip force error B vs truth, {sc}",
                     f"{fmt(d.get('norm'), '%')} (|F|); fy {fmt(d.get('fy'), '%')}, "
                     f"fz {fmt(d.get('fz'), '%')}"))
    for sc, d in (m.get("tip_force_error_pct_vs_T") or {}).items():
        rows.append((f"tip force error B vs T, {sc}",
                     f"{fmt(d.get('norm'), '%')} (|F|); fy {fmt(d.get('fy'), '%')}, "
                     f"fz {fmt(d.get('fz'), '%')}"))
    se = m.get("surface_error_mm") or {}
    if se:
        rows.append(("surface error vs truth (map)", fmt(se.get("map"), "mm")))
        for k, v in (se.get("pairs") or {}).items():
            rows.append((f"surface error vs truth, {k}", fmt(v, "mm")))
    for key, lab in (("kz_error_pct", "k_z"), ("ky_error_pct", "k_y")):
        d = m.get(key) or {}
        if d:
            rows.append((f"{lab} map error vs truth ({d.get('map_kind')})", fmt(d.get("map"), "%")))
            rows.append((f"{lab} flat-surface map error vs truth", fmt(d.get("flat_map"), "%")))
            if d.get("rigid_map") is not None and math.isfinite(d.get("rigid_map", math.nan)):
                rows.append((f"{lab} rigid-probe map error vs truth", fmt(d.get("rigid_map"), "%")))
    ne = m.get("nodule_error_mm")
    rows.append(("nodule centre error", fmt(ne, "mm") if ne is not None else "–"))
    ex = m.get("excluded_samples", {})
    rows.append(("samples excluded", f"sim_status ≠ 0: {ex.get('sim_status', 0)}, estimator "
                 f"status ≠ 0: {ex.get('est_status', 0)}, non-finite: {ex.get('non_finite', 0)}, "
                 f"trimmed (approach/transient/end): {ex.get('trimmed', 0)} of "
                 f"{ex.get('samples', 0)}"))
    return _kv(rows)


def _nodule_html(res: ImagingResult) -> str:
    n = res.core.nodule
    tn = res.core.true_nodule
    rows = [("detected", "yes" if n.detected else "no"), ("reason", n.reason),
            ("map used", n.map_name)]
    if n.detected:
        rows += [("centre (x_t, y_t)", f"({fmt(n.centre[0], 'm')}, {fmt(n.centre[1], 'm')})"),
                 ("extent (x, y), FWHM", f"({fmt(n.extent[0], 'm') if n.extent[0] else '– (one pass)'}, "
                  f"{fmt(n.extent[1], 'm')})"),
                 ("confidence", f"{n.confidence:.2f}")]
        if n.ky_lead is not None:
            rows.append(("k_y peak before the k_z centre (paper §III)",
                         f"{fmt(n.ky_lead, 'm')} — "
                         + ("the paper's finding holds" if n.ky_precedes else "not as the paper found")))
    else:
        rows.append(("confidence", f"{n.confidence:.2f}"))
    rows += [("background / noise", f"{fmt(n.background, 'N/m')} / {fmt(n.noise, 'N/m')}"),
             ("peak contrast", f"{fmt(100 * n.contrast, '%') if math.isfinite(n.contrast) else '–'}"
              f" ({n.z:.1f} σ)" if math.isfinite(n.z) else "–")]
    if tn is not None:
        rows.append(("true nodule (manifest)", f"({fmt(tn[0], 'm')}, {fmt(tn[1], 'm')})"))
        ne = res.core.metrics.nodule_error_mm
        if ne is not None:
            rows.append(("centre error", fmt(ne, "mm")))
    m = res.core.metrics.to_dict()
    labels = {"nodule_B": "continuum probe, base sensor (B)",
              "nodule_T": "continuum probe, tip sensor (T, reference)",
              "nodule_R": "rigid probe (R)",
              "nodule_ideal_sensors": "continuum probe with ideal sensors (truth maps)"}
    for key, lab in labels.items():
        d = m.get(key)
        if not d:
            continue
        txt = ("detected at (" + ", ".join(fmt(v, "m") for v in d["centre_m"]) + ")"
               + (f", error {fmt(d['error_mm'], 'mm')}" if d.get("error_mm") is not None else "")
               + f", confidence {d['confidence']:.2f}" if d["detected"] else "not detected")
        rows.append((f"by probe: {lab}", f"{txt} — {d['reason']}"))
    return _kv(rows)


def _lane(p) -> float:
    """The phantom line x_t a run follows [m]: the manifest's ``line_x``, else the median x_t
    of its profile (the same rule as the pass grouping); not ``pass_x``, the frame offset."""
    if p.run.line_x is not None:
        return float(p.run.line_x)
    xs = np.asarray(p.channels.get("x", []), dtype=float)
    xs = xs[np.isfinite(xs)]
    return float(np.median(xs)) if xs.size else float(p.run.pass_x)


def _runs_html(res: ImagingResult) -> str:
    head = ["file", "scenario", "repeat", "probe", "lane x_t", "used", "contact window",
            "tare", "excluded (sim / est / NaN)", "y_t range"]
    body = []
    for p in res.core.runs:
        e = p.n_excluded
        yr = (f"{fmt(p.y_range[0], 'm')} – {fmt(p.y_range[1], 'm')}"
              if math.isfinite(p.y_range[0]) else "–")
        body.append([p.run.name, p.run.scenario, str(p.run.repeat), p.run.probe,
                     fmt(_lane(p), "m"), "yes" if p.used else "no", p.window.note,
                     p.run.tare_note or "–",
                     f"{e.get('sim_status', 0)} / {e.get('est_status', 0)} / "
                     f"{e.get('non_finite', 0)}", yr])
    return _html_table(head, body)


_PROBE_WORDS = {"B": "the continuum probe, from its base sensor (B, the paper's method)",
                "T": "the continuum probe, from its tip sensor (T, a reference)",
                "R": "the rigid probe (R)"}


def _mm2(c) -> str:
    return f"({1e3 * c[0]:.1f}, {1e3 * c[1]:.1f}) mm"


def _answer_html(res: ImagingResult) -> str:
    """The answer first: was a nodule found, where, by which probe, how sure."""
    core = res.core
    m = core.metrics
    n = core.nodule
    rows = []
    b, r = m.probes.get("B"), m.probes.get("R")

    def found(d) -> str:
        return ((f"found at {_mm2(d.centre_m)}" + (f", {fmt(d.error_mm, 'mm')} from the true centre"
                                                   if d.error_mm is not None else "")
                 + f", confidence {d.confidence:.2f}") if d.detected else "not found")

    # the project's point is the continuum probe: its own finding leads, the rigid probe
    # (the paper's reference) is the comparison
    if b is not None:
        if b.detected:
            how = ("the matched detection: contact coefficient and excess push"
                   if core.settings.detection.map == "matched" else "the paper's detection")
            head = (f"<p class='answer ok'><b>Nodule found by the continuum probe</b> (base sensor, "
                    f"scenarios I–III, {how}) at (x_t, y_t) = {_mm2(b.centre_m)}"
                    + (f", {fmt(b.error_mm, 'mm')} from the true centre" if b.error_mm is not None else "")
                    + f"; confidence {b.confidence:.2f}.</p>")
        else:
            head = ("<p class='answer'><b>The continuum probe found no nodule</b>: "
                    f"{html.escape(b.reason)}</p>")
        if r is not None:
            rows.append(("the rigid probe (the comparison)", f"{found(r)} — {r.reason}"))
        if n.detected:
            sig = (f"; centre σ (x, y) = ({1e3 * n.centre_sigma[0]:.1f}, {1e3 * n.centre_sigma[1]:.1f}) mm "
                   f"from a {n.centre_sigma_method}" if n.centre_sigma else "")
            rows.append(("the maps of every probe together", f"nodule at {_mm2(n.centre)} by "
                         f"{_PROBE_WORDS.get(m.nodule.probe, m.nodule.probe)}, maps {n.map_name}; "
                         f"confidence {n.confidence:.2f}{sig}"))
        else:
            rows.append(("the maps of every probe together", f"no nodule: {n.reason}"))
    elif n.detected:
        sig = (f"; centre σ (x, y) = ({1e3 * n.centre_sigma[0]:.1f}, "
               f"{1e3 * n.centre_sigma[1]:.1f}) mm from a {html.escape(n.centre_sigma_method)}"
               if n.centre_sigma else "")
        head = (f"<p class='answer ok'><b>Nodule found</b> at (x_t, y_t) = {_mm2(n.centre)} by "
                f"{_PROBE_WORDS.get(m.nodule.probe, m.nodule.probe)}, from the maps "
                f"<code>{html.escape(n.map_name)}</code>; confidence {n.confidence:.2f}"
                f"{sig}.</p>")
    else:
        head = ("<p class='answer'><b>No nodule found</b> by any probe: "
                f"{html.escape(n.reason)}</p>")
    if core.true_nodule is not None:
        rows.append(("true nodule (manifest)", _mm2(core.true_nodule)))
    pc = m.paper_comparison
    if pc is not None:
        def pct(v):
            return "–" if not math.isfinite(v) else f"{v:+.0f} %"
        rows.append(("the paper's Fig. 9 reading (rise over the soft tissue)",
                     f"continuum k_z {pct(pc.continuum_kz_rise_pct)} (paper +17 %), k_y "
                     f"{pct(pc.continuum_ky_rise_pct)} (+50 %); rigid k_z "
                     f"{pct(pc.rigid_kz_rise_pct)} (+100 %), k_y {pct(pc.rigid_ky_rise_pct)} "
                     f"(+100 %); k_y peak {fmt(1e-3 * pc.ky_lead_mm, 'm')} before k_z's; "
                     f"rigid/continuum k* {pc.kstar_ratio_rigid_continuum:.2g}× (≈ 10×)"))
    maps = res.figures.get("fig_maps")
    fig = ""
    if maps:
        try:
            fig = _figure_html("fig_maps", maps, res.out_dir, core.settings.output.embed)
        except OSError:
            fig = ""
    return head + _kv(rows) + fig


def render_report(res: ImagingResult) -> str:
    """The full self-contained ``index.html`` of an imaging result: the answer first,
    then warnings, headline numbers, Table I, the figures and the details."""
    core = res.core
    s = core.settings
    title = ("palpate stiffness imaging" if s.preset == "default" else
             f"palpate stiffness imaging — preset {s.preset} (docs/model.md §9 definitions)")
    defs = ("docs/model.md §9.1 (contact at the tip sphere's lowest point, Hertz surface, "
            "pressure offsets from the free air)" if s.preset == "default" else
            "docs/model.md §9 as the paper defines it (contact on the tip axis, linear "
            "surface formula, pressures as read)")
    links = "".join(f" <a href='{html.escape(href)}'>{html.escape(label)}</a>"
                    for label, href in res.links)
    parts = [f"<h1>{html.escape(title)}</h1>", "<h2>Answer</h2>", _answer_html(res),
             f"<p>Definitions: {html.escape(defs)}." + (f" See also:{links}." if links else "")
             + "</p><p>Experiment "
             f"<code>{html.escape(str(res.manifest_path or '') or 'manifest')}</code>; "
             f"{len(core.runs)} runs, {len(core.passes)} pass(es); surface plane h = "
             f"{fmt(core.surface_height, 'm')}; y_t grid "
             + (f"{fmt(core.grid[0], 'm')} – {fmt(core.grid[-1], 'm')} in {fmt(s.grid.step, 'm')} steps"
                if len(core.grid) else "empty")
             + f"; imaging took {res.elapsed_s:.1f} s; written "
             f"{time.strftime('%Y-%m-%d %H:%M:%S')}.</p>"]
    if res.warnings:
        items = "".join(f"<li>{html.escape(w)}</li>" for w in res.warnings.texts())
        parts.append(f"<h2>Warnings ({len(res.warnings)})</h2><details><summary>show the "
                     f"{len(res.warnings)} warnings</summary><div class='warn'><ul>{items}"
                     "</ul></div></details>")
    else:
        parts.append("<h2>Warnings</h2><p class='ok'>none</p>")
    parts += ["<h2>Headline numbers</h2>", _headline(res),
              "<h2>Nodule detection</h2>", _nodule_html(res)]
    parts += ["<h2>Table I — MSTD (Err vs tip sensor T, %)</h2>",
              "<p>MSTD: standard deviation over repeated runs at each y_t, then the mean over "
              "y_t; Err: mean |B − T| over y_t, % = Err / mean |T| (docs/model.md §9).</p>",
              _html_table(*_grid(core.table, _cell_mstd)),
              "<h3>Means M</h3>", _html_table(*_grid(core.table, _cell_mean))]
    if any(math.isfinite(r.stat.err_true) for r in core.table):
        parts += ["<h3>Error against the ground truth: Err (%)</h3>",
                  _html_table(*_grid(core.table, _cell_truth))]
    if core.pair_table:
        parts += ["<h2>Two-run stiffness k* and surface e</h2>",
                  "<p>k* = −ΔF_t/Δd between scenarios at the same y_t; e = d + F_tz/k*_z; "
                  "rigid probe (IV): least squares over its indentations. "
                  "Cells: M ± MSTD (Err vs T) [Err vs truth].</p>",
                  _html_table(*_grid(core.pair_table, _cell_pair))]
    if res.figures:
        parts.append("<h2>Figures</h2>")
        for name, paths in res.figures.items():
            if name == "fig_maps":
                continue  # shown with the answer
            try:
                parts.append(_figure_html(name, paths, res.out_dir, s.output.embed))
            except OSError as err:
                parts.append(f"<p class='warn'>figure {html.escape(name)} unreadable: "
                             f"{html.escape(str(err))}</p>")
    parts += ["<h2>Pre-processing per run</h2>",
              f"<p>Smoothing: {html.escape(s.smoothing.method)}, window {s.smoothing.window} samples "
              f"(centred, shrinking at the ends as Matlab <code>smooth</code>); resampled "
              f"linearly onto the y_t grid ({html.escape(s.grid.range)} of the runs' ranges). "
              "Contact onset from the pressure jump or force rise, transient until the "
              "pressures settle.</p>", _runs_html(res)]
    files = "".join(f"<li><a href='{html.escape(str(p.relative_to(res.out_dir)))}'>"
                    f"{html.escape(str(p.relative_to(res.out_dir)))}</a></li>"
                    for k, p in res.files.items() if k != "report" and not k.startswith("profile:"))
    parts += ["<h2>Files</h2>", f"<ul>{files}<li>profiles/ (one CSV per run, on the y_t grid)"
              "</li></ul>"]
    parts += ["<h2>Settings used</h2>", "<pre>" + html.escape(json.dumps(
        s.to_json_dict(), indent=2)) + "</pre>"]
    return _page(title, "".join(parts))
