"""The leaderboard (the site's index) and the law pages."""

from __future__ import annotations

import importlib
import inspect
import re

from .layout import cell, esc, figure, fmt_pct, fmt_sci, slug, table

__all__ = ["index_page", "law_pages"]


def _stat(group, metric, key, pct):
    v = ((group.get(metric) or {}).get(key))
    return cell(fmt_pct(v) if pct else fmt_sci(v), sort=v if v is not None else "")


def _seconds(v):
    if v is None:
        return cell("-", sort="")
    text = (f"{v * 1e6:.3g} µs" if v < 1e-3 else f"{v * 1e3:.3g} ms" if v < 1 else f"{v:.3g} s")
    return cell(text, sort=v)


def ranking_table(groups, costs=None, root="", rank=True, caption=None, matched=None,
                  first="law"):
    """Rows of ``ranking``/``by_category`` as a sortable table (law names link to law pages)."""
    if matched is None:
        matched = any((g.get("gap_matched") or {}).get("n") for g in groups)
    # the gaps next to the names: on a phone the table scrolls, and they are what is read first
    headers = (["rank"] if rank else []) + [first, "completed", "gap median", "gap p90",
                                            "gap worst", "n/a", "failures"]
    if matched:
        headers += ["gap_matched median", "gap_matched worst"]
    headers += ["err_T worst [deg]", "rate err worst [deg/s]"]
    if costs is not None:
        headers += ["CPU per update", "set-up"]
    rows = []
    for k, g in enumerate(groups):
        law = g["law"]
        row = [cell(str(k + 1), sort=k + 1)] if rank else []
        target = (f"{root}laws/{slug(law)}.html" if first == "law" else
                  f"{root}index.html#cat-{slug(law)}")
        row += [cell(f'<a href="{target}">{esc(law)}</a>', raw=True, sort=law),
                cell(f"{g['completed']}/{g['cases']}", sort=g.get("completion", 0)),
                _stat(g, "gap", "median", True), _stat(g, "gap", "p90", True),
                _stat(g, "gap", "worst", True),
                cell(str(g.get("not_applicable", 0)), sort=g.get("not_applicable", 0)),
                cell(str(g.get("failures", 0)), sort=g.get("failures", 0))]
        if matched:
            row += [_stat(g, "gap_matched", "median", True), _stat(g, "gap_matched", "worst", True)]
        row += [_stat(g, "err_T_deg", "worst", False), _stat(g, "rate_err_T_deg_s", "worst", False)]
        if costs is not None:
            c = costs.get(law) or {}
            row += [_seconds(c.get("cpu_per_update_s")), _seconds(c.get("cpu_setup_s"))]
        rows.append(row)
    numeric = [i for i, h in enumerate(headers) if h != first]
    return table(headers, rows, numeric=numeric, caption=caption)


def _case_matrix(board, root):
    laws = [s["law"] for s in board.get("laws") or []]
    headers = ["case", "category", "J* [N² m² s]"] + laws
    rows = []
    for entry in board.get("cases") or []:
        name = entry["case"]
        row = [cell(f'<a href="{root}cases/{slug(name)}.html">{esc(name)}</a>', raw=True, sort=name),
               entry.get("category") or "", cell(fmt_sci(entry.get("J_star"), 4),
                                                 sort=entry.get("J_star"))]
        for law in laws:
            m = (entry.get("laws") or {}).get(law) or {}
            gap = m.get("gap")
            if m.get("status") == "not_applicable":
                row.append(cell("n/a", sort="", cls="warn"))
            elif m.get("status") not in (None, "ok"):
                row.append(cell(m.get("status"), sort="", cls="bad"))
            else:
                done = m.get("completed")
                text = fmt_pct(gap) + ("" if done else " ✗")
                row.append(cell(text, sort=gap if gap is not None else "",
                                cls=None if done else "bad"))
        rows.append(row)
    return table(headers, rows, numeric=list(range(2, len(headers))), first_is_header=True,
                 table_id="cases-matrix",
                 caption="Gap of every law on every case (✗: not completed)")


