"""The case pages (one per case of the leaderboard or of a run) and the case index."""

from __future__ import annotations

import math

import numpy as np

from .layout import cell, esc, figure, fmt_num, fmt_pct, fmt_sci, slug, table

__all__ = ["case_pages"]


def _vec(v, digits=6):
    return "[" + ", ".join(fmt_num(float(x), digits) for x in v) + "]"


def _case_facts(info):
    facts = []
    case = info.case
    if info.case_file:
        facts.append(("case file", f"<code>{esc(info.case_file)}</code>"))
    facts.append(("case sha256", f"<code>{esc(info.sha256)}</code>"))
    if info.category:
        facts.append(("category", f'<a href="../index.html#cat-{slug(info.category)}">'
                                  f"{esc(info.category)}</a>"))
    if case is not None:
        facts += [("inertia [kg m²]", esc(_vec(np.diag(case.inertia) if np.ndim(case.inertia) == 2
                                              else case.inertia))),
                  ("momentum bias [N m s]", esc(_vec(case.momentum_bias))),
                  ("duration T [s]", esc(fmt_num(case.duration))),
                  ("sample period dt [s]", esc(fmt_num(case.sample_period))),
                  ("slew angle [deg]", esc(fmt_num(math.degrees(case.slew_angle)))),
                  ("q0 [x, y, z, w]", esc(_vec(case.q0, 8))), ("qT", esc(_vec(case.qT, 8))),
                  ("w0 [deg/s]", esc(_vec(np.degrees(case.w0)))),
                  ("wT [deg/s]", esc(_vec(np.degrees(case.wT))))]
        if getattr(case, "actuator", None) is not None:
            facts.append(("actuator", esc(f"{case.actuator.kind} bound {case.actuator.value}")))
    elif info.wT_deg_s is not None:
        facts.append(("wT [deg/s]", esc(_vec(info.wT_deg_s))))
    return '<dl class="facts">' + "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in facts) + "</dl>"


def _optimum_facts(info):
    ref, opt = info.reference, info.optimum
    facts = []
    if ref:
        facts += [("J* [N² m² s]", esc(fmt_num(ref.get("J_star"), 10))),
                  ("status", f'<span class="{"ok" if ref.get("status") == "certified" else "bad"}">'
                             f'{esc(ref.get("status"))}</span>'),
                  ("estimated mesh error", esc(fmt_sci(ref.get("J_star_rel_error")))),
                  ("target sign, winding", esc(f"{ref.get('sign')}, {ref.get('winding')}")),
                  ("distinct local optima found", esc(ref.get("n_local_optima"))),
                  ("eigen-axis closed form", esc(fmt_num(ref.get("eigen_axis_J"), 10))
                   + (" (the optimum)" if ref.get("analytic") else "")),
                  ("solved by", esc(ref.get("code_version")))]
        text = ("Certified: global search over both target signs and five windings, mesh refined "
                "until the estimated relative error is below 1e-9, re-integration of the optimal "
                "torque and a second (Hermite-Simpson) transcription agree.")
    elif opt:
        cert = opt.get("certification") or {}
        facts += [("J* [N² m² s]", esc(fmt_num(opt.get("J"), 10))),
                  ("status", f'<span class="{"ok" if opt.get("status") == "certified" else "bad"}">'
                             f'{esc(opt.get("status"))}</span>'),
                  ("estimated mesh error", esc(fmt_sci(opt.get("rel_error")))),
                  ("target sign", esc(opt.get("sign"))),
                  ("local optima found", esc(len(opt.get("local_optima") or []))),
                  ("solve time [s]", esc(fmt_num(opt.get("solve_seconds"), 3)))]
        for k, v in cert.items():
            if not isinstance(v, (dict, list)):
                facts.append((esc(k), esc(v)))
        text = opt.get("message") or ""
    else:
        return "<p>No optimum recorded for this case.</p>"
    return ('<dl class="facts">' + "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in facts)
            + f"</dl><p>{esc(text)}</p>")


def _metrics_table(info):
    saturated = any(m.get("saturated_fraction") is not None for m in info.laws.values())
    headers = ["law", "status", "completed", "J_M [N² m² s]", "gap", "gap_matched",
               "err_T [deg]", "err_T+dt [deg]", "rate err T [deg/s]", "peak |M| [N m]"]
    if saturated:
        headers.append("saturated [of T]")
    rows = []
    for law, m in info.laws.items():
        done = m.get("completed")
        row = [cell(f'<a href="../laws/{slug(law)}.html">{esc(law)}</a>', raw=True, sort=law),
               cell(m.get("status") or "", cls=None if m.get("status") == "ok" else "warn"),
               cell("-" if done is None else ("yes" if done else "no"),
                    cls=None if done in (None, True) else "bad"),
               cell(fmt_num(m.get("J_M"), 7), sort=m.get("J_M")),
               cell(fmt_pct(m.get("gap")), sort=m.get("gap")),
               cell(fmt_pct(m.get("gap_matched")), sort=m.get("gap_matched")),
               cell(fmt_sci(m.get("err_T_deg")), sort=m.get("err_T_deg")),
               cell(fmt_sci(m.get("err_T_next_deg")), sort=m.get("err_T_next_deg")),
               cell(fmt_sci(m.get("rate_err_T_deg_s")), sort=m.get("rate_err_T_deg_s")),
               cell(fmt_sci(m.get("peak_torque")), sort=m.get("peak_torque"))]
        if saturated:
            row.append(cell(fmt_pct(m.get("saturated_fraction")), sort=m.get("saturated_fraction")))
        rows.append(row)
    return table(headers, rows, numeric=list(range(3, len(headers))),
                 caption="Every law on this case")


