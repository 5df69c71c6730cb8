"""The figures of a validation as rows a person reads first: what, whole run, pushed, target.

Rendering only (text and HTML strings); :mod:`palpate.app.validate` prints and writes them.
The page shares the demo report's style (:mod:`palpate.plot.report_html`): the answer
first, then the figures against their targets with pass/fail, units everywhere, then plots.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass

from .report_html import _CSS, fmt

__all__ = ["Targets", "SummaryRow", "summary_rows", "summary_text", "render_validation_html", "in_sample_note",
           "IN_SAMPLE"]


@dataclass(frozen=True)
class Targets:
    """Targets a validation is scored against: mean tip position error [mm] (whole run and
    pushed) and mean tip force error while pushed [N] (docs/validation.md)."""

    position_mm: float = 3.0
    force_N: float = 0.06


@dataclass(frozen=True)
class SummaryRow:
    """One figure: ``whole`` / ``pushed`` means (None: not measured), their p95, unit, the target
    (None: none) and which of the two columns it applies to."""

    what: str
    unit: str
    whole: float | None
    pushed: float | None
    whole_p95: float | None = None
    pushed_p95: float | None = None
    target: float | None = None
    target_on: str = "both"  # "whole", "pushed" or "both"
    note: str = ""

    def verdict(self) -> bool | None:
        """True when every targeted column meets the target, None without a target or data."""
        if self.target is None:
            return None
        cols = {"whole": [self.whole], "pushed": [self.pushed], "both": [self.whole, self.pushed]}[self.target_on]
        cols = [c for c in cols if c is not None and math.isfinite(c)]
        if not cols:
            return None
        return all(c <= self.target for c in cols)


def _mean(d, key="mean"):
    return None if d is None else d.get(key)


def summary_rows(m: dict, targets: Targets = Targets()) -> list[SummaryRow]:
    """The rows of a validation's metrics dict (:func:`palpate.calibration.validation.error_metrics`)."""
    rows = []
    pos, posl = m.get("tip_position_error_mm"), m.get("tip_position_error_mm_loaded")
    if pos is not None:
        rows.append(SummaryRow("tip position (tracker)", "mm", _mean(pos), _mean(posl), _mean(pos, "p95"),
                               _mean(posl, "p95"), targets.position_mm, "both"))
    f, fa = m.get("tip_force_error_N"), m.get("tip_force_error_N_all")
    if fa is not None:
        pct = m.get("tip_force_error_pct")
        note = "" if pct is None else f"{pct['mean']:.1f} % of the {m['tip_force_peak_N']:.2f} N peak"
        rows.append(SummaryRow("tip force (tip sensor, tip frame)", "N", _mean(fa), _mean(f), _mean(fa, "p95"),
                               _mean(f, "p95"), targets.force_N, "pushed", note))
        for key, what in (("tip_force_error_base_frame_N_loaded", "  in the base frame"),
                          ("tip_force_error_along_N_loaded", "  along the push"),
                          ("tip_force_error_across_N_loaded", "  across the push")):
            if m.get(key) is not None:
                rows.append(SummaryRow(what, "N", None, _mean(m[key]), None, _mean(m[key], "p95")))
    ang = m.get("tip_orientation_error_deg")
    if ang is not None:
        rows.append(SummaryRow("tip frame orientation (tracker)", "deg", _mean(ang),
                               _mean(m.get("tip_orientation_error_deg_loaded")), _mean(ang, "p95"),
                               _mean(m.get("tip_orientation_error_deg_loaded"), "p95")))
    return rows


def _cell(v, p95, unit) -> str:
    if v is None:
        return "–"
    return fmt(v, unit) + ("" if p95 is None else f" (p95 {fmt(p95, unit)})")


def _target(r: SummaryRow) -> str:
    if r.target is None:
        return ""
    on = {"whole": " whole run", "pushed": " pushed", "both": ""}[r.target_on]
    return f"≤ {fmt(r.target, r.unit)}{on}"


