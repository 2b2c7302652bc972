"""Set parameters in a ROS 2 params file without losing its comments, order or other keys.

PyYAML drops comments on a load/dump round trip, and the robot files in ``config/`` are
documentation as much as data (units, thesis sources on every line). So the value is edited in
the text: the block-style mapping is walked line by line (indentation gives the key path), the
scalar after ``key:`` is replaced and everything else -- the comment after it (kept at its
column where it fits), the other keys, blank lines -- stays byte for byte. No new dependency
(ruamel.yaml would do it too, but one function does not justify it).

Every edit is verified before anything is written: the new text must parse (PyYAML) to exactly
the old document with only the requested values changed. Anything this editor does not
understand (flow mappings ``{...}``, multi-line scalars, anchors on the edited line) fails that
check or the parse and raises ``YamlEditError`` naming the key -- the file is never written
half-right. Writes are atomic (temporary file in the same directory + ``os.replace``), so an
interruption leaves the old file or the new one.

Where a parameter is set: in every ``<node>: ros__parameters:`` section that already has it (a
node-specific section overrides ``/**``, so a stale copy there would win); if none has it, it
is added to the ``/**`` section (or the only section), creating the intermediate mappings.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from iajr_sim.files import atomic_write_text  # noqa: F401 (re-exported)

__all__ = ['YamlEditError', 'Change', 'format_scalar', 'set_parameters_text',
           'set_parameters_file', 'atomic_write_text']


class YamlEditError(ValueError):
    """The file cannot be edited safely; the message names the parameter and why."""


@dataclass(frozen=True)
class Change:
    section: str
    name: str              # dotted parameter name
    line: int              # 1-based line number in the new text
    old: Optional[str]     # old scalar text (None: added)
    new: str


_KEY = re.compile(r"""^(?P<indent>[ ]*)(?P<key>"[^"]*"|'[^']*'|[^\s#'"\-?:][^#:]*?|\-[^\s#:][^#:]*?)"""
                  r"""[ ]*:(?=[ ]|$)(?P<rest>.*)$""")


