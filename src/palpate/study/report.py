"""The HTML page of a study (a string; the caller writes it). Answer first, then detail."""

from __future__ import annotations

import html
from typing import Any

__all__ = ["render_study_html"]


def _pct(v, ci=None) -> str:
    if v is None:
        return "—"
    s = f"{100 * v:.0f} %"
    if ci:
        s += f" <small>({100 * ci[0]:.0f}–{100 * ci[1]:.0f})</small>"
    return s


def _mm(v) -> str:
    return "—" if v is None else f"{v:.2f} mm"


def _rows(s: dict[str, Any]) -> str:
    loc = s["localisation_error_mm"]
    sh = s["shallow"]
    a = "—" if s["auc"] is None else f"{s['auc']:.3f}"
    return (f"<td>{_pct(s['sensitivity'], s['sensitivity_ci95'])}</td>"
            f"<td>{_pct(s['specificity'], s['specificity_ci95'])}</td>"
            f"<td>{_pct(sh['sensitivity'], sh['sensitivity_ci95'])}</td>"
            f"<td>{a}</td>"
            f"<td>{_mm(loc['median'])}</td><td>{_mm(loc['p90'])}</td>"
            f"<td>{s['found']} / {s['with_nodule']}</td><td>{s['false_alarms']} / {s['without_nodule']}</td>")


def _issue17_html(hs: dict[str, Any], tw: dict[str, Any] | None) -> str:
    """The headline subset's sensitivity by pass offset and nearby hump, the second look's
    cost, and the null twins (empty for studies without these columns)."""
    parts = []

    def rows(items, label):
        return "".join(f"<tr><td>{label(b)}</td><td>{_pct(b['sensitivity'], b['sensitivity_ci95'])}"
                       f" <small>({b['found']}/{b['with_nodule']})</small></td></tr>" for b in items)

    if hs.get("by_pass_offset"):
        parts.append("<h2>Sensitivity by the nut's offset from the nearest pass</h2><table>"
                     "<tr><th>offset</th><th>sensitivity</th></tr>" + rows(
                         hs["by_pass_offset"], lambda b: f"{b['offset_mm'][0]:g}–{b['offset_mm'][1]:g} mm")
                     + "</table>")
    if hs.get("by_hump_near"):
        parts.append("<h2>Sensitivity with a hump within 7 mm</h2><table><tr><th>hump</th>"
                     "<th>sensitivity</th></tr>" + rows(
                         hs["by_hump_near"], lambda b: "yes" if b["hump_within_7mm"] else "no")
                     + "</table>")
    sl = hs.get("second_look")
    if sl:
        parts.append(f"<p>Second look: {sl['phantoms']} of {sl['of']} phantoms, {sl['extra_runs']} "
                     f"extra runs, {sl['extra_probing_s']:.0f} s of extra probing "
                     f"({sl['extra_probing_s_per_phantom']:.1f} s per phantom).</p>")
    if tw:
        z = tw["paired_z_min_median_max"]
        r = tw["paired_rise_pct_min_median_max"]
        sd = tw["sensitivity_detectable"]
        parts.append(
            f"<h2>Null twins</h2><p>{tw['twins']} nut phantoms, each with its twin (nut off). "
            + (f"Paired C rise {r[0]:.0f} / {r[1]:.0f} / {r[2]:.0f} % (min / median / max), "
               f"{z[0]:.1f} / {z[1]:.1f} / {z[2]:.1f} σ. " if z and r else "")
            + f"Detectable (≥ 5 σ and the tip over the nut): {tw['detectable']}; found among them "
            f"{sd['found']}/{sd['with_nodule']} ({_pct(sd['sensitivity'], sd['sensitivity_ci95'])}). "
            f"False alarms on the twins: {tw['twin_false_alarms']} of {tw['twins']}.</p>")
    return "".join(parts)