def _verdict_word(r: SummaryRow, in_sample: bool = False) -> str:
    v = r.verdict()
    if v is None:
        return ""
    if in_sample:
        return IN_SAMPLE  # training error: never "met"
    return "met" if v else "NOT met"


#: the verdict of a figure on a recording the config was fitted on
IN_SAMPLE = "in-sample, not scored"


def in_sample_note(m: dict) -> str:
    """One sentence on what the config was fitted on, when it bears on the figures: empty
    when the recording is held out, a caution when it is in-sample or unknown."""
    if m.get("in_sample"):
        return (f"In-sample: the robot config was fitted on this recording (its [fitted_on]: "
                f"{', '.join(m.get('fitted_on') or [])}). These figures are training errors, not a "
                "validation, and no target is claimed as met; the held-out figures are the "
                "calibration's leave-one-push-out folds (docs/validation.md).")
    if m.get("in_sample") is None and "in_sample" in m:
        return ("The robot config does not record what it was fitted on (no [fitted_on]): whether "
                "this recording was held out is not known.")
    return ""


def _header(m: dict) -> str:
    mode = {"forward": "forward estimator (base F/T + pressures)",
            "shooting": "shooting (pressures, " + ("measured tip load)" if "loaded_samples" in m else "no tip load)")
            }.get(m["mode"], m["mode"])
    s = f"{m['samples']} samples ({m['failed']} without a model solution), {mode}"
    if "loaded_samples" in m:
        s += f"; {m['loaded_samples']} pushed (tip sensor > 0.1 N after its cap's weight)"
    if m.get("at"):
        s += "; at t = " + ", ".join(f"{x:g}" for x in m["at"]) + " s"
    return s


def _scope(m: dict) -> str:
    """What the first column covers: the whole run, or the --at instants."""
    return f"at the {m['samples']} instants" if m.get("at") else "whole run"


def summary_text(m: dict, targets: Targets = Targets()) -> str:
    """The terminal summary: header line, then one aligned row per figure."""
    rows = summary_rows(m, targets)
    ins = bool(m.get("in_sample"))
    lines = [f"{m.get('recording', '')}: {_header(m)}"]
    if in_sample_note(m):
        lines.append(in_sample_note(m))
    lines.append(f"{'':34s} {_scope(m):24s} {'pushed':24s} target")
    for r in rows:
        lines.append(f"{r.what:34s} {_cell(r.whole, r.whole_p95, r.unit):24s} "
                     f"{_cell(r.pushed, r.pushed_p95, r.unit):24s} {_target(r)} {_verdict_word(r, ins)}".rstrip()
                     + (f"  ({r.note})" if r.note else ""))
    return "\n".join(lines)


def _answer(m: dict, rows: list[SummaryRow]) -> str:
    parts = []
    ok_all = not m.get("in_sample")
    for r in rows:
        if r.target is None:
            continue
        v = r.verdict()
        if v is None:
            continue
        ok_all &= v
        val = r.pushed if r.target_on == "pushed" else r.whole
        where = "while pushed" if r.target_on == "pushed" else ("at the instants" if m.get("at")
                                                                  else "over the whole run")
        extra = "" if r.target_on != "both" or r.pushed is None else f" ({fmt(r.pushed, r.unit)} while pushed)"
        if m.get("in_sample"):
            verdict = f"<b>{IN_SAMPLE}</b>"
        else:
            verdict = f"<span class='{'ok' if v else 'bad'}'>{'met' if v else 'not met'}</span>"
        parts.append(f"{html.escape(r.what)}: <b>{fmt(val, r.unit)}</b> mean {where}{extra} — target "
                     f"{html.escape(_target(r))}: {verdict}")
    note = in_sample_note(m)
    caution = f"<p class='warn'>{html.escape(note)}</p>" if note else ""
    if not parts:
        return caution + "<p class='answer'>No measurement in this recording has a target.</p>"
    return caution + f"<p class='answer{' ok' if ok_all else ''}'>" + "<br>".join(parts) + "</p>"