def _history_section(ctx, info):
    entries = info.histories
    curves = {k: v["curves"] for k, v in entries.items() if len(v["curves"]["t"])}
    if not curves:
        return f'<h2>Time histories</h2><p class="note">{esc(info.history_note)}</p>'
    png = ctx.image(f"img/case-{slug(info.name)}.png", ctx.plots.history_png(info.name, curves))
    laws = [k for k in curves if k != "optimum"]
    alt = (f"{info.name}: three panels against time t in seconds: torque norm |M| in N m, "
           f"eigen-angle to the target qT in degrees (log axis) and rate error |w - wT| in deg/s, "
           f"for {', '.join(laws)}" + (", with the optimum dotted in black" if "optimum" in curves
                                        else "") + ".")
    diffs = []
    for law, e in entries.items():
        rec = (info.laws.get(law) or {}).get("J_M") if law != "optimum" else info.J_star
        got = e.get("J_M")
        if rec and got is not None and math.isfinite(got):
            diffs.append(abs(got - rec) / abs(rec))
    note = esc(info.history_note)
    if diffs:
        note += (f" Largest relative difference between the J_M (and J*) of the plotted "
                 f"histories and the table's: {max(diffs):.1e}.")
    return "<h2>Time histories</h2>" + figure(f"../{png[0]}", alt, note, png[1], png[2])


def case_pages(ctx):
    site = ctx.site
    names = list(site.cases)
    index_rows = []
    for i, name in enumerate(names):
        info = site.cases[name]
        parts = []
        if info.description:
            parts.append(f'<p class="lead">{esc(info.description)}</p>')
        origin = {"leaderboard": "leaderboard", "run": "run", "paper": "paper reproduction"}
        parts.append(f"<p>From the {origin.get(info.origin, info.origin)} "
                     f"<code>{esc(info.origin_path)}</code>.</p>")
        nav = []
        if i > 0:
            nav.append(f'<a href="{slug(names[i - 1])}.html" rel="prev">← {esc(names[i - 1])}</a>')
        nav.append('<a href="index.html">all cases</a>')
        if i + 1 < len(names):
            nav.append(f'<a href="{slug(names[i + 1])}.html" rel="next">{esc(names[i + 1])} →</a>')
        parts.append('<p class="pager">' + " · ".join(nav) + "</p>")
        parts.append("<h2>Case</h2>" + _case_facts(info))
        parts.append("<h2>Optimum J*</h2>" + _optimum_facts(info))
        parts.append("<h2>Laws</h2>" + _metrics_table(info))
        parts.append(_history_section(ctx, info))
        ctx.page(f"cases/{slug(name)}.html", f"Case {name}", "\n".join(parts), root="../",
                 active="cases",
                 footer=ctx.footer(kinds=(info.origin,), hashes={name: info.sha256},
                                   options={"simulation": info.simulation,
                                            "laws": info.law_options}))
        ok = {law: m for law, m in info.laws.items() if m.get("completed", m.get("status") == "ok")
              and m.get("gap") is not None}
        best = min(ok, key=lambda law: ok[law]["gap"]) if ok else None
        index_rows.append([
            cell(f'<a href="{slug(name)}.html">{esc(name)}</a>', raw=True, sort=name),
            info.category or info.origin,
            cell(fmt_num(info.J_star, 6), sort=info.J_star),
            cell(fmt_num(math.degrees(info.case.slew_angle), 4) if info.case is not None else "-",
                 sort=math.degrees(info.case.slew_angle) if info.case is not None else ""),
            cell(fmt_num(info.case.duration) if info.case is not None else "-",
                 sort=info.case.duration if info.case is not None else ""),
            cell(f"{best} ({fmt_pct(ok[best]['gap'])})" if best else "-",
                 sort=ok[best]["gap"] if best else "")])
    ctx.page("cases/index.html", "Cases",
             "<p>Every case with its own page: the case data, J* and its certification, every "
             "law's metrics and the time histories against the optimum.</p>"
             + table(["case", "category", "J* [N² m² s]", "slew [deg]", "T [s]",
                      "lowest gap (completed)"], index_rows, numeric=[2, 3, 4, 5],
                     first_is_header=True),
             root="../", active="cases", footer=ctx.footer(hashes=ctx.all_hashes()))
