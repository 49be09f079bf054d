"""The report as one static HTML page: no script, no server, the figures as PNG files beside
it (relative links), so it opens from the file system in any browser."""

from __future__ import annotations

import html
from pathlib import Path

STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}h1{font-size:1.5em}h2{font-size:1.2em;margin-top:2em;border-bottom:1px solid #ccc}
blockquote{margin:0.5em 0;padding:0.4em 1em;background:#f4f4f4;border-left:4px solid #1f3b73}
table{border-collapse:collapse;font-size:0.85em;margin:0.8em 0}td,th{border:1px solid #ccc;
padding:3px 6px;text-align:left;vertical-align:top}th{background:#eee}img{max-width:100%;
margin:0.5em 0;border:1px solid #ddd}.note{color:#7a3e00}"""
COLUMNS = ("what", "paper", "theory", "simulated rig", "difference")


def write_report(folder: Path, sections, *, header: list[str]) -> Path:
    e = html.escape
    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             "<title>Harne &amp; Wang 2015 reproduced on the simulated rig</title>",
             f"<style>{STYLE}</style></head><body>",
             "<h1>Harne &amp; Wang (2015), Figs 3-8, reproduced on the simulated rig</h1>"]
    parts += [f"<p>{e(line)}</p>" for line in header]
    parts.append("<ul>" + "".join(f"<li><a href='#fig{s.figure}'>{e(s.title)}</a></li>"
                                  for s in sections) + "</ul>")
    for s in sections:
        parts.append(f"<h2 id='fig{s.figure}'>{e(s.title)}</h2>")
        parts.append(f"<blockquote>The paper: {e(s.statement)}</blockquote>")
        if s.rows:
            parts.append("<table><tr>" + "".join(f"<th>{e(c)}</th>" for c in COLUMNS) +
                         "</tr>")
            for r in s.rows:
                parts.append("<tr>" + "".join(f"<td>{e(str(r.get(c, '')))}</td>"
                                              for c in COLUMNS) + "</tr>")
            parts.append("</table>")
        for img in s.images:
            parts.append(f"<img src='{e(img)}' alt='{e(s.title)}: {e(img)}'>")
        for n in s.notes:
            parts.append(f"<p class='note'>{e(n)}</p>")
    parts.append("</body></html>")
    path = folder / "index.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