def render_study_html(summary: dict[str, Any], figures: dict[str, str], meta: dict[str, Any]) -> str:
    """The study page.

    Parameters
    ----------
    summary : :func:`palpate.study.summarise` output (plus ``elapsed_s``, ``workers``)
    figures : figure name -> path relative to the page
    meta : shown as the study's settings (seed, size, ...)
    """
    e = html.escape
    head = summary["headline_subset"]
    subs = summary["subsets"]
    table = "".join(f"<tr><th>{e(n)}</th>{_rows(s)}</tr>" for n, s in subs.items())
    hs = subs[head]
    answer = (f"On {summary['scored']} random phantoms (seed {meta.get('seed')}), the continuum "
              f"probe with scenarios {e(head)} found {hs['found']} of {hs['with_nodule']} nodules "
              f"(sensitivity {_pct(hs['sensitivity'])}; {_pct(hs['shallow']['sensitivity'])} for "
              f"nodules ≤ {hs['shallow']['max_depth_mm']:g} mm deep) and raised "
              f"{hs['false_alarms']} false alarm(s) on {hs['without_nodule']} phantoms without one "
              f"(specificity {_pct(hs['specificity'])}). Median localisation error "
              f"{_mm(hs['localisation_error_mm']['median'])}.")
    depth = "".join(
        f"<tr><td>{b['depth_mm'][0]:g}–{b['depth_mm'][1]:g} mm</td>"
        + "".join(f"<td>{_pct(subs[n]['by_depth'][i]['sensitivity'])} "
                  f"<small>({subs[n]['by_depth'][i]['found']}/{subs[n]['by_depth'][i]['with_nodule']})</small></td>"
                  for n in subs) + "</tr>" for i, b in enumerate(hs["by_depth"]))
    size = "".join(
        f"<tr><td>{e(b['size'])}</td>"
        + "".join(f"<td>{_pct(subs[n]['by_size'][i]['sensitivity'])} "
                  f"<small>({subs[n]['by_size'][i]['found']}/{subs[n]['by_size'][i]['with_nodule']})</small></td>"
                  for n in subs) + "</tr>" for i, b in enumerate(hs["by_size"]))
    sub_head = "".join(f"<th>{e(n)}</th>" for n in subs)
    figs = "".join(f'<figure><img src="{e(p)}" alt="{e(n)}"><figcaption>{e(n)}</figcaption></figure>'
                   for n, p in figures.items())
    extra = _issue17_html(hs, summary.get("null_twins"))
    errs = summary.get("errors") or {}
    err_html = ("<h2>Phantoms that failed</h2><ul>" + "".join(
        f"<li>phantom {i}: {e(str(m))}</li>" for i, m in errs.items()) + "</ul>") if errs else ""
    metas = "".join(f"<tr><th>{e(str(k))}</th><td>{e(str(v))}</td></tr>" for k, v in meta.items())
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>palpate study</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:.3em .6em;text-align:right}}
th{{background:#f4f4f4}}figure{{display:inline-block;margin:.5em}}img{{max-width:520px}}
.answer{{font-size:1.15em;background:#eef6ee;padding:1em;border-left:4px solid #3a3}}</style></head>
<body><h1>palpate study: how well does palpation find nodules?</h1>
<p class="answer">{answer}</p>
<h2>By scenario subset</h2>
<table><tr><th>scenarios</th><th>sensitivity</th><th>specificity</th>
<th>sensitivity, ≤ {hs['shallow']['max_depth_mm']:g} mm deep</th><th>AUC</th>
<th>localisation median</th><th>p90</th><th>found</th><th>false alarms</th></tr>{table}</table>
<p><small>In brackets: 95 % Wilson intervals. A nodule counts as found when the detection lies
within the match radius of its centre; localisation errors are over every detection on a
phantom with a nodule.</small></p>
{figs}
<h2>Sensitivity by depth</h2><table><tr><th>depth</th>{sub_head}</tr>{depth}</table>
<h2>Sensitivity by nut size</h2><table><tr><th>size</th>{sub_head}</tr>{size}</table>
{extra}
{err_html}
<h2>Settings</h2><table>{metas}</table>
<p>Rows: <a href="results.csv">results.csv</a>; every figure as JSON: <a href="study.json">study.json</a>.</p>
</body></html>
"""
