"""A self-contained HTML page: inline CSS, figures as base64 PNG data URIs, no script, no external resource."""
from __future__ import annotations

import base64
import html

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif; margin: 0;
       color: #1d1d1f; background: #fafafa; line-height: 1.45; }
main { max-width: 1150px; margin: 0 auto; padding: 1.5rem 2rem 3rem; background: #fff; }
h1 { font-size: 1.6rem; margin: 0 0 .3rem; }
h2 { font-size: 1.25rem; margin: 2.2rem 0 .6rem; border-bottom: 1px solid #ddd; padding-bottom: .2rem; }
p.note { color: #555; font-size: .92rem; }
table { border-collapse: collapse; margin: .6rem 0 1rem; font-size: .9rem; }
th, td { border: 1px solid #d8d8d8; padding: .25rem .6rem; text-align: right; }
th { background: #f1f3f6; }
td.k, th.k { text-align: left; }
table.kv td:first-child { text-align: left; font-weight: 600; background: #f7f8fa; }
table.kv td { text-align: left; }
figure { margin: 1rem 0 1.6rem; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .88rem; color: #444; margin-top: .3rem; }
.ok { color: #fff; background: #2e7d32; padding: .1rem .5rem; border-radius: .25rem; font-weight: 700; }
.warn { color: #1d1d1f; background: #f9a825; padding: .1rem .5rem; border-radius: .25rem; font-weight: 700; }
div.verdict { margin: .6rem 0 .4rem; padding: .5rem .8rem; border: 1px solid #ddd; border-radius: .3rem;
              background: #fbfbfb; }
div.verdict ul { margin: .3rem 0 0 1.2rem; padding: 0; font-size: .92rem; }
.bad { color: #fff; background: #c62828; padding: .1rem .5rem; border-radius: .25rem; font-weight: 700; }
span.sw { display: inline-block; width: .8rem; height: .8rem; border-radius: .15rem; margin-right: .3rem;
          vertical-align: -0.1rem; }
nav a { margin-right: 1rem; font-size: .9rem; }
"""


def esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def figure(png: bytes, caption: str, name: str) -> str:
    """An <img> with the PNG embedded as a data URI, and its caption."""
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure id="fig-{esc(name)}"><img alt="{esc(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{esc(caption)}</figcaption></figure>")


def table(header: list[str], rows: list[list[str]], raw: bool = False, first_left: bool = True) -> str:
    """A table; cells are escaped unless raw (for cells that hold markup built here)."""
    cell = (lambda x: str(x)) if raw else esc
    head = "".join(f'<th class="k">{esc(h)}</th>' if (j == 0 and first_left) else f"<th>{esc(h)}</th>"
                   for j, h in enumerate(header))
    body = "".join("<tr>" + "".join(f'<td class="k">{cell(c)}</td>' if (j == 0 and first_left) else
                                    f"<td>{cell(c)}</td>" for j, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def key_values(rows: list[tuple[str, str]], raw_values: bool = False) -> str:
    """A two-column table of labels and values."""
    cell = (lambda x: str(x)) if raw_values else esc
    body = "".join(f"<tr><td>{esc(k)}</td><td>{cell(v)}</td></tr>" for k, v in rows)
    return f'<table class="kv"><tbody>{body}</tbody></table>'


def swatch(color: str) -> str:
    return f'<span class="sw" style="background:{esc(color)}"></span>'


def section(anchor: str, title: str, body: str) -> str:
    return f'<section id="{esc(anchor)}"><h2>{esc(title)}</h2>{body}</section>'


def note(text: str) -> str:
    return f'<p class="note">{esc(text)}</p>'


def page(title: str, subtitle: str, sections: list[tuple[str, str, str]], header: str = "") -> str:
    """The whole document; sections are (anchor, title, body html); header: markup built here, shown under the
    subtitle (the verdict)."""
    nav = "".join(f'<a href="#{esc(a)}">{esc(t)}</a>' for a, t, _ in sections)
    body = "".join(section(a, t, b) for a, t, b in sections)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{CSS}</style></head>"
            f"<body><main><h1>{esc(title)}</h1><p class=\"note\">{esc(subtitle)}</p>{header}<nav>{nav}</nav>{body}"
            "</main></body></html>\n")
