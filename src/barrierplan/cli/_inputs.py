"""Reading the command line's input files: bytes in, one clear `Error` out on anything bad.

Files are read as bytes and decoded here, so that bytes that are not UTF-8 are reported
with the file and the byte offset (never a ``UnicodeDecodeError``); JSON that nests
deeper than Python's recursive reader can follow is reported with its depth (never a
``RecursionError``). Batch files are split on ``\\n`` as bytes and each line is decoded
on its own, so a bad line is answered in place and the lines after it still are.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator

from barrierplan.errors import Error

__all__ = ["JSON_MAX_DEPTH", "batch_lines", "decode", "formula_argument", "load_json", "read_bytes"]

# Python's json module recurses once per nesting level; a file this deep always parses
# (deeper ones may, or are refused with their depth).
JSON_MAX_DEPTH = 500


def read_bytes(path: str, what: str, error: type[Error] = Error) -> bytes:
    """The bytes of ``path`` (``-``: standard input); an unreadable file raises ``error``."""
    try:
        if path == "-":
            return sys.stdin.buffer.read()
        with open(path, "rb") as fh:
            return fh.read()
    except OSError as exc:
        raise error(f"cannot read {what} {path!r}: {exc.strerror}; check the path") from None


def decode(data: bytes, where: str, error: type[Error] = Error, line_offset: int | None = None) -> str:
    """``data`` decoded as UTF-8; otherwise ``error`` naming the first bad byte's offset.

    ``line_offset`` is where ``data`` starts in its file when it is one line of it.
    """
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = data[exc.start]
        if line_offset is None:
            at = f"byte offset {exc.start}"
        else:
            at = f"byte offset {line_offset + exc.start} of the file, byte {exc.start + 1} of the line"
        raise error(
            f"{where} is not UTF-8: byte 0x{bad:02x} at {at} ({exc.reason}); save the file as UTF-8"
        ) from None


def load_json(text: str, where: str, error: type[Error] = Error):
    """``json.loads(text)``; malformed or too deeply nested JSON raises ``error``."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(
            f"{where} is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}; "
            "fix the malformed JSON there"
        ) from None
    except RecursionError:
        raise error(
            f"{where} nests JSON arrays and objects {_json_depth(text)} levels deep; "
            f"at most {JSON_MAX_DEPTH} levels are supported (barrierplan's formats need five at most)"
        ) from None
    except ValueError as exc:  # e.g. an integer literal longer than Python converts
        reason = str(exc).split(";")[0]
        raise error(
            f"{where} holds a JSON value barrierplan cannot read ({reason}); "
            "no field of its formats needs one"
        ) from None


def _json_depth(text: str) -> int:
    """The deepest nesting of arrays and objects in ``text`` (strings skipped)."""
    depth = deepest = 0
    in_string = escaped = False
    for c in text:
        if in_string:
            if escaped:
                escaped = False
            elif c == "\\":
                escaped = True
            elif c == '"':
                in_string = False
        elif c == '"':
            in_string = True
        elif c in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif c in "]}":
            depth -= 1
    return deepest


def batch_lines(path: str, what: str) -> Iterator[tuple[int, object]]:
    """Yield ``(line number, parsed JSON value or Error)`` for each non-blank line of ``path``.

    Read as bytes and split on ``\\n`` (``-``: standard input, line by line as it comes);
    a line that is not UTF-8 or not JSON is yielded as the `Error` that describes it.
    An unreadable file raises `Error` before any line.
    """
    if path == "-":
        stream = sys.stdin.buffer
        close = False
    else:
        try:
            stream = open(path, "rb")
        except OSError as exc:
            raise Error(f"cannot read {what} {path!r}: {exc.strerror}; check the path") from None
        close = True
    offset = 0
    try:
        for lineno, raw in enumerate(stream, 1):
            start, offset = offset, offset + len(raw)
            if not raw.strip():
                continue
            where = f"line {lineno}"
            try:
                yield lineno, load_json(decode(raw, where, line_offset=start), where)
            except Error as exc:
                yield lineno, exc
    finally:
        if close:
            stream.close()


def formula_argument(text: str, what: str = "the formula argument") -> str:
    """``text`` from the command line, refused if it held bytes that are not UTF-8.

    Python keeps such bytes as lone surrogates (``surrogateescape``); they would fail
    later, when printed.
    """
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        offset = len(text[: exc.start].encode("utf-8"))
        c = text[exc.start]
        bad = f"byte 0x{ord(c) - 0xDC00:02x}" if "\udc80" <= c <= "\udcff" else f"{c!r}"
        raise Error(
            f"{what} is not UTF-8: {bad} at byte offset {offset}; pass it as UTF-8 text"
        ) from None
    return text