_DETAIL_KEYS = (("tip_position_error_mm", "tip position, all scored samples", "mm"),
                ("tip_position_error_mm_loaded", "tip position, pushed", "mm"),
                ("tip_force_error_N_all", "tip force, all scored samples (tip frame)", "N"),
                ("tip_force_error_N", "tip force, pushed (tip frame)", "N"),
                ("tip_force_error_base_frame_N_loaded", "tip force, pushed (base frame)", "N"),
                ("tip_force_error_along_N_loaded", "tip force along the push", "N"),
                ("tip_force_error_across_N_loaded", "tip force across the push", "N"),
                ("tip_force_error_pct", "tip force, pushed, of the peak", "%"),
                ("tip_orientation_error_deg", "tip frame orientation, all scored samples", "deg"),
                ("tip_orientation_error_deg_loaded", "tip frame orientation, pushed", "deg"))


def render_validation_html(m: dict, figures: list[tuple[str, str, str]], *, targets: Targets = Targets(),
                           robot: str = "", acknowledgement: str = "") -> str:
    """The self-contained ``index.html`` of a validation.

    ``figures``: (file name, title, caption) of PNGs beside the page; ``acknowledgement``:
    a line the data's licence asks for (empty: none).
    """
    rows = summary_rows(m, targets)
    rec = html.escape(str(m.get("recording", "")))
    body = [f"<h1>Validation of {rec}</h1>",
            f"<p>{html.escape(_header(m))}; robot config <code>{html.escape(robot)}</code>.</p>",
            "<h2>Answer</h2>", _answer(m, rows), "<h2>Figures against targets</h2>",
            f"<table><tr><th class='l'>error (mean)</th><th>{_scope(m)}</th><th>pushed</th><th>target</th>"
            "<th class='l'>verdict</th><th class='l'>note</th></tr>"]
    ins = bool(m.get("in_sample"))
    for r in rows:
        v = r.verdict()
        cls = "" if v is None or ins else ("ok" if v else "bad")
        body.append(f"<tr><td class='l'>{html.escape(r.what.strip())}</td>"
                    f"<td>{_cell(r.whole, r.whole_p95, r.unit)}</td>"
                    f"<td>{_cell(r.pushed, r.pushed_p95, r.unit)}</td><td>{html.escape(_target(r))}</td>"
                    f"<td class='l {cls}'>{_verdict_word(r, ins)}</td><td class='l'>{html.escape(r.note)}</td></tr>")
    body.append("</table>")
    if "loaded_samples" in m:
        body.append("<p>Pushed: samples whose tip-sensor force, with the weight of the sensor's own cap "
                    "removed, exceeds 0.1 N. Along / across: the error's component along the measured force "
                    "and its remainder. Percentages are of the peak force within the scored samples.</p>")
    else:
        body.append("<p>The recording has no tip F/T sensor: nothing is pushed and no force is scored.</p>")
    for name, title, cap in figures:
        body.append(f"<figure><img alt='{html.escape(title)}' src='{html.escape(name)}'>"
                    f"<figcaption>{html.escape(title)}: {html.escape(cap)}</figcaption></figure>")
    body.append("<h2>Details</h2><table><tr><th class='l'>error</th><th>mean</th><th>median</th><th>p95</th>"
                "<th>max</th></tr>")
    for key, what, unit in _DETAIL_KEYS:
        d = m.get(key)
        if d is None:
            continue
        body.append(f"<tr><td class='l'>{html.escape(what)}</td>"
                    + "".join(f"<td>{fmt(d[k], unit)}</td>" for k in ("mean", "median", "p95", "max")) + "</tr>")
    body.append("</table>")
    if acknowledgement:
        body.append(f"<p>{html.escape(acknowledgement)}</p>")
    return ("<!doctype html><html><head><meta charset='utf-8'><title>palpate validate: "
            f"{rec}</title><style>{_CSS}</style></head><body>" + "".join(body) + "</body></html>\n")
