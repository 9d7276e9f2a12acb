"""Report pages of a validation run: one self-contained HTML file (figures embedded as
base64 PNG, no external resource) and its Markdown twin (figures as PNG files beside it)
per case, and an index page over the cases.

A page is described by a :class:`ReportPage` (plain data: the caller, ``workbench
validate``, fills it from its results); nothing here runs or reads a simulation.
"""
from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

VERDICT_COLOURS = {"PASS": "#1a7f37", "FAIL": "#b42318", "ERROR": "#b42318", "INFO": "#555555",
                   "XFAIL": "#9a6700", "XPASS": "#b42318"}


@dataclass
class ReportPage:
    name: str  # file stem / case name
    title: str
    verdict: str  # PASS / FAIL / XFAIL / XPASS / ERROR
    columns: tuple[str, ...]
    rows: list[tuple[str, ...]]  # the table; the verdict column is coloured
    sections: list[tuple[str, str]] = field(default_factory=list)  # (heading, preformatted text), collapsed
    paragraphs: list[tuple[str, str | list[str]]] = field(default_factory=list)  # (heading, text or bullet items)
    definitions: list[tuple[str, str | list[str]]] = field(default_factory=list)  # as paragraphs, collapsed
    summary: str = ""  # one line beside the verdict
    figures: dict[str, Any] = field(default_factory=dict)  # name -> matplotlib Figure
    figure_notes: dict[str, str] = field(default_factory=dict)  # name -> why missing
    metadata: dict[str, str] = field(default_factory=dict)


def figure_png(fig, dpi: int = 110) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;
vertical-align:top;font-size:14px}th{background:#f0f0f0}pre{background:#f7f7f7;padding:.8em;overflow-x:auto;
font-size:12px}img{max-width:100%;border:1px solid #ddd}.verdict{font-weight:bold}
p.headline{font-size:18px}details{margin:.6em 0}summary{cursor:pointer;font-weight:600}"""


def _verdict_cell(v: str) -> str:
    colour = VERDICT_COLOURS.get(v.split()[0] if v else "", "#222")
    return f'<td class="verdict" style="color:{colour}">{html.escape(v)}</td>'


def write_page(page: ReportPage, folder: str | Path) -> tuple[Path, Path]:
    """Write ``folder/<name>.html`` and ``folder/<name>.md`` (+ the PNGs of the figures,
    ``folder/<name>-<figure>.png``). Returns the two page paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    verdict_col = page.columns.index("verdict") if "verdict" in page.columns else -1
    pngs = {name: figure_png(fig) for name, fig in page.figures.items()}
    for name, data in pngs.items():
        (folder / f"{page.name}-{name}.png").write_bytes(data)

    summary = f" &mdash; {html.escape(page.summary)}" if page.summary else ""
    h = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(page.title)}</title>"
         f"<style>{_CSS}</style></head><body>", f"<h1>{html.escape(page.title)}</h1>",
         f"<p class='headline'>Verdict: <span class='verdict' id='verdict' "
         f"style='color:{VERDICT_COLOURS.get(page.verdict, '#222')}'>{html.escape(page.verdict)}</span>{summary}</p>"]
    md = [f"# {page.title}", "", f"Verdict: **{page.verdict}**" + (f" — {page.summary}" if page.summary else ""), ""]
    # what a reader looks at first: the verdict, the figures, the table; the definitions follow, collapsed
    for name, data in pngs.items():
        b64 = base64.b64encode(data).decode("ascii")
        h.append(f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{b64}'>"
                 f"<figcaption>{html.escape(name)}</figcaption></figure>")
        md += [f"![{name}]({page.name}-{name}.png)", "", f"*{name}*", ""]
    for name, note in page.figure_notes.items():
        h.append(f"<p>figure {html.escape(name)} not drawn: {html.escape(note)}</p>")
        md += [f"figure {name} not drawn: {note}", ""]
    h.append("<table id='verdicts'><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in page.columns) + "</tr>")
    for row in page.rows:
        cells = [(_verdict_cell(v) if k == verdict_col else f"<td>{html.escape(v)}</td>") for k, v in enumerate(row)]
        h.append("<tr>" + "".join(cells) + "</tr>")
    h.append("</table>")
    md += ["| " + " | ".join(page.columns) + " |", "|" + " --- |" * len(page.columns)]
    md += ["| " + " | ".join(_md(v) for v in row) + " |" for row in page.rows] + [""]
    for collapsed, items in ((False, page.paragraphs), (True, page.definitions)):
        for heading, text in items:
            body = (f"<p>{html.escape(text)}</p>" if isinstance(text, str) else
                    "<ul>" + "".join(f"<li>{html.escape(t)}</li>" for t in text) + "</ul>")
            h.append(f"<details><summary>{html.escape(heading)}</summary>{body}</details>" if collapsed
                     else f"<h2>{html.escape(heading)}</h2>{body}")
            md += [f"## {heading}", ""] + ([text, ""] if isinstance(text, str) else [f"- {t}" for t in text] + [""])
    if page.metadata:
        h.append("<details><summary>Provenance</summary><table>"
                 + "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>"
                           for k, v in page.metadata.items()) + "</table></details>")
        md += ["## Provenance", "", "| | |", "| --- | --- |"]
        md += [f"| {k} | {_md(str(v))} |" for k, v in page.metadata.items()] + [""]
    for heading, text in page.sections:
        h.append(f"<details><summary>{html.escape(heading)}</summary><pre>{html.escape(text)}</pre></details>")
        md += [f"## {heading}", "", "```", text.rstrip("\n"), "```", ""]
    h.append("</body></html>")
    html_path, md_path = folder / f"{page.name}.html", folder / f"{page.name}.md"
    html_path.write_text("\n".join(h), encoding="utf-8")
    md_path.write_text("\n".join(md), encoding="utf-8")
    return html_path, md_path


def _md(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def write_index(entries: list[tuple[str, str, str, str]], folder: str | Path, title: str = "Validation cases",
                metadata: dict[str, str] | None = None) -> tuple[Path, Path]:
    """Index over the case pages: ``entries`` = (case name, page stem, verdict, summary);
    writes ``folder/index.html`` and ``folder/index.md``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    h = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
         f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>"]
    md = [f"# {title}", ""]
    for k, v in (metadata or {}).items():
        h.append(f"<p><b>{html.escape(k)}</b>: {html.escape(v)}</p>")
        md += [f"- **{k}**: {v}"]
    h.append("<table><tr><th>case</th><th>verdict</th><th>summary</th></tr>")
    md += ["", "| case | verdict | summary |", "| --- | --- | --- |"]
    for name, stem, verdict, summary in entries:
        h.append(f"<tr><td><a href='{html.escape(stem)}.html'>{html.escape(name)}</a></td>{_verdict_cell(verdict)}"
                 f"<td>{html.escape(summary)}</td></tr>")
        md.append(f"| [{name}]({stem}.md) | {verdict} | {_md(summary)} |")
    h.append("</table></body></html>")
    paths = folder / "index.html", folder / "index.md"
    paths[0].write_text("\n".join(h), encoding="utf-8")
    paths[1].write_text("\n".join(md) + "\n", encoding="utf-8")
    return paths
