"""The one page of an ensemble: OUT_DIR/plots/index.html with the summary table (summary.json's
headline figures) and every plot of OUT_DIR/plots/ (scripts/plot_sim.py calls write_page)."""
import html
import json
import math
import os

# The plots in reading order (the rest follow by name).
ORDER = ["position_error.png", "update_status.png", "nis.png", "nees.png",
         "attitude_residuals.png", "position_residuals.png", "integrity_diagram.png"]


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else ("%.4g" % v)
    if isinstance(v, list):
        return ", ".join(_fmt(x) for x in v)
    return html.escape(str(v))


def _get(d, *path):
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def rows(summary, t_track):
    """(label, value, what) of the headline figures."""
    r = [("scenario", summary.get("scenario"), summary.get("description", "")),
         ("runs", summary.get("runs"), "seed %s" % summary.get("seed")),
         ("tracking from", None if t_track is None else "%.1f s" % t_track,
          "every run's first accepted frame")]
    r.append(("position error RMS x y z (m)", _get(summary, "position_error_m", "rms"),
              "the whole run, wing body frame"))
    r.append(("position error RMS from 10 s (m)", _get(summary, "position_error_m",
                                                       "rms_steady"), "steady state"))
    r.append(("filter 1 sigma RMS (m)", _get(summary, "position_error_m", "filter_sigma_rms"),
              ""))
    r.append(("attitude error RMS from 10 s (deg)", _get(summary, "attitude_error_deg",
                                                         "rms_steady"), "roll pitch yaw"))
    for name in ("nees", "nis"):
        n = summary.get(name) or {}
        r.append(("%s mean" % name.upper(), n.get("mean"),
                  "95%% bounds of the ensemble mean %s .. %s" % (_fmt(n.get("mean_lower")),
                                                                _fmt(n.get("mean_upper")))))
    r.append(("updates applied / attempted", "%s / %s" % (_get(summary, "updates", "applied"),
                                                          _get(summary, "updates", "attempted")),
              json.dumps(_get(summary, "updates", "status") or {})))
    r.append(("divergent runs", _get(summary, "integrity", "divergent_runs"),
              _get(summary, "integrity", "divergence_rule") or ""))
    r.append(("hazardously misleading epochs", _get(summary, "protection", "hmi_epochs"), ""))
    r.append(("availability", _get(summary, "protection", "availability"),
              "share of epochs without an integrity alert"))
    r.append(("update latency median / p95 (ms)",
              "%s / %s" % (_fmt(_get(summary, "update_latency_ms", "median")),
                           _fmt(_get(summary, "update_latency_ms", "p95"))), "measured"))
    r.append(("wall time (s)", summary.get("wall_s"), "measured"))
    return r


def write_page(out_dir, summary, t_track, plot_files):
    pngs = [p for p in ORDER if p in plot_files] + sorted(
        p for p in plot_files if p.endswith(".png") and p not in ORDER)
    name = html.escape(str(summary.get("scenario", os.path.basename(os.path.normpath(out_dir)))))
    lines = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'>",
             "<title>prenav: %s</title>" % name,
             "<style>body{font-family:sans-serif;margin:1.5em;max-width:1300px}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;"
             "font-size:13px;text-align:left}img{max-width:100%;margin:8px 0;"
             "border:1px solid #eee}</style></head><body>",
             "<h1>%s</h1>" % name,
             "<table><tr><th>figure</th><th>value</th><th>what</th></tr>"]
    for label, value, what in rows(summary, t_track):
        lines.append("<tr><td>%s</td><td>%s</td><td>%s</td></tr>"
                     % (html.escape(label), _fmt(value), html.escape(str(what))))
    lines.append("</table>")
    lines.append("<p>Every figure is in <a href='../summary.json'>summary.json</a>; "
                 "the runs are in <a href='../runs/'>runs/</a>.</p>")
    for p in pngs:
        lines.append("<h3>%s</h3><img src='%s' alt='%s'>" % (html.escape(p), html.escape(p),
                                                             html.escape(p)))
    lines.append("</body></html>")
    path = os.path.join(out_dir, "plots", "index.html")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(path + ".tmp", path)