def format_scalar(value: Any) -> str:
    """YAML text for a parameter value as ROS and PyYAML both read it back: floats always with a
    decimal point and never in exponent form (PyYAML reads ``1e-05`` as a string), up to 10
    significant digits."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise YamlEditError(f'refusing to write the non-finite value {value!r}')
        if value == 0.0:
            return '0.0'
        digits = 10 - 1 - int(math.floor(math.log10(abs(value))))
        text = f'{value:.{max(digits, 1)}f}'.rstrip('0')
        if text.endswith('.'):
            text += '0'
        return text
    if isinstance(value, str):
        import yaml
        return yaml.safe_dump(value, default_style=None).strip().removesuffix('...').strip()
    raise YamlEditError(f'unsupported parameter value type {type(value).__name__}')


def _split_value_comment(rest: str) -> Tuple[str, str, str]:
    """``rest`` after ``key:`` -> (leading spaces, value text, trailing spaces + comment)."""
    lead = rest[:len(rest) - len(rest.lstrip(' '))]
    body = rest[len(lead):]
    quote = None
    i = 0
    while i < len(body):
        c = body[i]
        if quote:
            if c == quote:
                quote = None
        elif c in '"\'' and (i == 0):
            quote = c
        elif c == '#' and (i == 0 or body[i - 1] in ' \t'):
            value = body[:i].rstrip(' \t')
            return lead, value, body[len(value):]
        i += 1
    value = body.rstrip(' \t')
    return lead, value, body[len(value):]


@dataclass
class _Line:
    index: int
    indent: int
    key: str
    rest: str
    path: Tuple[str, ...]


def _unquote(key: str) -> str:
    if len(key) >= 2 and key[0] == key[-1] and key[0] in '"\'':
        return key[1:-1]
    return key.strip()


def _scan(lines: Sequence[str]) -> List[_Line]:
    """Key lines of block mappings with their full key path."""
    out: List[_Line] = []
    stack: List[Tuple[int, str]] = []
    for i, raw in enumerate(lines):
        text = raw.rstrip('\n').rstrip('\r')
        stripped = text.strip()
        if not stripped or stripped.startswith('#') or stripped in ('---', '...'):
            continue
        mt = _KEY.match(text)
        indent = len(text) - len(text.lstrip(' '))
        while stack and stack[-1][0] >= indent:
            stack.pop()
        if not mt:
            continue            # a list item or a continuation: not a key we can edit
        key = _unquote(mt.group('key'))
        path = tuple(k for _, k in stack) + (key,)
        out.append(_Line(i, indent, key, mt.group('rest'), path))
        stack.append((indent, key))
    return out


def _get(doc: Any, path: Sequence[str]) -> Any:
    for k in path:
        if not isinstance(doc, Mapping) or k not in doc:
            raise KeyError(k)
        doc = doc[k]
    return doc


def _set(doc: Dict, path: Sequence[str], value: Any) -> None:
    for k in path[:-1]:
        doc = doc.setdefault(k, {})
    doc[path[-1]] = value


def _block_end(lines: Sequence[str], start: int, indent: int) -> int:
    """Index after the last content line of the block opened by the key line ``start``."""
    last = start
    for j in range(start + 1, len(lines)):
        s = lines[j].strip()
        if not s or s.startswith('#'):
            continue
        ind = len(lines[j]) - len(lines[j].lstrip(' '))
        if ind <= indent:
            break
        last = j
    return last + 1


def _child_indent(lines: Sequence[str], start: int, indent: int) -> int:
    for j in range(start + 1, len(lines)):
        s = lines[j].strip()
        if not s or s.startswith('#'):
            continue
        ind = len(lines[j]) - len(lines[j].lstrip(' '))
        return ind if ind > indent else indent + 2
    return indent + 2


def set_parameters_text(text: str, values: Mapping[str, Any],
                        section: Optional[str] = None) -> Tuple[str, List[Change]]:
    """Return ``(new_text, changes)`` with the dotted parameters ``values`` set (see the module
    docstring for where). ``section`` forces the section new keys go to (default ``/**`` or the
    only one). Raises ``YamlEditError``."""
    import yaml
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise YamlEditError(f'not valid YAML: {exc}') from None
    if not isinstance(doc, dict):
        raise YamlEditError('expected a ROS 2 params file (a mapping of node names to '
                            'ros__parameters)')
    sections = [k for k, v in doc.items() if isinstance(v, dict) and 'ros__parameters' in v]
    if not sections:
        raise YamlEditError("no '<node>: ros__parameters:' section found")
    if section is None:
        section = '/**' if '/**' in sections else (sections[0] if len(sections) == 1 else None)
        if section is None:
            section = sections[0]
    elif section not in sections:
        raise YamlEditError(f'no section {section!r} (have: {", ".join(map(str, sections))})')

    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith('\n'):
        lines[-1] += '\n'
    expected = copy.deepcopy(doc)
    changes: List[Change] = []
    for name, value in values.items():
        parts = tuple(name.split('.'))
        new_scalar = format_scalar(value)
        targets = [s for s in sections if _has(doc, (s, 'ros__parameters') + parts)]
        if not targets:
            targets = [section]
        for sec in targets:
            full = (str(sec), 'ros__parameters') + parts
            _set(expected, (sec, 'ros__parameters') + parts, yaml.safe_load(new_scalar))
            scan = _scan(lines)
            hit = [ln for ln in scan if ln.path == full]
            if len(hit) > 1:
                raise YamlEditError(f"parameter '{name}' appears {len(hit)} times in section "
                                    f'{sec!r}')
            if hit:
                ln = hit[0]
                lead, old, tail = _split_value_comment(ln.rest)
                if old in ('', '|', '>') or old.startswith(('{', '[', '&', '*', '!')):
                    raise YamlEditError(f"parameter '{name}': cannot edit the value {old!r} in "
                                        f'place (line {ln.index + 1})')
                if tail.lstrip(' \t').startswith('#'):
                    # keep the comment at its column when the new value fits
                    comment = tail.lstrip(' \t')
                    room = len(old) + len(tail) - len(comment)
                    pad = max(1, room - len(new_scalar))
                    tail = ' ' * pad + comment
                prefix = ' ' * ln.indent + lines[ln.index].lstrip(' ').split(':', 1)[0]
                if _unquote(prefix.strip()) != ln.key:       # key contains ':'? be safe
                    raise YamlEditError(f"parameter '{name}': unusual key syntax on line "
                                        f'{ln.index + 1}')
                newline = '\r\n' if lines[ln.index].endswith('\r\n') else '\n'
                lines[ln.index] = f'{prefix}:{lead or " "}{new_scalar}{tail.rstrip()}{newline}'
                changes.append(Change(str(sec), name, ln.index + 1, old, new_scalar))
                continue
            # add: find the deepest existing mapping on the path
            depth = len(full) - 1
            parent = None
            while depth > 0:
                cand = [ln for ln in scan if ln.path == full[:depth]]
                if cand:
                    parent = cand[0]
                    break
                depth -= 1
            if parent is None:
                raise YamlEditError(f'section {sec!r} not found in the text')
            _, pval, _ = _split_value_comment(parent.rest)
            if pval not in ('',):
                raise YamlEditError(f"cannot add '{name}': '{'.'.join(full[2:depth])}' is not "
                                    f'a block mapping (line {parent.index + 1})')
            ind = _child_indent(lines, parent.index, parent.indent)
            step = ind - parent.indent
            at = _block_end(lines, parent.index, parent.indent)
            new_lines = []
            for k, key in enumerate(full[depth:]):
                is_leaf = depth + k == len(full) - 1
                new_lines.append(' ' * (ind + k * step) + key + ':'
                                 + (' ' + new_scalar if is_leaf else '') + '\n')
            lines[at:at] = new_lines
            changes.append(Change(str(sec), name, at + len(new_lines), None, new_scalar))
    new_text = ''.join(lines)
    try:
        got = yaml.safe_load(new_text)
    except yaml.YAMLError as exc:
        raise YamlEditError(f'the edit would make the file invalid YAML ({exc}); not written')
    if got != expected:
        raise YamlEditError('the edit would change more than the requested parameters (the '
                            'file uses YAML this editor does not handle); not written')
    return new_text, changes


def _has(doc, path) -> bool:
    try:
        _get(doc, path)
        return True
    except KeyError:
        return False


def set_parameters_file(path, values: Mapping[str, Any],
                        section: Optional[str] = None) -> List[Change]:
    """Edit ``path`` in place (``set_parameters_text`` + ``atomic_write_text``)."""
    try:
        with open(path, 'r', encoding='utf-8', newline='') as fh:
            text = fh.read()
    except OSError as exc:
        raise YamlEditError(f'{path}: cannot read: {exc.strerror}') from None
    try:
        new_text, changes = set_parameters_text(text, values, section)
    except YamlEditError as exc:
        raise YamlEditError(f'{path}: {exc}') from None
    atomic_write_text(path, new_text)
    return changes
