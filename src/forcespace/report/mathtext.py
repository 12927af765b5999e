"""The maths of the report's captions as HTML: ``$\\eta_r$`` becomes η<sub>r</sub>.

Captions and titles are written with matplotlib's ``$...$`` mathtext (the figures
share their labels); the page has no TeX engine (it is read offline), so
:func:`math_html` turns each ``$...$`` span into Unicode with ``<sub>`` and
``<sup>``, and HTML-escapes the text around it. It knows the commands the report's
labels use (Greek letters, ``\\mathcal``, ``\\dot``, ``\\vec``, ``\\langle``, relations);
an unknown command loses its backslash, so no raw LaTeX reaches the page.

>>> math_html(r"$\\eta_r$ against $\\sigma_{xy}/\\sigma_0$")
'η<sub>r</sub> against σ<sub>xy</sub>/σ<sub>0</sub>'
>>> math_html(r"$\\mathcal{N}_1$ (tiling) & more")
'𝒩<sub>1</sub> (tiling) &amp; more'
>>> math_html(r"$\\mu(\\mu-\\mu_c)^{-2}$")
'μ(μ−μ<sub>c</sub>)<sup>−2</sup>'
>>> math_text(r"$\\dot\\gamma/\\dot\\gamma_0$")
'γ̇/γ̇0'
"""

from __future__ import annotations

import html
import re

__all__ = ["math_html", "math_text"]

_SYMBOLS: dict[str, str] = {
    "alpha": "α",
    "beta": "β",
    "gamma": "γ",
    "delta": "δ",
    "epsilon": "ε",
    "varepsilon": "ε",
    "eta": "η",
    "theta": "θ",
    "kappa": "κ",
    "lambda": "λ",
    "mu": "μ",
    "nu": "ν",
    "xi": "ξ",
    "pi": "π",
    "rho": "ρ",
    "sigma": "σ",
    "tau": "τ",
    "phi": "φ",
    "varphi": "φ",
    "chi": "χ",
    "psi": "ψ",
    "omega": "ω",
    "Gamma": "Γ",
    "Delta": "Δ",
    "Theta": "Θ",
    "Sigma": "Σ",
    "Phi": "Φ",
    "Omega": "Ω",
    "langle": "⟨",
    "rangle": "⟩",
    "leq": "≤",
    "le": "≤",
    "geq": "≥",
    "ge": "≥",
    "sim": "∼",
    "approx": "≈",
    "pm": "±",
    "times": "×",
    "cdot": "·",
    "partial": "∂",
    "int": "∫",
    "infty": "∞",
    "circ": "°",
    "to": "→",
    "propto": "∝",
    "min": "min",
    "max": "max",
    "ln": "ln",
    "exp": "exp",
    "log": "log",
    ",": "\u2009",
    ";": "\u2005",
    "!": "",
    " ": " ",
    "quad": "\u2003",
}
_CALLIGRAPHIC: dict[str, str] = {
    "A": "𝒜",
    "C": "𝒞",
    "D": "𝒟",
    "G": "𝒢",
    "I": "ℐ",
    "N": "𝒩",
    "P": "𝒫",
    "S": "𝒮",
}
_ACCENTS: dict[str, str] = {"dot": "\u0307", "vec": "\u20d7", "hat": "\u0302", "bar": "\u0304"}
_TEXT_COMMANDS = ("mathrm", "text", "mathit", "mathbf", "rm", "operatorname")

_TOKEN = re.compile(r"\\([A-Za-z]+|.)|[_^]|\{|\}|[^\\_^{}]")


def _group(tokens: list[str], k: int) -> tuple[list[str], int]:
    """The argument starting at token ``k``: a ``{...}`` group or one token."""
    while k < len(tokens) and tokens[k] == " ":
        k += 1
    if k >= len(tokens):
        return [], k
    if tokens[k] != "{":
        return [tokens[k]], k + 1
    depth, start = 1, k + 1
    k += 1
    while k < len(tokens) and depth:
        depth += {"{": 1, "}": -1}.get(tokens[k], 0)
        k += 1
    return tokens[start : k - 1], k


def _convert(tokens: list[str], tags: bool) -> str:
    out: list[str] = []
    k = 0
    while k < len(tokens):
        tok = tokens[k]
        k += 1
        if tok in ("_", "^"):
            arg, k = _group(tokens, k)
            inner = _convert(arg, tags)
            if tags:
                name = "sub" if tok == "_" else "sup"
                out.append(f"<{name}>{inner}</{name}>")
            else:
                out.append(inner if tok == "_" or len(inner) <= 1 else f"^({inner})")
                if tok == "^" and len(inner) <= 1:
                    out[-1] = inner if inner in ("*", "°") else f"^{inner}"
        elif tok in ("{", "}"):
            continue
        elif tok.startswith("\\"):
            name = tok[1:]
            if name == "mathcal":
                arg, k = _group(tokens, k)
                out.append("".join(_CALLIGRAPHIC.get(c, c) for c in arg))
            elif name in _ACCENTS:
                arg, k = _group(tokens, k)
                out.append(_convert(arg, tags) + _ACCENTS[name])
            elif name in _TEXT_COMMANDS:
                arg, k = _group(tokens, k)
                out.append(_convert(arg, tags))
            elif name in _SYMBOLS:
                out.append(_SYMBOLS[name])
            else:  # unknown: its name, without the backslash
                out.append(html.escape(name) if tags else name)
        elif tok == "-":
            out.append("−")
        else:
            out.append(html.escape(tok) if tags else tok)
    return "".join(out)


def _spans(text: str, tags: bool) -> str:
    parts = text.split("$")
    if len(parts) % 2 == 0:  # an unpaired $: treat it as text
        parts[-2:] = [parts[-2] + "$" + parts[-1]]
    out = []
    for k, part in enumerate(parts):
        if k % 2:
            out.append(_convert([m.group(0) for m in _TOKEN.finditer(part)], tags))
        elif tags:
            out.append(html.escape(part, quote=False))
        else:
            out.append(part)
    return "".join(out)


def math_html(text: str) -> str:
    """``text`` as HTML: ``$...$`` spans as Unicode with ``<sub>``/``<sup>``, the rest escaped."""
    return _spans(text, tags=True)


def math_text(text: str) -> str:
    """``text`` as plain Unicode (for ``alt`` text and table cells): no tags, no backslashes."""
    return _spans(text, tags=False)
