"""Text from outside (file names, ir.json's names, warnings and source) made safe where it is shown.

One rule underneath (`display`): one printable line, so that a name can neither clear a terminal
(ANSI escapes), forge a verdict line (a newline), nor reorder text (bidirectional controls); then
what each medium needs on top: Markdown escapes or a code span for reports and READMEs, and `$`
escaped for Matplotlib, which reads `$...$` as mathtext (M9, M16, L7).
"""

from __future__ import annotations

import re
import unicodedata

#: Unicode categories shown as '?': controls (ESC, newline, DEL), format characters (bidirectional
#: overrides, zero-width ones), surrogates (a non-UTF-8 byte of a file name) and line separators.
_HIDDEN = ("Cc", "Cf", "Cs", "Zl", "Zp")
#: Characters with a meaning in Markdown or HTML text: escaped with a backslash.
_MARKDOWN = re.compile(r"([\\`*_\[\]<>&|#!~])")


def display(text: object, undecodable: str = "\ufffd") -> str:
    """`text` as one printable line: bytes that are not UTF-8 (a file name's, kept by Python as
    surrogates) become `undecodable` (U+FFFD, or '?' where a report always wrote '?'), control and
    format characters '?'."""
    s = str(text).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    s = s.replace("\ufffd", undecodable) if undecodable != "\ufffd" else s
    return "".join("?" if unicodedata.category(ch) in _HIDDEN else ch for ch in s)


def markdown(text: object) -> str:
    """`text` as literal Markdown text: no link, image, HTML, emphasis or table cell can start in it."""
    return _MARKDOWN.sub(r"\\\1", display(text))


def code_span(text: object) -> str:
    """`text` as a Markdown code span whose fence is longer than any run of backticks inside it
    (CommonMark), so nothing in it closes the span; plain text shows as `text`."""
    s = display(text)
    fence = "`" * (max((len(m) for m in re.findall(r"`+", s)), default=0) + 1)
    pad = " " if s.startswith("`") or s.endswith("`") else ""
    return f"{fence}{pad}{s}{pad}{fence}"


def plot_text(text: object) -> str:
    """`text` for a Matplotlib title or label: one line, every `$` literal (no mathtext)."""
    return display(text).replace("$", r"\$")
