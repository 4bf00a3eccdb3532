"""``report.html``: a report's markdown as one self-contained page, plots embedded.

For sending a design by mail: no other files, no network. Renders exactly the markdown
the reports use (headings, tables, lists, fenced code, images, paragraphs with ``**bold**``
and ``code``), so the page and ``report.md`` always say the same; no markdown dependency.

Only seahinf's own plots (:data:`EMBEDDED_PLOTS`, by plain file name, from the design folder)
are embedded: any other image reference, e.g. ``![chart](/home/me/private.png)`` or ``../``
in a spec's description, becomes its alt text, so the page never carries a file the
design did not make.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

from sea_hinf.outputs.analysis_report import ANALYSIS_PLOTS
from sea_hinf.outputs.report import PLOTS

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em;
       line-height: 1.45; color: #1b1b1b; }
table { border-collapse: collapse; margin: 0.8em 0; }
th, td { border: 1px solid #c8c8c8; padding: 0.25em 0.7em; text-align: left; }
th { background: #f0f0f0; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
code { background: #f3f3f3; padding: 0 0.2em; }
img { max-width: 100%; display: block; margin: 0.8em 0; }
"""
EMBEDDED_PLOTS = frozenset({*PLOTS, *ANALYSIS_PLOTS})
"""The only image files a page embeds: the plots of a design folder."""
_IMAGE = re.compile(r"^!\[(?P<alt>[^\]]*)\]\((?P<src>[^)\s]+)\)$")
_INLINE = re.compile(
    r"\\(?P<escaped>[\\`*\[\]|#!\-_()<>])|\*\*(?P<bold>.+?)\*\*"
    r"|\[(?P<text>[^\]]+)\]\((?P<href>[^):\s]+)\)|`(?P<code>[^`]+)`"
)
"""A backslash-escaped character (user text, :func:`sea_hinf.outputs.documents.as_text`),
bold, a relative link and code."""


def render_html(markdown: str, folder: Path, embedded: frozenset[str] = EMBEDDED_PLOTS) -> str:
    """Return ``markdown`` as a complete HTML page; images in ``folder`` become data URIs.

    ``embedded`` names the image paths (relative to ``folder``) that may be embedded; the
    comparison page passes its summary and per-case plots.
    """
    lines = markdown.splitlines()
    title = next((line.lstrip("# ").replace("`", "") for line in lines if line.startswith("#")), "")
    body: list[str] = []
    paragraph: list[str] = []
    i = 0

    def flush() -> None:
        if paragraph:
            body.append(f"<p>{_inline(' '.join(paragraph))}</p>")
            paragraph.clear()

    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            flush()
            end = next(
                (j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), len(lines)
            )
            body.append(f"<pre><code>{html.escape(chr(10).join(lines[i + 1 : end]))}</code></pre>")
            i = end + 1
            continue
        if line.startswith("|"):
            flush()
            end = next(
                (j for j in range(i, len(lines)) if not lines[j].startswith("|")), len(lines)
            )
            body.append(_table(lines[i:end]))
            i = end
            continue
        if line.startswith("- "):
            flush()
            end = next(
                (j for j in range(i, len(lines)) if not lines[j].startswith("- ")), len(lines)
            )
            items = "".join(f"<li>{_inline(item[2:])}</li>" for item in lines[i:end])
            body.append(f"<ul>{items}</ul>")
            i = end
            continue
        heading = re.match(r"^(#{1,6}) (.*)$", line)
        image = _IMAGE.match(line.strip())
        if heading or image or not line.strip():
            flush()
        if heading:
            level = len(heading.group(1))
            body.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
        elif image:
            body.append(_image(folder, image["src"], image["alt"], embedded))
        elif line.strip():
            paragraph.append(line.strip())
        i += 1
    flush()
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


def write_html_report(
    markdown: str,
    folder: Path,
    name: str = "report.html",
    embedded: frozenset[str] = EMBEDDED_PLOTS,
) -> Path:
    """Write :func:`render_html` of ``markdown`` to ``folder/name``; return its path."""
    path = folder / name
    path.write_text(render_html(markdown, folder, embedded), encoding="utf-8")
    return path


def _table(rows: list[str]) -> str:
    cells = [[c.strip() for c in row.strip().strip("|").split("|")] for row in rows]
    head, rest = cells[0], [r for r in cells[1:] if not all(set(c) <= set("-: ") for c in r)]
    out = ["<table>", "<tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>" for row in rest]
    return "\n".join([*out, "</table>"])


def _image(folder: Path, src: str, alt: str, embedded: frozenset[str]) -> str:
    """Embed ``src`` when it is one of seahinf's plots in ``folder``; else say its alt text."""
    if src not in embedded:
        return f"<p><em>{html.escape(alt)}</em></p>"
    path = folder / src
    if path.is_symlink() or not path.is_file():
        return f"<p><em>{html.escape(alt)} ({html.escape(src)} not written)</em></p>"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _inline(text: str) -> str:
    parts, last = [], 0
    for match in _INLINE.finditer(text):
        parts.append(html.escape(text[last : match.start()]))
        if match["escaped"] is not None:
            parts.append(html.escape(match["escaped"]))
        elif match["bold"] is not None:
            parts.append(f"<strong>{html.escape(match['bold'])}</strong>")
        elif match["href"] is not None and not _inside_folder(match["href"]):
            parts.append(html.escape(match[0]))  # a page never links off the folder
        elif match["href"] is not None:
            href = match["href"].removesuffix(".md") + (
                ".html" if match["href"].endswith(".md") else ""
            )
            parts.append(f'<a href="{html.escape(href)}">{_inline(match["text"])}</a>')
        else:
            parts.append(f"<code>{html.escape(match['code'])}</code>")
        last = match.end()
    parts.append(html.escape(text[last:]))
    return "".join(parts)


def _inside_folder(href: str) -> bool:
    """True for a relative path below the page's folder: no ``/`` or ``\\`` start (``//host``
    is another site), no backslash, no ``..``."""
    return not href.startswith(("/", "\\")) and "\\" not in href and ".." not in href.split("/")
