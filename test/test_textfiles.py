"""The readers of files that parameters name refuse what would block or exhaust a node."""
import os
import threading

import pytest

from grasp_vision import textfiles


def refusal(reader, path) -> str:
    """The reader's ValueError message, from a thread: a reader that blocks fails, not hangs."""
    outcome = {}

    def read():
        try:
            reader(str(path))
        except ValueError as error:
            outcome['message'] = str(error)

    worker = threading.Thread(target=read, daemon=True)
    worker.start()
    worker.join(10.0)
    assert not worker.is_alive(), f'{reader.__name__} blocked on {path}'
    assert 'message' in outcome, f'{reader.__name__} took {path}'
    return outcome['message']


def test_a_fifo_a_device_and_a_directory_are_not_read(tmp_path):
    os.mkfifo(tmp_path / 'fifo')  # open() would wait for a writer
    for path in (tmp_path / 'fifo', '/dev/zero', tmp_path):
        assert refusal(textfiles.read_text, path) == f'{path}: not a regular file'


def test_a_file_over_the_limit_is_not_read(tmp_path):
    path = tmp_path / 'big.json'
    path.write_bytes(b' ' * (textfiles.MAX_BYTES + 1))
    assert 'more than 1048576' in refusal(textfiles.load_json, path)
    path.write_bytes(b'[' + b' ' * (textfiles.MAX_BYTES - 2) + b']')
    assert textfiles.load_json(str(path)) == []


@pytest.mark.parametrize('reader, text, message', [
    (textfiles.read_text, b'caf\xe9 noir', 'not UTF-8 text (invalid continuation byte at byte 3)'),
    (textfiles.load_json, b'{"a": ', 'not JSON'),
    (textfiles.load_json, b'[' * 100_000 + b']' * 100_000, 'JSON nested too deeply'),
    (textfiles.load_yaml, b'palm: [1, 2\n  : :', 'not YAML'),
    (textfiles.load_yaml, b'[' * 50_000 + b']' * 50_000, 'YAML nested too deeply')])
def test_text_that_does_not_parse_is_refused_with_the_reason(tmp_path, reader, text, message):
    path = tmp_path / 'file'
    path.write_bytes(text)
    assert refusal(reader, path).startswith(f'{path}: {message}')


def test_documents_are_read_and_a_missing_file_is_an_os_error(tmp_path):
    (tmp_path / 'a.yaml').write_text('palm: [1, 2]\n', encoding='utf-8')
    (tmp_path / 'a.json').write_text('{"name": "caf\u00e9"}', encoding='utf-8')
    assert textfiles.load_yaml(str(tmp_path / 'a.yaml')) == {'palm': [1, 2]}
    assert textfiles.load_json(str(tmp_path / 'a.json')) == {'name': 'caf\u00e9'}
    with pytest.raises(FileNotFoundError):
        textfiles.read_text(str(tmp_path / 'none.json'))
