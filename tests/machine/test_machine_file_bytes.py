"""A machine file of any bytes loads or is refused naming the file, and the place where it can."""

import pytest

from pmcam.errors import MachineFileError
from pmcam.machine.model import Machine


def test_a_byte_that_is_not_utf8_is_named_by_line_and_column(tmp_path):
    path = tmp_path / "m.toml"
    path.write_bytes(b'name = "m"\n[geometry]\nR = 1.5 # \xc3\xa9 fine\nr = \xff\n')
    with pytest.raises(MachineFileError, match=rf"^{path}:4:5: byte 0xff is not UTF-8 text \(save the file as UTF-8\)$"):
        Machine.from_toml(path)


def test_an_integer_of_80000_digits_is_refused_not_crashed_on(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text("[geometry]\nR = 1" + "0" * 80000 + "\n")
    with pytest.raises(MachineFileError, match=rf"^{path}: not a usable TOML file: Exceeds the limit"):
        Machine.from_toml(path)
