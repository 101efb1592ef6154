"""YAML in the style rosbag2 writes ``metadata.yaml`` (yaml-cpp).

Block style, list items indented two spaces under their key, empty strings as
``""``, null as ``~``. Reproducing that style (rather than PyYAML's) makes our
files diff cleanly against rosbag2's.
"""

from __future__ import annotations

from typing import Any

__all__ = ['dump_yaml']


def _scalar(value: Any) -> str:
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    text = str(value)
    plain_ok = (text and text.strip() == text and text[0] not in '!&*-?[]{}|>@`"\'%#,'
                and ': ' not in text and ' #' not in text and '\n' not in text
                and text.lower() not in ('true', 'false', 'null', '~', 'yes', 'no')
                and not _looks_numeric(text))
    if plain_ok:
        return text
    escaped = text.replace('\\', '\\\\').replace('"', '\\"').replace('\n', '\\n')
    return f'"{escaped}"'


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _emit(value: Any, indent: int, lines: list[str]) -> None:
    pad = ' ' * indent
    if isinstance(value, dict):
        for key, item in value.items():
            if (isinstance(item, dict) and item) or (isinstance(item, list) and item):
                lines.append(f'{pad}{key}:')
                _emit(item, indent + 2, lines)
            elif isinstance(item, (dict, list)):
                lines.append(f'{pad}{key}: {"{}" if isinstance(item, dict) else "[]"}')
            else:
                lines.append(f'{pad}{key}: {_scalar(item)}')
    elif isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)) and item:
                sub: list[str] = []
                _emit(item, indent + 2, sub)
                first = sub[0][indent + 2:]
                lines.append(f'{pad}- {first}')
                lines.extend(sub[1:])
            else:
                lines.append(f'{pad}- {_scalar(item)}')
    else:
        lines.append(f'{pad}{_scalar(value)}')


def dump_yaml(value: dict[str, Any] | list[Any]) -> str:
    """Serialize nested dicts/lists/scalars in the yaml-cpp style of rosbag2."""
    lines: list[str] = []
    _emit(value, 0, lines)
    return '\n'.join(lines) + '\n'