def index_page(ctx):
    site = ctx.site
    parts = []
    if not site.boards:
        parts.append('<p class="lead">No leaderboard among the results; the runs are below and '
                     'every case has its own page.</p>')
        parts.append(_runs_table(ctx))
    for path, board in site.boards:
        lib = board.get("library") or {}
        rule = board.get("completion_rule") or {}
        n = board.get("total") or len(board.get("cases") or [])
        parts.append(
            f'<p class="lead">{esc(len(board.get("laws") or []))} laws over the {esc(n)} cases of '
            f'{esc(lib.get("library") or "the library")} (<code>{esc(ctx.display(path))}</code>; '
            f'reference.csv sha256 <code>{esc(lib.get("reference_sha256"))}</code>). A law '
            f'<strong>completes</strong> a case when it ends within '
            f'{esc(rule.get("attitude_tolerance_deg", 0.1))} deg of qT and '
            f'{esc(rule.get("rate_tolerance_deg_s", 0.1))} deg/s of wT; laws rank by completed '
            'cases, then by the median gap <code>(J_M - J*)/J*</code> over them. Click a column '
            'header to sort.</p>')
        ranking = board.get("ranking") or []
        parts.append("<h2 id=\"ranking\">All cases</h2>")
        parts.append(ranking_table(ranking, board.get("costs") or {}, caption="Ranking"))
        png = ctx.image(f"img/pareto-{slug(ctx.display(path))}.png", ctx.plots.pareto_png(board))
        parts.append(figure(png[0], "Scatter of each law's median gap over its completed cases "
                            "(symmetric log axis, percent) against the CPU time of one update "
                            "(log axis): " + "; ".join(
                                f"{g['law']} {fmt_pct(g['gap']['median'])}" for g in ranking),
                            "Median gap against compute cost per law (the committed "
                            "<code>leaderboard.png</code>, from the same leaderboard.json).",
                            png[1], png[2]))
        cats = []
        for g in board.get("by_category") or []:
            if g["group"] not in cats:
                cats.append(g["group"])
        if cats:
            parts.append('<h2 id="categories">By category</h2><ul class="tabs">' + "".join(
                f'<li><a href="#cat-{slug(c)}">{esc(c)}</a></li>' for c in cats) + "</ul>")
            described = board.get("_categories") or {}
            for c in cats:
                groups = [g for g in board["by_category"] if g["group"] == c]
                groups.sort(key=lambda g: ranking.index(next(r for r in ranking
                                                             if r["law"] == g["law"])))
                parts.append(f'<h3 id="cat-{slug(c)}">{esc(c)}</h3>')
                if described.get(c):
                    parts.append(f"<p>{esc(described[c])}</p>")
                parts.append(ranking_table(groups, rank=False, caption=f"{c}: laws in overall "
                                                                       "rank order"))
        parts.append('<h2 id="cases">Every case</h2>')
        parts.append(_case_matrix(board, ""))
    return ctx.page("index.html", "Leaderboard", "\n".join(parts), active="leaderboard",
                    footer=ctx.footer(kinds=None, hashes=ctx.all_hashes(),
                                      options=[b.get("options") for _, b in site.boards]))


def _runs_table(ctx, root=""):
    headers = ["case", "law", "J_M [N² m² s]", "gap", "gap_matched", "err_T [deg]",
               "rate err [deg/s]"]
    rows = []
    for name, info in ctx.site.cases.items():
        for law, m in info.laws.items():
            rows.append([cell(f'<a href="{root}cases/{slug(name)}.html">{esc(name)}</a>', raw=True,
                              sort=name),
                         cell(f'<a href="{root}laws/{slug(law)}.html">{esc(law)}</a>', raw=True,
                              sort=law),
                         cell(fmt_sci(m.get("J_M"), 5), sort=m.get("J_M")),
                         cell(fmt_pct(m.get("gap")), sort=m.get("gap")),
                         cell(fmt_pct(m.get("gap_matched")), sort=m.get("gap_matched")),
                         cell(fmt_sci(m.get("err_T_deg")), sort=m.get("err_T_deg")),
                         cell(fmt_sci(m.get("rate_err_T_deg_s")), sort=m.get("rate_err_T_deg_s"))])
    return table(headers, rows, numeric=[2, 3, 4, 5, 6], caption="Every case and law")


def _law_class(info):
    path = info.class_path
    if not path or "." not in path:
        return None
    module, _, qual = path.rpartition(".")
    try:
        obj = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
        return obj
    except Exception:  # noqa: BLE001 - a plug-in not installed here: the page says so
        return None


def _description(cls):
    doc = inspect.getdoc(cls) or ""
    paras = [p.strip() for p in doc.split("\n\n") if p.strip()]
    out = []
    for p in paras:
        if any(len(x.strip()) >= 3 and set(x.strip()) <= set("-=") for x in p.splitlines()):
            break  # a numpydoc section starts
        text = esc(" ".join(p.split()))
        text = re.sub(r"``(.+?)``", r"<code>\1</code>", text)
        text = re.sub(r":\w+:`~?([^`]+)`", r"<code>\1</code>", text)
        out.append(f"<p>{text}</p>")
    return "\n".join(out[:4])


