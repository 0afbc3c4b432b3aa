"""Atomic output: a file appears whole or not at all, with the mode an ordinary open gives."""

import os
import stat

import pytest

from pmcam.files.atomic import atomic_output, write_json


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)],
                         ids=["022", "077", "002"])
def test_a_written_file_has_the_mode_open_would_give(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        write_json(tmp_path / "r.json", {"a": 1})
        with open(tmp_path / "plain", "w") as handle:
            handle.write("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "r.json").stat().st_mode) == mode
    assert stat.S_IMODE((tmp_path / "plain").stat().st_mode) == mode


def test_a_failed_write_leaves_no_file_under_either_name(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_output(tmp_path / "out.csv") as handle:
            handle.write("half")
            raise RuntimeError("stopped")
    assert list(tmp_path.iterdir()) == []
