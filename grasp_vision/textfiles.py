"""Reading the small text files that parameters name (object specs, hand and camera YAML).

A parameter can be set over the graph to any path. Each reader here refuses, with a
ValueError that names the file, what would otherwise block or exhaust a node: a path that
is not a regular file (a FIFO blocks ``open``, ``/dev/zero`` never ends), a file over
:data:`MAX_BYTES`, text that is not UTF-8, and JSON or YAML that does not parse or is
nested too deeply for the parser's recursion.
"""
from __future__ import annotations

import json
import os
import stat

import yaml

MAX_BYTES = 1 << 20  # the package's own files are a few kB


def read_text(path: str) -> str:
    """The UTF-8 text of the regular file at ``path``; ValueError on anything else (a
    missing file raises OSError)."""
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise ValueError(f'{path}: not a regular file')
    with open(path, 'rb') as stream:
        data = stream.read(MAX_BYTES + 1)  # files in /proc report a size of 0
    if len(data) > MAX_BYTES:
        raise ValueError(f'{path}: more than {MAX_BYTES} bytes')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as error:
        raise ValueError(f'{path}: not UTF-8 text ({error.reason} at byte {error.start})') \
            from error


def load_json(path: str):
    """The JSON document in the file at ``path``; ValueError when it is not one."""
    return _parse(path, json.loads, json.JSONDecodeError, 'JSON')


def load_yaml(path: str):
    """The YAML document in the file at ``path``; ValueError when it is not one."""
    return _parse(path, yaml.safe_load, yaml.YAMLError, 'YAML')


def _parse(path: str, parse, error_type: type[Exception], language: str):
    text = read_text(path)
    try:
        return parse(text)
    except error_type as error:
        reason = ' '.join(str(error).split())  # YAML's span several lines
        raise ValueError(f'{path}: not {language} ({reason})') from error
    except RecursionError as error:
        raise ValueError(f'{path}: {language} nested too deeply') from error
