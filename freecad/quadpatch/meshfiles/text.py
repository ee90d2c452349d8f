"""Byte-level tools shared by the text readers (OBJ, ASCII STL, ASCII PLY, OFF).

Why numpy on the raw bytes: a Python loop over the lines of a file costs about
a microsecond a line, seconds for a million-triangle mesh; these functions work
on whole arrays.  Numbers are converted by numpy's parser, which rounds
correctly (the same digits give the same double as Python's ``float``), after a
character check and with a separator that make a half-read token impossible:
either every token is one number, or the first one that is not is named with
its line.
"""
import warnings

import numpy as np

from ..core.model import MeshError

WHITESPACE = b" \t\r\n\v\f"
IS_SPACE = np.zeros(256, dtype=bool)
IS_SPACE[list(WHITESPACE)] = True
#: a keyword ends at whitespace or NUL (ASCII STL files padded with NUL bytes)
_TERM = IS_SPACE.copy()
_TERM[0] = True
_FLOAT_OK = IS_SPACE.copy()
_FLOAT_OK[list(b"0123456789+-.eE")] = True
_INT_OK = IS_SPACE.copy()
_INT_OK[list(b"0123456789+-")] = True
_LOWER = np.arange(256, dtype=np.uint8)
_LOWER[65:91] += 32
_NEWLINE, _COMMA = 10, 44
#: bytes kept after the final newline so that look-ahead never runs off the end
_PAD = 16


def _span_mask(size, begin, end):
    """(size,) bool, True on every byte of the disjoint ranges [begin, end)."""
    step = np.zeros(size + 1, dtype=np.int8)
    step[begin] += 1              # each array holds distinct offsets
    step[end] -= 1
    return np.cumsum(step[:-1], dtype=np.int8).astype(bool)


def blank_from(buf, marks, stops):
    """Set to spaces, in place, every byte from each True of ``marks`` up to (not including) the next stop.

    buf: (B,) uint8; marks: (B,) bool; stops: (S,) increasing offsets, the
    last one after every mark.  Used for '#' comments (stops: newlines) and
    the '/vt/vn' part of OBJ corners (stops: whitespace).
    """
    at = np.flatnonzero(marks)
    if len(at):
        until = stops[np.searchsorted(stops, at)]
        until, first = np.unique(until, return_index=True)   # the first mark before a stop covers the rest
        buf[_span_mask(len(buf), at[first], until)] = ord(" ")


