"""Messages to CSV rows, and streaming per-topic CSV files -- the ROS-free core of ``recorder``.

Column order is that of ``ros2 topic echo --csv``: the fields in
``get_fields_and_field_types()`` order, nested messages recursed, arrays as their elements
(an empty array as one empty column, as ``echo --csv`` prints it). Values are ``str()`` of
each element, as ``echo --csv`` prints them (floats therefore round-trip exactly; booleans are
``True``/``False``; a ``byte`` field reads ``b'\\x00'``). So a row after the leading ``time``
column is the line ``ros2 topic echo --csv`` prints for that message (up to CSV quoting of
strings that contain a comma or a quote).

Column names are the dotted field paths, array elements with their index:
``header.stamp.sec``, ``position[0]``, ``status[1].values[0].key``; an empty array is
``name[]``.

``TopicCsv`` streams one topic to ``<dir>/<file>.csv`` (``file_stem_for_topic``: ``/iajr/encoder``
-> ``iajr.encoder``): header row, then one row per message, flushed every ``flush_period``
seconds of wall time (bounded memory on any run length; after a crash at most that much is
lost, after Ctrl-C/SIGTERM nothing). When the flattened layout changes (an array of another
length, e.g. ``/diagnostics`` from different publishers) the row goes to a sibling file
``<file>~2.csv``, ``~3`` ... with its own header, so every file stays rectangular.
"""

from __future__ import annotations

import array
import csv
import os
import time
from typing import Any, Dict, List, Tuple

__all__ = ['flatten', 'column_names', 'row_values', 'file_stem_for_topic', 'TopicCsv',
           'read_csv', 'TIME_COLUMN']

TIME_COLUMN = 'time'

try:                         # numpy arrays appear for fixed-size array fields
    import numpy as _np
    _ARRAYS: Tuple[type, ...] = (list, tuple, array.array, _np.ndarray)
    _NUMBER: Tuple[type, ...] = (bool, bytes, float, int, str, _np.number)
except ImportError:          # pragma: no cover
    _ARRAYS = (list, tuple, array.array)
    _NUMBER = (bool, bytes, float, int, str)


def _is_message(v: Any) -> bool:
    return hasattr(v, 'get_fields_and_field_types')


_FIELDS: Dict[type, Tuple[str, ...]] = {}


def _field_names(msg) -> Tuple[str, ...]:
    """The message's field names in order (cached per generated class: the fields of a
    generated class never change; ``get_fields_and_field_types()`` copies a dict per call)."""
    cls = type(msg)
    names = _FIELDS.get(cls)
    if names is None:
        names = tuple(msg.get_fields_and_field_types().keys())
        if hasattr(cls, 'SLOT_TYPES'):          # generated classes only (not test doubles)
            _FIELDS[cls] = names
    return names


def _walk(msg, prefix: str, names: List[str], values: List[str]) -> None:
    for name in _field_names(msg):
        _value(getattr(msg, name), prefix + name, names, values)


def _value(v, path: str, names: List[str], values: List[str]) -> None:
    t = type(v)
    if t is float or t is int or t is bool or t is str:     # the common case, first
        names.append(path)
        values.append(str(v))
        return
    if isinstance(v, _ARRAYS):
        if len(v) == 0:
            names.append(path + '[]')
            values.append('')
            return
        for i, item in enumerate(v):
            _value(item, f'{path}[{i}]', names, values)
        return
    if isinstance(v, _NUMBER):
        names.append(path)
        values.append(str(v))
        return
    if _is_message(v):
        _walk(v, path + '.', names, values)
        return
    names.append(path)
    values.append(str(v))


def flatten(msg) -> Tuple[List[str], List[str]]:
    """``(column names, values)`` of one message in ``ros2 topic echo --csv`` order."""
    names: List[str] = []
    values: List[str] = []
    _walk(msg, '', names, values)
    return names, values


def column_names(msg) -> List[str]:
    return flatten(msg)[0]


def row_values(msg) -> List[str]:
    return flatten(msg)[1]


def file_stem_for_topic(topic: str) -> str:
    """``/iajr/encoder`` -> ``iajr.encoder`` (``.`` cannot occur in a ROS name, so the mapping
    is one to one)."""
    stem = topic.strip('/').replace('/', '.')
    return stem or 'root'


class TopicCsv:
    """Streams one topic's messages to CSV files (see the module docstring)."""

    def __init__(self, directory: str, topic: str, flush_period: float = 1.0,
                 max_layouts: int = 16, clock=time.monotonic):
        self.directory = os.fspath(directory)
        self.topic = topic
        self.stem = file_stem_for_topic(topic)
        self.flush_period = float(flush_period)
        self.max_layouts = int(max_layouts)
        self._clock = clock
        self._layouts: Dict[Tuple[str, ...], Tuple[Any, Any, str]] = {}
        self._last_flush = clock()
        self.rows = 0
        self.dropped = 0           # rows of layouts beyond max_layouts
        self.closed = False

    @property
    def files(self) -> List[str]:
        return [path for _, _, path in self._layouts.values()]

    def _open(self, names: Tuple[str, ...]):
        k = len(self._layouts) + 1
        fname = f'{self.stem}.csv' if k == 1 else f'{self.stem}~{k}.csv'
        path = os.path.join(self.directory, fname)
        fh = open(path, 'w', encoding='utf-8', newline='')
        writer = csv.writer(fh, lineterminator='\n')
        writer.writerow((TIME_COLUMN,) + names)
        entry = (fh, writer, path)
        self._layouts[names] = entry
        return entry

    def write(self, t: float, msg) -> bool:
        """Append one message received at ROS time ``t`` [s]. False if dropped."""
        if self.closed:
            return False
        names, values = flatten(msg)
        key = tuple(names)
        entry = self._layouts.get(key)
        if entry is None:
            if len(self._layouts) >= self.max_layouts:
                self.dropped += 1
                return False
            entry = self._open(key)
        entry[1].writerow([repr(float(t))] + values)
        self.rows += 1
        now = self._clock()
        if now - self._last_flush >= self.flush_period:
            self.flush()
        return True

    def flush(self) -> None:
        for fh, _, _ in self._layouts.values():
            fh.flush()
        self._last_flush = self._clock()

    def close(self) -> None:
        if self.closed:
            return
        for fh, _, _ in self._layouts.values():
            try:
                fh.flush()
                os.fsync(fh.fileno())
            except (OSError, ValueError):
                pass
            fh.close()
        self.closed = True


def read_csv(path) -> Tuple[List[str], List[List[str]]]:
    """``(header, rows)`` of a recorded CSV file (values as strings)."""
    with open(path, 'r', encoding='utf-8', newline='') as fh:
        rd = csv.reader(fh)
        header = next(rd)
        return header, [r for r in rd]
