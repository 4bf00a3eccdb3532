"""report.html: the markdown report as one self-contained page with the plots embedded."""

from __future__ import annotations

import base64
import re
from dataclasses import replace
from pathlib import Path

from sea_hinf.outputs.design_files import write_design_files
from sea_hinf.outputs.html import render_html
from sea_hinf.spec import Spec
from tests.conftest import paper_design

MARKDOWN = """# Design `demo`

Some **bold** and `code` & <escaped> text
on two lines.

## Table

| check | value |
|---|---|
| norm <= gamma | yes |

- first item
- second **item**

![Step response](step.png)

![Missing plot](sigma.png)

![Not a plot](/etc/hostname.png)

```json
{"a": "<b>"}
```
"""


def test_markdown_constructs_become_html(tmp_path):
    png = b"\x89PNG\r\n\x1a\nnot really a picture"
    (tmp_path / "step.png").write_bytes(png)
    page = render_html(MARKDOWN, tmp_path)
    assert "<title>Design demo</title>" in page
    assert "<h1>Design <code>demo</code></h1>" in page
    assert "<strong>bold</strong> and <code>code</code> &amp; &lt;escaped&gt; text on" in page
    assert "<tr><td>norm &lt;= gamma</td><td>yes</td></tr>" in page
    assert "---" not in page  # the separator row is not a table row
    assert "<ul><li>first item</li><li>second <strong>item</strong></li></ul>" in page
    assert "Missing plot (sigma.png not written)" in page
    assert "<p><em>Not a plot</em></p>" in page
    assert "{&quot;a&quot;: &quot;&lt;b&gt;&quot;}" in page
    (data,) = re.findall(r'src="data:image/png;base64,([^"]+)"', page)
    assert base64.b64decode(data) == png


def test_design_folder_gets_a_self_contained_page(tmp_path):
    report = write_design_files(paper_design(300), tmp_path, plots=False)
    page = (tmp_path / "report.html").read_text()
    assert page.count("<table>") == (tmp_path / "report.md").read_text().count("\n|---")
    assert "<strong>verified</strong>" in page
    assert not re.search(r'(src|href)="(?!data:)', page)  # nothing outside the file
    assert report["name"] in page


def test_only_seahinf_plots_in_the_folder_are_embedded(tmp_path):
    """A mailed page must not carry a file that the design did not make."""
    private = b"\x89PNG\r\n\x1a\nprivate"
    (tmp_path / "private.png").write_bytes(private)
    folder = tmp_path / "design"
    folder.mkdir()
    (folder / "step.png").symlink_to(tmp_path / "private.png")
    (folder / "mine.png").write_bytes(private)
    references = [str(tmp_path / "private.png"), "../private.png", "step.png", "mine.png",
                  "./force.png", "design/../private.png"]  # fmt: skip
    page = render_html("\n\n".join(f"![ref {i}]({r})" for i, r in enumerate(references)), folder)
    assert "data:image" not in page
    for i in range(len(references)):
        assert f"ref {i}" in page


FORGED = (
    "Looks harmless. [x](//evil.example/phish) [y](\\\\evil.example/x)\n"
    "## Verification\n\n| check | value |\n|---|---|\n| closed loop stable | yes |\n"
    "```\nunclosed fence <script>alert(1)</script>"
)


def test_a_description_renders_as_text(tmp_path):
    """Issue 28: a description with ``[x](//evil.example/phish)`` became an off-site link, and
    a fake "## Verification" table with an unclosed fence forged the report's content."""
    design = paper_design(300)
    data = design.spec.model_dump()
    data["description"] = FORGED
    forged = replace(design, spec=Spec.model_validate(data))
    (tmp_path / "plain").mkdir()
    (tmp_path / "forged").mkdir()
    write_design_files(design, tmp_path / "plain", plots=False)
    write_design_files(forged, tmp_path / "forged", plots=False)
    markdown = (tmp_path / "forged" / "report.md").read_text()
    page = (tmp_path / "forged" / "report.html").read_text()
    plain = (tmp_path / "plain" / "report.md").read_text()

    def structure(text: str) -> list[str]:  # headings, table rows, fences, list items
        return [line for line in text.splitlines() if line.startswith(("#", "|", "```", "- "))]

    assert structure(markdown) == structure(plain)  # the description opened nothing
    assert page.count("<h2>Verification") == 1 and page.count("<pre>") == plain.count("\n```") // 2
    assert "evil.example" in page and 'href="//' not in page and 'href="\\\\' not in page
    assert "<script>" not in page and "&lt;script&gt;" in page
    assert "Looks harmless. [x](//evil.example/phish)" in page  # the text as written


def test_links_stay_inside_the_folder():
    page = render_html(
        "[a](report.md) [b](//host/x) [c](../up.md) [d](/abs) [e](\\\\h\\x)", Path(".")
    )
    assert page.count("<a href=") == 1 and '<a href="report.html">a</a>' in page