class Lines:
    """A text file's bytes as a numpy array, cut into lines.

    buf:   (B,) uint8, the bytes with a final newline added and padding after it
    end:   (L,) int64, offset of each line's newline
    start: (L,) int64, offset of each line's first byte
    first: (L,) int64, offset of each line's first non-blank byte (its newline for a blank line)
    Line numbers in messages count the lines of the original file from
    ``first_line`` (the body of a PLY file starts after its header).
    """

    def __init__(self, data, first_line=1):
        if b"\n" not in data:
            data = data.replace(b"\r", b"\n")        # old Mac line ends; a CR before LF is whitespace
        n = len(data) + (not data.endswith(b"\n"))
        self.buf = np.full(n + _PAD, ord(" "), dtype=np.uint8)
        self.buf[:len(data)] = np.frombuffer(data, dtype=np.uint8)
        self.buf[n - 1] = _NEWLINE
        self.first_line = first_line
        self._original_ends = None
        self._cut()

    def _cut(self):
        """Find the lines of ``buf`` and the first non-blank byte of each."""
        self.end = np.flatnonzero(self.buf[:-_PAD] == _NEWLINE)
        self.start = np.concatenate([[0], self.end[:-1] + 1])
        first = self.start.copy()
        todo = np.flatnonzero(IS_SPACE[self.buf[first]] & (first < self.end))
        while len(todo):                     # one step per column of indentation
            first[todo] += 1
            todo = todo[IS_SPACE[self.buf[first[todo]]] & (first[todo] < self.end[todo])]
        self.first = first

    def __len__(self):
        return len(self.end)

    def join_continued(self):
        """Join every line ending in a backslash with the next (OBJ); line numbers stay the file's."""
        b = self.buf
        at = np.flatnonzero(b[:-_PAD] == ord("\\"))
        newline = at + 1 + (b[at + 1] == ord("\r"))
        at, newline = at[b[newline] == _NEWLINE], newline[b[newline] == _NEWLINE]
        if len(at):
            self._original_ends = self.end
            b[_span_mask(len(b), at, newline + 1)] = ord(" ")
            self._cut()

    def blank_comments(self, char=b"#"):
        """Turn everything from ``char`` to the end of its line into spaces."""
        marks = self.buf == ord(char)
        if marks.any():
            blank_from(self.buf, marks, self.end)
            self._cut()

    def lineno(self, line):
        """The file's 1-based number of line index ``line`` (an int)."""
        ends = self.end if self._original_ends is None else self._original_ends
        return int(np.searchsorted(ends, self.start[line])) + self.first_line

    def text(self, line, limit=40):
        """Line index ``line`` without its indentation, cut to ``limit`` characters, for a message."""
        raw = bytes(self.buf[self.first[line]:self.end[line]]).rstrip()
        shown = raw[:limit].decode("utf-8", "replace")
        return shown + ("..." if len(raw) > limit else "")

    def keywords(self, words, fold_case=False):
        """(L,) int64: for each line the index in ``words`` of its first word, -1 if none, -2 if blank.

        A word (at most 8 bytes) matches when the line's first non-blank
        bytes are the word followed by whitespace or NUL.  ``fold_case``:
        compare lower-cased.  The first 8 bytes of every line are compared as
        one 64-bit number per word.
        """
        every = np.ndarray((len(self.buf) - 8,), dtype="<u8", buffer=self.buf, strides=(1,))
        key = every[self.first]                       # the 8 bytes from each line's first non-blank one
        if fold_case:
            key = _LOWER[key.view(np.uint8)].view("<u8")
        codes = np.full(len(self), -1, dtype=np.int64)
        codes[self.first == self.end] = -2
        for k, word in enumerate(words):
            n = len(word)
            mask = np.uint64((1 << (8 * n)) - 1)
            hit = _TERM[self.buf[self.first + n]] & ((key & mask) == np.uint64(int.from_bytes(word, "little")))
            codes[hit & (codes == -1)] = k
        return codes

    def payload(self, rows, skip=0):
        """(P,) uint8: the bytes of lines ``rows`` from ``skip`` bytes after their first non-blank one,
        each followed by its newline (rows in increasing order)."""
        begin = np.minimum(self.first[rows] + skip, self.end[rows])
        return self.buf[_span_mask(len(self.buf), begin, self.end[rows] + 1)]

    def numbers(self, rows, skip=0, integer=False, payload=None):
        """(values (K,), counts (R,)): the whitespace-separated numbers of lines ``rows``.

        rows: (R,) increasing line indices; ``skip`` bytes of each (a keyword)
        are left out.  values: float64, or int64 if ``integer``; counts: how
        many numbers each row holds.  MeshError "line N: ..." names the first
        token that is not a number (nan and inf included).
        """
        rows = np.asarray(rows, dtype=np.int64)
        p = self.payload(rows, skip) if payload is None else payload
        if len(rows) == 0:
            return np.zeros(0, np.int64 if integer else np.float64), np.zeros(0, np.int64)
        ws = IS_SPACE[p]
        starts = ~ws
        starts[1:] &= ws[:-1]
        token_at = np.flatnonzero(starts)
        counts = np.diff(np.searchsorted(token_at, np.flatnonzero(p == _NEWLINE)), prepend=0)
        allowed = (_INT_OK if integer else _FLOAT_OK)[p]
        if not allowed.all():
            self._refuse_token(rows, p, int(np.flatnonzero(~allowed)[0]), integer)
        values = _parse(p, ws, np.int64 if integer else np.float64)
        if len(values) != counts.sum() or not (integer or np.isfinite(values).all()):
            bad = len(values) if len(values) != counts.sum() else int(np.flatnonzero(~np.isfinite(values))[0])
            self._refuse_token(rows, p, int(token_at[max(bad - 1, 0)]), integer)
        return values, counts

    def coordinates(self, rows, allowed, skip=0, needs="3 coordinates"):
        """(R, 3) float64: the first three numbers of each of lines ``rows``, which must hold one of the
        ``allowed`` counts of numbers (after ``skip`` bytes); MeshError "line N: a vertex needs <needs>, ..." """
        values, counts = self.numbers(rows, skip)
        bad = np.flatnonzero(~np.isin(counts, allowed))
        if len(bad):
            r = int(bad[0])
            raise MeshError(f"line {self.lineno(rows[r])}: a vertex needs {needs}, found {counts[r]} numbers "
                            f"in '{self.text(rows[r])}'")
        return values[rows_of(counts, 3)]

    def _refuse_token(self, rows, p, pos, integer):
        """Raise MeshError naming the first bad token of the row of payload ``p`` holding byte ``pos``, or the next."""
        row_ends = np.flatnonzero(p == _NEWLINE)
        r = row_at(p, pos)
        for k in range(r, min(r + 2, len(rows))):
            begin = int(row_ends[k - 1]) + 1 if k else 0
            for tok in bytes(p[begin:row_ends[k]]).split():
                reason = token_fault(tok, integer)
                if reason:
                    raise MeshError(f"line {self.lineno(rows[k])}: {reason}")
        raise MeshError(f"line {self.lineno(rows[r])}: cannot read the numbers of '{self.text(rows[r])}'")


def token_fault(tok, integer=False):
    """Why ``tok`` (bytes) is not one number (a whole one if ``integer``), or None if it is."""
    shown = tok[:30].decode("utf-8", "replace")
    try:
        value = int(tok) if integer else float(tok)
    except ValueError:
        if b"," in tok and not integer:
            return f"'{shown}' is not a number (the decimal separator must be '.')"
        if integer:
            return f"'{shown}' is not a whole number"
        return f"'{shown}' is not a number"
    if b"_" in tok:
        return f"'{shown}' is not a number"
    if not integer and not np.isfinite(value):
        return f"'{shown}' is not a finite number"
    return None


def _parse(p, ws, dtype):
    """Numbers of payload ``p`` (ws: its whitespace mask), one comma between tokens so none is half read."""
    keep = ~ws
    keep[1:] |= ws[1:] & ~ws[:-1]            # the first blank after each token becomes its comma
    q = np.where(ws, np.uint8(_COMMA), p)[keep]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return np.fromstring(q.tobytes(), dtype=dtype, sep=",")


def row_at(p, pos):
    """Index of the row of payload ``p`` (rows end in newlines) that holds byte ``pos``."""
    return int(np.searchsorted(np.flatnonzero(p == _NEWLINE), pos))


def rows_of(counts, width):
    """(R, width) indices into a flat value array of the first ``width`` values of each row; counts: (R,)."""
    offsets = np.cumsum(counts) - counts
    return offsets[:, None] + np.arange(width)
