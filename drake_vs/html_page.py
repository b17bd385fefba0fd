"""A self-contained HTML page of sections: key/value tables, tables, figures, inline SVG,
text and links.  Images are embedded as data URIs and the style is inline, so the page opens
offline and can be moved or mailed as one file.

    page = Page("tutorial4pts: converged")
    s = page.section("Summary")
    s.key_values({"verdict": "converged", "final time (s)": 3.2})
    s.table(["mode", "converged"], [["current", 12], ["mean", 10]])
    page.section("Plots").figure("results/x/plot.png", "what happened")
    page.write("results/x/index.html")

Used by ``simulate`` and ``analyze`` (:mod:`drake_vs.report_pages`); ``compare`` and the
studies can build theirs the same way.
"""

from __future__ import annotations

import base64
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 1.5em auto;
       max-width: 1400px; padding: 0 1em; color: #1d1d1f; background: #ffffff; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; margin-top: 1.6em;
     border-bottom: 1px solid #ddd; padding-bottom: 0.2em; } h3 { font-size: 1.05em; }
.subtitle { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #d0d0d0; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } table.kv th { width: 16em; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 0.8em 0; display: inline-block; max-width: 100%; vertical-align: top; }
figure img { max-width: 100%; border: 1px solid #e0e0e0; } figcaption { color: #555; font-size: 0.9em; }
.svg { max-width: 100%; overflow: auto; border: 1px solid #e0e0e0; }
.svg svg { max-width: 100%; height: auto; }
pre { background: #f7f7f7; padding: 0.6em; overflow: auto; font-size: 0.85em; }
.ok { color: #137333; font-weight: 600; } .bad { color: #b3261e; font-weight: 600; }
"""

_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".gif": "image/gif",
         ".svg": "image/svg+xml"}


def format_value(value) -> str:
    """A cell's text: floats with 4 significant digits (or exponent), None as a dash, lists
    joined (empty: "none"), everything else as ``str``."""
    if value is None:
        return "\u2014"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            return str(value)
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]" if value else "none"
    return str(value)


@dataclass
class Section:
    """One ``<h2>`` section; its blocks render in the order added."""

    title: str
    note: str = ""
    blocks: list[str] = field(default_factory=list)

    def key_values(self, rows, title: str = "", classes: dict | None = None) -> "Section":
        """A two-column table from a dict or (key, value) pairs.  ``classes`` maps a key to a
        CSS class for its value cell (``ok``, ``bad``)."""
        items = rows.items() if isinstance(rows, dict) else rows
        classes = classes or {}
        body = "".join(
            f"<tr><th>{_e(k)}</th><td{_cls(classes.get(k), v)}>{_e(format_value(v))}</td></tr>" for k, v in items)
        self.blocks.append(_heading(title) + f'<table class="kv">{body}</table>')
        return self

    def table(self, header, rows, title: str = "") -> "Section":
        """A table with a header row; numbers are right-aligned."""
        head = "".join(f"<th>{_e(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td{_cls(None, v)}>{_e(format_value(v))}</td>" for v in row) + "</tr>"
                       for row in rows)
        self.blocks.append(_heading(title) + f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        return self

    def figure(self, image, caption: str = "", mime: str | None = None, width: int | None = None) -> "Section":
        """An image (a path or bytes; PNG unless ``mime`` or the suffix says otherwise),
        embedded as a data URI."""
        if isinstance(image, (str, Path)):
            path = Path(image)
            data, mime = path.read_bytes(), mime or _MIME.get(path.suffix.lower(), "application/octet-stream")
        else:
            data, mime = bytes(image), mime or "image/png"
        uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
        style = f' style="width:{int(width)}px"' if width else ""
        self.blocks.append(f'<figure><img src="{uri}" alt="{_e(caption)}"{style}>'
                           + (f"<figcaption>{_e(caption)}</figcaption>" if caption else "") + "</figure>")
        return self

    def svg(self, svg_text: str, caption: str = "") -> "Section":
        """An SVG document inlined (its XML declaration and DOCTYPE dropped)."""
        body = re.sub(r"<\?xml[^>]*\?>|<!DOCTYPE[^>]*>|<!--.*?-->", "", svg_text, flags=re.S).strip()
        self.blocks.append(f'<figure><div class="svg">{body}</div>'
                           + (f"<figcaption>{_e(caption)}</figcaption>" if caption else "") + "</figure>")
        return self

    def text(self, paragraph: str) -> "Section":
        self.blocks.append(f"<p>{_e(paragraph)}</p>")
        return self

    def link(self, href: str, text: str, note: str = "") -> "Section":
        self.blocks.append(f'<p><a href="{_e(href)}">{_e(text)}</a>' + (f" {_e(note)}" if note else "") + "</p>")
        return self

    def pre(self, text: str) -> "Section":
        self.blocks.append(f"<pre>{_e(text)}</pre>")
        return self

    def render(self) -> str:
        note = f'<p class="subtitle">{_e(self.note)}</p>' if self.note else ""
        return f"<section><h2>{_e(self.title)}</h2>{note}{''.join(self.blocks)}</section>"


@dataclass
class Page:
    """A page: a title, a subtitle and sections."""

    title: str
    subtitle: str = ""
    sections: list[Section] = field(default_factory=list)

    def section(self, title: str, note: str = "") -> Section:
        s = Section(title, note)
        self.sections.append(s)
        return s

    def render(self) -> str:
        subtitle = f'<p class="subtitle">{_e(self.subtitle)}</p>' if self.subtitle else ""
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{_e(self.title)}</title><style>{STYLE}</style></head>"
                f"<body><h1>{_e(self.title)}</h1>{subtitle}"
                + "".join(s.render() for s in self.sections) + "</body></html>\n")

    def write(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.render(), encoding="utf-8")
        return path


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _heading(title: str) -> str:
    return f"<h3>{_e(title)}</h3>" if title else ""


def _cls(name, value) -> str:
    classes = [name] if name else []
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        classes.append("num")
    return f' class="{" ".join(classes)}"' if classes else ""
