"""Typed errors of the pattern parsers.

Every error names *what* went wrong and *where*: ``source:line:column: message``. Line and
column are 1-based; 0 means "not applicable" and is left out of ``str()``.
"""
from __future__ import annotations


class PatternError(ValueError):
    """Base of every error raised for bad pattern input."""

    code = "pattern"

    def __init__(self, message: str, *, source: str = "<text>", line: int = 0, column: int = 0,
                 code: str | None = None):
        self.message = message
        self.source = source
        self.line = int(line)
        self.column = int(column)
        if code is not None:
            self.code = code
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.source
        if self.line:
            where += f":{self.line}"
            if self.column:
                where += f":{self.column}"
        return f"{where}: {self.message}"

    def __reduce__(self):  # keep pickling (multiprocessing, ROS executors) working
        return (_rebuild, (type(self), self.message, self.source, self.line, self.column, self.code))


def _rebuild(cls, message, source, line, column, code):
    return cls(message, source=source, line=line, column=column, code=code)


class PatternSyntaxError(PatternError):
    """Text that does not follow the grammar (unknown symbol, bad number, unbalanced block...)."""

    code = "syntax"


class PatternEncodingError(PatternError):
    """Bytes that are not UTF-8."""

    code = "encoding"


class MachineError(PatternError):
    """Text that parses but that a knitting machine cannot do (rack limit, empty transfer...)."""

    code = "machine"


class UnsupportedError(PatternError):
    """A valid knitout operation this library does not model (sliders, plating...)."""

    code = "unsupported"


class LimitError(PatternError):
    """Input beyond a work budget (file bytes, rows, loops, transfers, stack height...).

    ``limit`` names the budget (the keyword argument and pattern-node ROS parameter that raises it),
    ``value`` is its current value and ``count`` what the input needs (at least).
    """

    code = "limit"

    def __init__(self, message: str, *, limit: str = "", value: float = 0, count: float = 0, **kw):
        self.limit, self.value, self.count = limit, value, count
        super().__init__(message, **kw)

    def __reduce__(self):
        return (_rebuild_limit, (self.message, self.source, self.line, self.column, self.code, self.limit,
                                 self.value, self.count))


def _rebuild_limit(message, source, line, column, code, limit, value, count):
    return LimitError(message, source=source, line=line, column=column, code=code, limit=limit, value=value,
                      count=count)


def over_limit(what: str, count, limit: str, value, *, source: str, line: int = 0, column: int = 0,
               code: str = "", at_least: bool = False) -> LimitError:
    """The LimitError for ``count`` of ``what`` over the budget ``limit`` = ``value``, saying how to raise it."""
    n = f"at least {count:,}" if at_least else f"{count:,}"
    return LimitError(f"{n} {what}, over the limit {limit}={value:,} (raise it with the {limit}= argument, "
                      f"`knit check --{limit.replace('_', '-')}`, or the pattern node's ROS parameter {limit})",
                      source=source, line=line, column=column, code=code or f"too-many-{limit[4:]}",
                      limit=limit, value=value, count=count)


class PatternWarning:
    """Something a designer may want to know that does not stop the import (knitout says: warn, go on).

    Repeats of one kind are counted, not listed: ``count`` occurrences, the first at ``line``:``column``.
    """

    __slots__ = ("code", "message", "source", "line", "column", "count")

    def __init__(self, code: str, message: str, *, source: str = "<text>", line: int = 0, column: int = 0,
                 count: int = 1):
        self.code, self.message, self.source = code, message, source
        self.line, self.column, self.count = int(line), int(column), int(count)

    def __str__(self) -> str:
        where = self.source
        if self.line:
            where += f":{self.line}"
            if self.column:
                where += f":{self.column}"
        more = f" ({self.count} times; the first is here)" if self.count > 1 else ""
        return f"{where}: warning: {self.message}{more}"

    def __repr__(self) -> str:
        return f"PatternWarning({self.code!r}, {str(self)!r})"

    def __eq__(self, other):
        return isinstance(other, PatternWarning) and all(
            getattr(self, k) == getattr(other, k) for k in self.__slots__)
