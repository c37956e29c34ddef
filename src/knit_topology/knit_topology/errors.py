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
    """Input beyond a configured size limit (file bytes, rows, loops, needles)."""

    code = "limit"