def law_pages(ctx):
    site = ctx.site
    items = []
    for name, info in site.laws.items():
        cls = _law_class(info)
        parts = []
        if cls is not None:
            parts.append(_description(cls))
        facts = [("registry name", f"<code>{esc(name)}</code>"),
                 ("class", f"<code>{esc(info.class_path or '?')}</code>"),
                 ("source", f"<code>{esc(info.source or '?')}</code>")]
        try:
            src_file = inspect.getsourcefile(cls) if cls is not None else None
        except TypeError:
            src_file = None
        if src_file:
            facts.append(("file", f"<code>{esc(ctx.display(src_file))}</code>"))
        facts.append(("options", "<code>" + esc(info.options or "defaults") + "</code>"
                      if info.options else "the law's defaults"))
        parts.append('<dl class="facts">' + "".join(f"<dt>{k}</dt><dd>{v}</dd>"
                                                   for k, v in facts) + "</dl>")
        if cls is not None:
            try:
                code = inspect.getsource(cls)
                parts.append(f"<details><summary>Source of <code>{esc(cls.__name__)}</code> "
                             f"({len(code.splitlines())} lines)</summary><pre><code>{esc(code)}"
                             "</code></pre></details>")
            except (OSError, TypeError):
                pass
        for label, groups in info.rankings:
            overall = [g for g in groups if g["group"] == "all"]
            cats = [g for g in groups if g["group"] != "all"]
            parts.append(f"<h2>Leaderboard <code>{esc(label)}</code></h2>")
            cost = info.costs.get(label) or {}
            if overall:
                g = overall[0]
                parts.append(f"<p>Completed {g['completed']} of {g['cases']} cases "
                             f"({g.get('failures', 0)} failures, {g.get('not_applicable', 0)} not "
                             f"applicable); median gap {fmt_pct(g['gap']['median'])}; CPU per "
                             f"update {_seconds(cost.get('cpu_per_update_s'))['html']}, set-up "
                             f"{_seconds(cost.get('cpu_setup_s'))['html']}.</p>")
            if cats:
                parts.append(ranking_table([{**g, "law": g["group"]} for g in cats], rank=False,
                                           caption="per category", root="../",
                                           first="category"))
        rows = ctx.law_rows(name)
        if rows:
            png = ctx.image(f"img/law-{slug(name)}.png", ctx.plots.distribution_png(name, rows))
            done = [r for r in rows if r["completed"]]
            parts.append("<h2>Gap and terminal errors</h2>")
            parts.append(figure(f"../{png[0]}", f"{name}: dot plots, one dot per case and one row "
                                f"per category, of the gap (percent, symmetric log axis) and of the "
                                f"attitude and rate errors at T (log axes) against the completion "
                                f"tolerances; {len(done)} of {len(rows)} cases completed.",
                                None, png[1], png[2]))
            parts.append("<h2>Worst cases</h2>")
            worst = sorted(done, key=lambda r: -(r["gap"] if r["gap"] is not None else -1e300))[:10]
            missed = [r for r in rows if not r["completed"]]
            parts.append(_case_rows(worst, "The ten largest gaps among completed cases"))
            if missed:
                parts.append(_case_rows(missed, f"Cases not completed ({len(missed)})"))
        ctx.page(f"laws/{slug(name)}.html", f"Law {name}", "\n".join(parts), root="../",
                 active="laws", footer=ctx.footer(kinds=("leaderboard", "run", "paper"),
                                                  options={name: info.options},
                                                  hashes=ctx.all_hashes()))
        overall = next((g for _, gs in info.rankings for g in gs if g["group"] == "all"), None)
        items.append([cell(f'<a href="{slug(name)}.html">{esc(name)}</a>', raw=True, sort=name),
                      cell(esc(info.class_path or "")),
                      cell(f"{overall['completed']}/{overall['cases']}" if overall else "-",
                           sort=overall["completion"] if overall else ""),
                      _stat(overall, "gap", "median", True) if overall else cell("-")])
    ctx.page("laws/index.html", "Laws", table(["law", "class", "completed", "gap median"], items,
                                               numeric=[2, 3]),
             root="../", active="laws", footer=ctx.footer())


def _case_rows(rows, caption):
    body = []
    for r in rows:
        body.append([cell(f'<a href="../cases/{slug(r["case"])}.html">{esc(r["case"])}</a>',
                          raw=True, sort=r["case"]), r["category"],
                     cell(fmt_pct(r["gap"]), sort=r["gap"]),
                     cell(fmt_sci(r["err_T_deg"]), sort=r["err_T_deg"]),
                     cell(fmt_sci(r["rate_err_T_deg_s"]), sort=r["rate_err_T_deg_s"]),
                     cell("completed" if r["completed"] else (
                         "not completed" if r.get("status") == "ok" else r.get("status") or ""),
                         cls=None if r["completed"] else "bad")])
    return table(["case", "category", "gap", "err_T [deg]", "rate err [deg/s]", "status"], body,
                 numeric=[2, 3, 4], caption=caption)
