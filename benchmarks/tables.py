"""Tables printed two ways: aligned plain text for the terminal, markdown for notes."""


class Table:
    def __init__(self, title, header, note=""):
        self.title = title
        self.header = list(header)
        self.rows = []
        self.note = note

    def add(self, *cells):
        self.rows.append([cell_text(c) for c in cells])

    def text(self):
        widths = [max(len(r[k]) for r in [self.header] + self.rows) for k in range(len(self.header))]
        # Numbers right-aligned, words left-aligned, so columns of figures line up.
        def line(cells):
            return "  ".join(c.rjust(w) if looks_numeric(c) else c.ljust(w) for c, w in zip(cells, widths)).rstrip()
        out = [self.title, line(self.header), "  ".join("-" * w for w in widths)]
        out += [line(r) for r in self.rows]
        if self.note:
            out.append(self.note)
        return "\n".join(out)

    def markdown(self):
        out = [f"**{self.title}**", "", "| " + " | ".join(self.header) + " |"]
        out.append("|" + "|".join(("---:" if any(looks_numeric(r[k]) for r in self.rows) else ":---")
                                  for k in range(len(self.header))) + "|")
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in self.rows]
        if self.note:
            out += ["", self.note]
        return "\n".join(out)


def looks_numeric(text):
    t = text.replace(",", "").replace("%", "").replace("×", "").replace("x", "").strip()
    return t.replace(".", "", 1).replace("-", "", 1).isdigit()


def cell_text(value):
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, float):
        return seconds(value)
    return str(value)


def seconds(s):
    if s is None:
        return "–"
    if s >= 100:
        return f"{s:.0f}"
    if s >= 10:
        return f"{s:.1f}"
    if s >= 0.1:
        return f"{s:.2f}"
    return f"{s:.3f}"


def percent(fraction):
    return "–" if fraction is None else f"{100 * fraction:.2f} %"


def megabytes(mb):
    return "–" if mb is None else f"{mb:,.0f}"


def ratio(a, b, digits=1):
    if a is None or b in (None, 0):
        return "–"
    return f"{a / b:.{digits}f}×"


def sci(value):
    return "–" if value is None else f"{float(value):.1e}"
