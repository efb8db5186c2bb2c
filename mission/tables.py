"""Tables that fit the terminal: cell text wraps (long words fold), column names are never cut.

rich's own ``Table`` shrinks the widest columns when a table is wider than the terminal, down
to cutting words with an ellipsis ("confirm…", "cylinde…" at 80 columns). ``FitTable`` chooses
the column widths itself before rich draws: the natural widths when they fit, else the widest
columns are narrowed first, never below the longest word of their header (and, while there is
room, of their cells); what does not fit then wraps onto more lines.
"""

from __future__ import annotations

from rich.cells import cell_len
from rich.measure import Measurement
from rich.table import Table


def _longest_word(text) -> int:
    plain = getattr(text, "plain", text)
    return max((cell_len(w) for w in str(plain).split()), default=0)


def _narrow(widths: list[int], floors: list[int], excess: int) -> int:
    """Narrow the widest column above its floor by one cell at a time; returns the excess left."""
    while excess > 0:
        above = [i for i, (w, f) in enumerate(zip(widths, floors)) if w > f]
        if not above:
            break
        i = max(above, key=lambda k: (widths[k], k))
        widths[i] -= 1
        excess -= 1
    return excess


class FitTable(Table):
    """A rich ``Table`` whose column names stay whole (see the module docstring). Columns are
    added with ``overflow="fold"`` by ``fit_table``: a word longer than its column is folded,
    not cut."""

    def _fit_widths(self, console, options) -> list[int] | None:
        columns = self.columns
        if not columns:
            return None
        pad = self.padding[1] + self.padding[3]
        extra = (2 if self.box and self.show_edge else 0) + (len(columns) - 1 if self.box else 0)
        available = options.max_width - extra - pad * len(columns)
        natural, head_floor, cell_floor = [], [], []
        for c in columns:
            if c.width is not None:  # a fixed column keeps its width
                natural.append(c.width)
                head_floor.append(c.width)
                cell_floor.append(c.width)
                continue
            cells = ([c.header] if self.show_header else []) + list(c.cells)
            natural.append(max((Measurement.get(console, options, x).maximum for x in cells), default=1))
            head_floor.append(max(_longest_word(c.header) if self.show_header else 1, c.min_width or 1))
            cell_floor.append(max([head_floor[-1]] + [_longest_word(x) for x in c.cells if isinstance(x, str)]))
        if sum(natural) <= available:
            return None
        widths = list(natural)
        excess = sum(widths) - available
        excess = _narrow(widths, [min(n, f) for n, f in zip(natural, cell_floor)], excess)
        _narrow(widths, [min(n, f) for n, f in zip(natural, head_floor)], excess)
        return widths

    def __rich_console__(self, console, options):
        widths = self._fit_widths(console, options)
        if widths is None:
            yield from super().__rich_console__(console, options)
            return
        saved = [c.width for c in self.columns]
        try:
            for c, w in zip(self.columns, widths):
                c.width = w
            yield from super().__rich_console__(console, options)
        finally:
            for c, w in zip(self.columns, saved):
                c.width = w


def fit_table(*headers: str, **kwargs) -> FitTable:
    """``FitTable`` with these column names, each column wrapping (folding words too long for it)."""
    t = FitTable(**kwargs)
    for h in headers:
        t.add_column(h, overflow="fold")
    return t
